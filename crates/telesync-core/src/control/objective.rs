//! The augmented objective I_a of eq (21), generic over the scalar.
//!
//! I_a = eᵀe + Σ_o Σ_i α_i / (e_Oi + ρ_i) − Σ_i 2 μ_i q*_i / (q_i² − q*_i²)
//!
//! with e = X_target − h(q) on the task axes, e_Oi the squared distance from obstacle o to link
//! i (its far end, eq 19, or its closest point), and the joint-limit barrier written as
//! 2 μ q* / (q*² − q²) > 0. The barrier flips sign outside |q| < q*, where it would pull the joint
//! further out; it is therefore never evaluated there: within `barrier_margin` of q* it continues
//! as its second-order Taylor polynomial (value, slope and curvature continuous), which keeps
//! growing and pushing inward beyond q*. The controller reports |q| ≥ q* as a limit violation.

use nalgebra::Vector3;

use super::obstacle::ObstacleObservation;
use super::params::{ControllerParams, ObstacleDistance};
use crate::kinematics::{dot, lift_vec};
use crate::{Real, RobotData};

/// The barrier term of one joint, b(q) = 2 μ q* / (q*² − q²) inside |q| < q* − margin, its
/// quadratic continuation outside.
#[inline(always)]
pub fn joint_limit_barrier<T: Real>(q: T, mu: f64, q_star: f64, margin: f64) -> T {
    let u_s = q_star - margin;
    let c = 2.0 * mu * q_star;
    if q.value().abs() < u_s {
        return T::cst(c) / (T::cst(q_star * q_star) - q * q);
    }
    let d = q_star * q_star - u_s * u_s;
    let b0 = c / d;
    let b1 = c * 2.0 * u_s / (d * d);
    let b2 = c * (2.0 / (d * d) + 8.0 * u_s * u_s / (d * d * d));
    let u = if q.value() >= 0.0 { q } else { -q };
    let du = u - u_s;
    du * du * (0.5 * b2) + du * b1 + b0
}

/// Squared distance from `p` to the segment a–b, generic (the clamped projection is
/// differentiated where it is interior, constant at the ends).
pub fn segment_distance_squared<T: Real>(p: &Vector3<T>, a: &Vector3<T>, b: &Vector3<T>) -> T {
    let ab = b - a;
    let ap = p - a;
    let len2 = dot(&ab, &ab);
    let closest = if len2.value() > 0.0 {
        let t = dot(&ap, &ab) / len2;
        if t.value() <= 0.0 {
            *a
        } else if t.value() >= 1.0 {
            *b
        } else {
            a + ab * t
        }
    } else {
        *a
    };
    let d = p - closest;
    dot(&d, &d)
}

/// The three terms of I_a.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectiveTerms<T> {
    pub tracking: T,
    pub obstacles: T,
    pub joint_limits: T,
}

impl<T: Real> ObjectiveTerms<T> {
    pub fn total(&self) -> T {
        self.tracking + self.obstacles + self.joint_limits
    }
}

/// Evaluates I_a from the kinematics in `data` (filled by `forward_kinematics` at `q`).
///
/// `target` holds the task-axis target (first m entries, m); obstacles are in the world frame.
pub fn objective_terms<T: Real>(
    params: &ControllerParams,
    data: &RobotData<T>,
    q: &[T],
    target: &[f64; 3],
    obstacles: &[ObstacleObservation],
) -> ObjectiveTerms<T> {
    let points = LinkPoints {
        tool_position: &data.tool_position,
        link_start: |i| &data.link_start[i],
        link_end: |i| &data.link_end[i],
    };
    objective_terms_at(params, &points, q, target, obstacles)
}

/// The points of the kinematics at q that I_a reads (m): the tool position and each link's
/// start and far end (link i < n).
#[derive(Debug, Clone, Copy)]
pub(crate) struct LinkPoints<'a, T: Real, S, E> {
    pub(crate) tool_position: &'a Vector3<T>,
    pub(crate) link_start: S,
    pub(crate) link_end: E,
}

/// [`objective_terms`] at the points `points` of the kinematics at `q`.
#[inline(always)]
pub(crate) fn objective_terms_at<'a, T: Real, S, E>(
    params: &ControllerParams,
    points: &LinkPoints<'a, T, S, E>,
    q: &[T],
    target: &[f64; 3],
    obstacles: &[ObstacleObservation],
) -> ObjectiveTerms<T>
where
    S: Fn(usize) -> &'a Vector3<T>,
    E: Fn(usize) -> &'a Vector3<T>,
{
    // The per-joint parameters cut to n, so that the loops index without bounds checks.
    let n = q.len();
    let (alpha, rho) = (&params.alpha[..n], &params.rho[..n]);
    let (center, mu) = (&params.joint_center[..n], &params.mu[..n]);
    let limit = &params.joint_limit[..n];
    let mut tracking = T::zero();
    for (k, &axis) in params.task_axes.iter().enumerate() {
        let e = T::cst(target[k]) - points.tool_position[axis];
        tracking += e * e;
    }
    let mut obstacle_term = T::zero();
    for obstacle in obstacles {
        let p = lift_vec::<T>(&obstacle.position);
        for i in 0..n {
            let e_o = match params.obstacle_distance {
                ObstacleDistance::LinkEnd => {
                    let d = p - (points.link_end)(i);
                    dot(&d, &d)
                }
                ObstacleDistance::ClosestPoint => {
                    let (start, end) = ((points.link_start)(i), (points.link_end)(i));
                    segment_distance_squared(&p, start, end)
                }
            };
            obstacle_term += T::cst(alpha[i]) / (e_o + rho[i]);
        }
    }
    let mut joint_limits = T::zero();
    for (i, &qi) in q.iter().enumerate() {
        joint_limits += joint_limit_barrier(qi - center[i], mu[i], limit[i], params.barrier_margin);
    }
    ObjectiveTerms {
        tracking,
        obstacles: obstacle_term,
        joint_limits,
    }
}
