//! The objective I_a of [`objective_terms_at`](crate::control::objective::objective_terms_at)
//! and its derivatives along K directions by hand,
//! for the planar pass along S: the points' z components are constants (a planar chain's lifted
//! points), the last link's far end is the tool position, and the obstacles are at the links'
//! far ends ([`ObstacleDistance::LinkEnd`]) or there are none.
//!
//! The value is computed in f64 by the dual value part's operations in their order (the same
//! bits); the f64 gradient of I_a with respect to the points it reads (the tool's in-plane
//! position, each link's far end in the plane, q) is dotted with the points' tangents along each
//! direction. The same numbers as the dual derivatives in exact arithmetic, to rounding in f64.

use nalgebra::Vector3;

use crate::control::objective::LinkPoints;
use crate::control::obstacle::ObstacleObservation;
use crate::control::params::{ControllerParams, ObstacleDistance};
use crate::scalar::{seeded, Dual};

/// I_a (its `re`) and dI_a along each of K directions (its `eps`), at the points `points` of
/// a planar chain of N joints and `q` (N, rad), dual numbers only for their tangents, the
/// target `target` on the task axes (m) and `obstacles` (see the module documentation for what
/// the caller checks).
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
    use super::*;
    use crate::control::objective::objective_terms_at;
    use crate::dynamics::planar_chain::PlanarInverseDynamics;
    use crate::kinematics::forward_kinematics;
    use crate::kinematics::planar::{lift_points, LiftedPoints};
    use crate::robots::paper_slave;
    use crate::RobotData;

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

    /// The task-axis sets the random tests draw from: none, each axis, pairs in both orders, all.
    pub(crate) fn task_axis_sets() -> impl Iterator<Item = Vec<usize>> {
        let sets: [&[usize]; 8] = [&[], &[0], &[1], &[2], &[0, 1], &[1, 0], &[0, 2], &[0, 1, 2]];
        sets.into_iter().map(<[usize]>::to_vec)
    }

    /// Checks a hand-derived value and its tangents against the dual number's: the value bit
    /// for bit, each tangent within 1e-13 of the largest (which must not be zero); returns the
    /// largest difference relative to it.
    pub(crate) fn hand_tangents_within_rounding<const K: usize>(
        hand: &Dual<K>,
        dual: &Dual<K>,
        what: &str,
    ) -> f64 {
        assert_eq!(hand.re.to_bits(), dual.re.to_bits(), "{what}");
        let scale = dual.eps.iter().fold(0.0_f64, |s, e| s.max(e.abs()));
        assert!(scale > 0.0, "{what}: no tangent");
        let mut largest = 0.0_f64;
        for d in 0..K {
            let difference = (hand.eps[d] - dual.eps[d]).abs();
            assert!(
                difference <= 1e-13 * scale,
                "{what}, along {d}: {} against {}",
                hand.eps[d],
                dual.eps[d]
            );
            largest = largest.max(difference / scale);
        }
        largest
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
        let axes: Vec<Vec<usize>> = task_axis_sets().filter(|a| !a.is_empty()).collect();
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
            };
            let dual = objective_terms_at(&params, &points, &q_dual, &target, &obstacles).total();
            let hand = objective_tangents_in_plane(&params, &points, &q_dual, &target, &obstacles);
            let what = format!("I_a, case {case}");
            largest = largest.max(hand_tangents_within_rounding(&hand, &dual, &what));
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
