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

use super::{ControllerParams, ObstacleDistance, ObstacleObservation};
use crate::kinematics::{dot, lift_vec};
use crate::scalar::{seeded, Dual};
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
        in_plane: false,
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
    /// Whether the points' z components are constants (no derivative parts), as a planar
    /// chain's lifted points are: the squared distances to the link ends then take z² in f64
    /// (the same value; only the sum of exact zeros to the derivative parts is left out).
    pub(crate) in_plane: bool,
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
                ObstacleDistance::LinkEnd if points.in_plane => {
                    // (end − p)² is (p − end)² to the bit (a − b = −(b − a) exactly); with p
                    // constant, end − p leaves end's derivative parts as they are.
                    let end = (points.link_end)(i);
                    let (dx, dy) = (end.x - obstacle.position.x, end.y - obstacle.position.y);
                    let dz = obstacle.position.z - end.z.value();
                    dx * dx + dy * dy + dz * dz
                }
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

/// [`objective_terms_at`]'s total I_a and its derivatives along K directions, for points whose
/// z components are constants (`points.in_plane`, a planar chain's lifted points), the last
/// link's far end the tool position (as [`crate::kinematics::planar::LiftedPoints::link_end`]
/// gives it), and obstacles at the links' far ends ([`ObstacleDistance::LinkEnd`]) or none
/// (the caller checks these),
/// by hand rather than on dual numbers: the value in f64 by the dual value part's operations in
/// the same order (the same bits), the f64 gradient of I_a with respect to the points it reads
/// (the tool's in-plane position, each link's far end, q), then each direction's derivative as
/// that gradient dotted with the points' tangents (the `eps` of `points` and `q`). The same
/// numbers as the dual derivatives in exact arithmetic, to rounding in f64.
///
/// `q` (n = N joints, rad) and the points (m) are dual numbers only for their tangents along
/// the K directions; returns I_a (its `re`) and dI_a along each direction (its `eps`).
#[inline(always)]
pub(crate) fn objective_tangents_in_plane<'a, const N: usize, const K: usize, S, E>(
    params: &ControllerParams,
    points: &LinkPoints<'a, Dual<K>, S, E>,
    q: &[Dual<K>; N],
    target: &[f64; 3],
    obstacles: &[ObstacleObservation],
) -> Dual<K>
where
    E: Fn(usize) -> &'a Vector3<Dual<K>>,
{
    debug_assert!(points.in_plane);
    // Without obstacles the distance is not read, whichever it is.
    debug_assert!(
        matches!(params.obstacle_distance, ObstacleDistance::LinkEnd) || obstacles.is_empty()
    );
    debug_assert!(std::ptr::eq((points.link_end)(N - 1), points.tool_position));
    let (alpha, rho): (&[f64; N], &[f64; N]) = (
        params.alpha[..N].try_into().expect("N joints"),
        params.rho[..N].try_into().expect("N joints"),
    );
    let (center, mu): (&[f64; N], &[f64; N]) = (
        params.joint_center[..N].try_into().expect("N joints"),
        params.mu[..N].try_into().expect("N joints"),
    );
    let limit: &[f64; N] = params.joint_limit[..N].try_into().expect("N joints");
    let tool = points.tool_position;
    // Tracking, eᵀe with e_k = X_k − p_tool[a_k] (m) on the task axes a_k: value Σ e_k² (m²),
    // ∂/∂p_tool[a_k] = −2 e_k (m). The tool's z is a constant: its gradient is never read.
    let mut tracking = 0.0;
    let mut tool_gradient = [0.0; 3];
    for (k, &axis) in params.task_axes.iter().enumerate() {
        let e = target[k] - tool[axis].re;
        tracking += e * e;
        tool_gradient[axis] -= 2.0 * e;
    }
    // Obstacles, Σ_o Σ_i α_i / (e_Oi + ρ_i), e_Oi = |end_i − p_o|² (m²) with end_i link i's far
    // end: the dual quotient is α_i · (1 / (e_Oi + ρ_i)) (its value part's operations), with
    // ∂/∂e_Oi = −α_i / (e_Oi + ρ_i)² = −value · inv (1/m²), and ∂e_Oi/∂end_i = 2 (end_i − p_o)
    // in the plane (m), so ∂/∂end_i(x, y) = −2 value · inv · (dx, dy) (1/m³).
    let mut obstacle_term = 0.0;
    let mut end_gradient = [[0.0; 2]; N];
    for obstacle in obstacles {
        for i in 0..N {
            let end = (points.link_end)(i);
            let (dx, dy) = (
                end.x.re - obstacle.position.x,
                end.y.re - obstacle.position.y,
            );
            let dz = obstacle.position.z - end.z.re;
            let e_o = dx * dx + dy * dy + dz * dz;
            let inv = 1.0 / (e_o + rho[i]);
            let term = alpha[i] * inv;
            obstacle_term += term;
            let slope = -2.0 * term * inv;
            end_gradient[i][0] += slope * dx;
            end_gradient[i][1] += slope * dy;
        }
    }
    // Joint limits, Σ_i b(x_i) with x_i = q_i − q_c,i (rad), b of `joint_limit_barrier`:
    // inside |x| < u_s = q* − margin, b = c · (1 / (q*² − x²)) with c = 2 μ q* (the dual
    // quotient's value), b' = 2 x · b · inv (1/rad); outside, with u = |x| (u = x at x ≥ 0, as
    // the barrier takes it) and du = u − u_s, b = du² (b₂/2) + du b₁ + b₀ and
    // b' = sign(x) (du b₂ + b₁).
    let mut joint_limits = 0.0;
    let mut q_gradient = [0.0; N];
    for i in 0..N {
        let x = q[i].re - center[i];
        let (q_star, margin) = (limit[i], params.barrier_margin);
        let u_s = q_star - margin;
        let c = 2.0 * mu[i] * q_star;
        let (b, slope) = if x.abs() < u_s {
            let inv = 1.0 / (q_star * q_star - x * x);
            let b = c * inv;
            (b, 2.0 * x * b * inv)
        } else {
            let d = q_star * q_star - u_s * u_s;
            let b0 = c / d;
            let b1 = c * 2.0 * u_s / (d * d);
            let b2 = c * (2.0 / (d * d) + 8.0 * u_s * u_s / (d * d * d));
            let (u, sign) = if x >= 0.0 { (x, 1.0) } else { (-x, -1.0) };
            let du = u - u_s;
            (du * du * (0.5 * b2) + du * b1 + b0, sign * (du * b2 + b1))
        };
        joint_limits += b;
        q_gradient[i] = slope;
    }
    // The last link's far end is the tool: its gradient joins the tracking's.
    let mut tool_in_plane = [tool_gradient[0], tool_gradient[1]];
    tool_in_plane[0] += end_gradient[N - 1][0];
    tool_in_plane[1] += end_gradient[N - 1][1];
    // dI_a along direction d: ∇I_a · (the points' and q's tangents along d).
    let mut eps = [0.0; K];
    for (d, e) in eps.iter_mut().enumerate() {
        let mut sum = tool_in_plane[0] * tool.x.eps[d] + tool_in_plane[1] * tool.y.eps[d];
        for i in 0..N - 1 {
            let end = (points.link_end)(i);
            sum += end_gradient[i][0] * end.x.eps[d] + end_gradient[i][1] * end.y.eps[d];
        }
        for i in 0..N {
            sum += q_gradient[i] * q[i].eps[d];
        }
        *e = sum;
    }
    seeded(tracking + obstacle_term + joint_limits, eps)
}

#[cfg(test)]
pub(crate) mod tests {
    use nalgebra::Vector3;

    use super::*;
    use crate::dynamics::planar_chain::PlanarInverseDynamics;
    use crate::kinematics::forward_kinematics;
    use crate::kinematics::planar::{lift_points, LiftedPoints};
    use crate::robots::paper_slave;

    /// A small deterministic generator (xorshift64*) for the tests' random states.
    pub(crate) struct Random(pub(crate) u64);

    impl Random {
        pub(crate) fn uniform(&mut self, low: f64, high: f64) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            let bits = self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11;
            low + (high - low) * (bits as f64 / (1u64 << 53) as f64)
        }
        pub(crate) fn below(&mut self, n: usize) -> usize {
            (self.uniform(0.0, n as f64) as usize).min(n - 1)
        }
    }

    /// The hand-derived in-plane I_a and its derivatives are the dual objective's: the value
    /// bit for bit, the derivatives to 1e-13 of their largest magnitude, at random states of
    /// the paper's slave lifted along random directions: 1 to 3 task axes, 0 to 3 obstacles
    /// near the link ends and far from them, random barrier parameters with the joints inside
    /// the barrier and in its quadratic continuation (beyond q* too).
    #[test]
    fn the_hand_derived_in_plane_objective_is_the_dual_objective() {
        let model = paper_slave();
        let signs = PlanarInverseDynamics::<3>::of(&model).unwrap().signs();
        let mut random = Random(0x9e37_79b9_7f4a_7c15);
        let mut kinematics = RobotData::<f64>::new(&model);
        let mut lifted = LiftedPoints::<3, 3>::zero();
        let axes = [
            vec![0],
            vec![1],
            vec![2],
            vec![0, 1],
            vec![1, 0],
            vec![0, 2],
            vec![0, 1, 2],
        ];
        let (mut inside, mut continued, mut largest) = (0, 0, 0.0_f64);
        let mut obstacle_counts = [0; 4];
        for case in 0..4000 {
            let mut params = ControllerParams::paper(3);
            params.task_axes = axes[random.below(axes.len())].clone();
            for i in 0..3 {
                params.alpha[i] = random.uniform(1e-4, 1e-2);
                params.rho[i] = random.uniform(1e-4, 1e-2);
                params.mu[i] = random.uniform(1e-3, 0.1);
                params.joint_limit[i] = random.uniform(0.5, 3.0);
                params.joint_center[i] = random.uniform(-0.3, 0.3);
            }
            params.barrier_margin = random.uniform(0.01, 0.3);
            let q: [f64; 3] = std::array::from_fn(|i| {
                params.joint_center[i] + params.joint_limit[i] * random.uniform(-1.2, 1.2)
            });
            for i in 0..3 {
                let u_s = params.joint_limit[i] - params.barrier_margin;
                if (q[i] - params.joint_center[i]).abs() < u_s {
                    inside += 1;
                } else {
                    continued += 1;
                }
            }
            let directions: [[f64; 3]; 3] =
                std::array::from_fn(|_| std::array::from_fn(|_| random.uniform(-2.0, 2.0)));
            forward_kinematics(&model, &mut kinematics, &q);
            lift_points(&signs, &kinematics, &directions, &mut lifted);
            let count = random.below(4);
            obstacle_counts[count] += 1;
            let obstacles: Vec<ObstacleObservation> = (0..count)
                .map(|_| {
                    let z = if random.below(2) == 0 {
                        0.0
                    } else {
                        random.uniform(-0.1, 0.1)
                    };
                    let position = if random.below(2) == 0 {
                        // Near a link's far end.
                        let end = lifted.link_end(random.below(3)).map(|x| x.re);
                        Vector3::new(
                            end.x + random.uniform(-0.05, 0.05),
                            end.y + random.uniform(-0.05, 0.05),
                            z,
                        )
                    } else {
                        Vector3::new(random.uniform(-2.0, 2.0), random.uniform(-2.0, 2.0), z)
                    };
                    ObstacleObservation {
                        position,
                        radius: 0.02,
                        stamp: 0.0,
                    }
                })
                .collect();
            let target = [
                random.uniform(-0.5, 0.5),
                random.uniform(-0.5, 0.5),
                random.uniform(-0.1, 0.1),
            ];
            let q_dual: [Dual<3>; 3] = std::array::from_fn(|i| seeded(q[i], directions[i]));
            let points = LinkPoints {
                tool_position: &lifted.tool_position,
                link_start: |i| &lifted.position[i],
                link_end: |i| lifted.link_end(i),
                in_plane: true,
            };
            let dual = objective_terms_at(&params, &points, &q_dual, &target, &obstacles).total();
            let hand = objective_tangents_in_plane(&params, &points, &q_dual, &target, &obstacles);
            assert_eq!(hand.re.to_bits(), dual.re.to_bits(), "I_a, case {case}");
            let scale = dual.eps.iter().fold(0.0_f64, |s, e| s.max(e.abs()));
            assert!(scale > 0.0, "case {case}");
            for d in 0..3 {
                let difference = (hand.eps[d] - dual.eps[d]).abs();
                assert!(
                    difference <= 1e-13 * scale,
                    "dI_a along {d}, case {case}: {} against {}",
                    hand.eps[d],
                    dual.eps[d]
                );
                largest = largest.max(difference / scale);
            }
        }
        assert!(
            inside > 1000 && continued > 1000,
            "{inside} inside, {continued} beyond"
        );
        assert!(
            obstacle_counts.iter().all(|&c| c > 500),
            "{obstacle_counts:?}"
        );
        println!("largest |ΔdI_a| / max |dI_a|: {largest:e}");
    }
}
