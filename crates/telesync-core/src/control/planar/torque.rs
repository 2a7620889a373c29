//! The control law's task torque τ = Jᵀ F + τ_O (N·m or N) on dual numbers of K directions with
//! its tangents written out by hand, for the planar pass along S:
//!
//! δτ = δJᵀ F + Jᵀ δF + δτ_O,  δF_k = kp_k δe_k + kd_k δė_k + ki_k δq_I,k (N),
//!
//! with δe_k = −δp_tool[a_k] (m) and δė_k = −(δJ q̇ + J δq̇)[a_k] (m/s) on the task axes a_k. The
//! primal is computed in f64 by the operations of
//! [`task_torque`](crate::control::control_law::task_torque) on the dual value parts, in their
//! order (the same bits); the tangents are the same numbers as its dual derivative parts
//! in exact arithmetic, to rounding in f64.

use nalgebra::Vector3;

use crate::control::control_law::OperatingPoint;
use crate::control::params::ControllerParams;
use crate::scalar::Dual;

/// τ and its tangents along K directions into `tau`, from `columns` (the 3 × N tool Jacobian's
/// columns, m/rad), `tool` (the tool position, m), `point.v` (q̇, N), `point.error_integral`
/// (q_I, m) and `point.tau_o` (τ_O, N), each with its tangents in `eps`.
#[inline(always)]
pub(crate) fn task_torque_tangents<const N: usize, const K: usize>(
    params: &ControllerParams,
    columns: &[[Dual<K>; 3]; N],
    tool: &Vector3<Dual<K>>,
    point: &OperatingPoint<Dual<K>>,
    tau: &mut [Dual<K>; N],
) {
    match params.task_axes.len() {
        0 => task_torque_tangents_on_axes::<N, K, 0>(params, columns, tool, point, tau),
        1 => task_torque_tangents_on_axes::<N, K, 1>(params, columns, tool, point, tau),
        2 => task_torque_tangents_on_axes::<N, K, 2>(params, columns, tool, point, tau),
        _ => task_torque_tangents_on_axes::<N, K, 3>(params, columns, tool, point, tau),
    }
}

/// [`task_torque_tangents`] on M task axes known when compiled (the first M of `params.task_axes`, with as many gains and `point.error_integral` entries).
#[inline(always)]
fn task_torque_tangents_on_axes<const N: usize, const K: usize, const M: usize>(
    params: &ControllerParams,
    columns: &[[Dual<K>; 3]; N],
    tool: &Vector3<Dual<K>>,
    point: &OperatingPoint<Dual<K>>,
    tau: &mut [Dual<K>; N],
) {
    let (v, tau_o): (&[Dual<K>; N], &[Dual<K>; N]) = (
        point.v[..N].try_into().expect("N joints"),
        point.tau_o[..N].try_into().expect("N joints"),
    );
    let (target, target_velocity) = (&point.target.position, &point.target.velocity);
    let (kp, kd, ki) = (&params.kp[..M], &params.kd[..M], &params.ki[..M]);
    let q_i = &point.error_integral[..M];
    let axes: [usize; M] = std::array::from_fn(|k| params.task_axes[k]);
    let mut force = [0.0; M];
    let mut force_tangent = [[0.0; K]; M];
    for k in 0..M {
        let axis = axes[k];
        // e = X_k − p_tool[a] (m), ė = Ẋ_k − (J q̇)[a] (m/s): the primal as the dual value
        // parts run it (the sum from zero, in joint order).
        let e = target[k] - tool[axis].re;
        let mut tool_velocity = 0.0;
        for j in 0..N {
            tool_velocity += columns[j][axis].re * v[j].re;
        }
        let e_dot = target_velocity[k] - tool_velocity;
        force[k] = e * kp[k] + e_dot * kd[k] + q_i[k].re * ki[k];
        // δF = −kp δp_tool[a] − kd Σ_j (δJ_aj q̇_j + J_aj δq̇_j) + ki δq_I (N).
        for d in 0..K {
            let mut velocity_tangent = 0.0;
            for j in 0..N {
                let jacobian = &columns[j][axis];
                velocity_tangent += jacobian.eps[d] * v[j].re + jacobian.re * v[j].eps[d];
            }
            force_tangent[k][d] =
                q_i[k].eps[d] * ki[k] - tool[axis].eps[d] * kp[k] - velocity_tangent * kd[k];
        }
    }
    for j in 0..N {
        // τ_j = τ_O,j + Σ_k J_{a_k j} F_k; δτ_j = δτ_O,j + Σ_k (δJ_{a_k j} F_k + J_{a_k j} δF_k).
        let mut t = tau_o[j];
        for k in 0..M {
            let jacobian = &columns[j][axes[k]];
            t.re += jacobian.re * force[k];
            for d in 0..K {
                t.eps[d] += jacobian.eps[d] * force[k] + jacobian.re * force_tangent[k][d];
            }
        }
        tau[j] = t;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::control_law::task_torque;
    use crate::control::planar::objective::tests::{
        hand_tangents_within_rounding, task_axis_sets, Random,
    };
    use crate::control::step::TaskTarget;
    use crate::scalar::seeded;

    /// The hand-derived task torque tangents are the dual task torque's derivative parts, to
    /// 1e-13 of each joint's largest, with the primal bit for bit: 2000 random Jacobians (their
    /// z rows too), tool positions, q̇, q_I and τ_O with random tangents along three
    /// directions, random gains and targets, 0 to 3 task axes.
    #[test]
    fn the_hand_derived_task_torque_tangents_are_the_dual_task_torque() {
        let mut random = Random(0x2545_f491_4f6c_dd1d);
        let axes: Vec<Vec<usize>> = task_axis_sets().collect();
        let mut largest = 0.0_f64;
        let dual_number = |random: &mut Random, scale: f64| {
            seeded(
                random.uniform(-scale, scale),
                std::array::from_fn(|_| random.uniform(-scale, scale)),
            )
        };
        for case in 0..2000 {
            let mut params = ControllerParams::paper(3);
            params.task_axes = axes[random.below(axes.len())].clone();
            let m = params.task_axes.len();
            params.kp = (0..m).map(|_| random.uniform(10.0, 2000.0)).collect();
            params.kd = (0..m).map(|_| random.uniform(1.0, 100.0)).collect();
            params.ki = (0..m).map(|_| random.uniform(0.0, 10.0)).collect();
            let columns: [[Dual<3>; 3]; 3] =
                std::array::from_fn(|_| std::array::from_fn(|_| dual_number(&mut random, 0.5)));
            let tool = Vector3::from_fn(|_, _| dual_number(&mut random, 0.5));
            let q: Vec<Dual<3>> = (0..3).map(|_| dual_number(&mut random, 2.0)).collect();
            let v: Vec<Dual<3>> = (0..3).map(|_| dual_number(&mut random, 1.0)).collect();
            let q_i: Vec<Dual<3>> = (0..m).map(|_| dual_number(&mut random, 0.05)).collect();
            let tau_o: Vec<Dual<3>> = (0..3).map(|_| dual_number(&mut random, 0.2)).collect();
            let target = TaskTarget {
                position: std::array::from_fn(|_| random.uniform(-0.5, 0.5)),
                velocity: std::array::from_fn(|_| random.uniform(-0.1, 0.1)),
            };
            let point = OperatingPoint {
                target: &target,
                q: &q,
                v: &v,
                error_integral: &q_i,
                tau_o: &tau_o,
            };
            let (mut dual, mut hand) = ([Dual::constant(f64::NAN); 3], [Dual::constant(0.0); 3]);
            task_torque::<3, Dual<3>>(&params, &columns, &tool, &point, &mut dual);
            task_torque_tangents(&params, &columns, &tool, &point, &mut hand);
            for (j, (h, d)) in hand.iter().zip(&dual).enumerate() {
                let what = format!("τ_{j}, case {case}");
                largest = largest.max(hand_tangents_within_rounding(h, d, &what));
            }
        }
        println!("largest |Δδτ_c| / max |δτ_c|: {largest:e}");
    }
}
