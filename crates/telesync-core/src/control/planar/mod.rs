//! The planar fast path of the pass along S: [`AlongS::run`] for a planar chain of N joints
//! known when compiled (the paper's slave: N = 3), in one pass of N directions (all of S's
//! columns), its buffers on the stack.
//!
//! The model's constants are gathered once ([`PlanarInverseDynamics`]); the seeds, the lifted
//! points, the Jacobian, τ_c and r = ID − τ_c are fixed-size arrays. Each value is computed in
//! f64 by the general pass's operations in their order (the same bits); the tangents along S
//! are written out by hand, the same numbers in exact arithmetic, so Ṡ_v and ∇I_a to rounding:
//! - the inverse dynamics' ([`PlanarInverseDynamics::tangents_at_constant_acceleration`]);
//! - the task torque's ([`torque`]: δτ = δJᵀ F + Jᵀ δF + δτ_O);
//! - the objective's at the links' far ends or without obstacles ([`objective`]: its gradient
//!   with respect to the points it reads, dotted with their tangents). The closest points'
//!   distances stay on dual numbers (the general pass's bits).
//!
//! It applies without the null-space damping (K_N = 0, the default), which reads the general
//! path's buffers; the closed loop's pass along S dispatches to it there.

mod objective;
mod torque;

use self::objective::objective_tangents_in_plane;
use self::torque::task_torque_tangents;
use super::control_law::{OperatingPoint, SensitivityRates};
use super::derivative_passes::AlongS;
use super::objective::{objective_terms_at, LinkPoints};
use super::params::{ControllerParams, ObstacleDistance};
use crate::dynamics::planar_chain::PlanarInverseDynamics;
use crate::kinematics::planar::{lift_points, tool_jacobian_of_points, LiftedPoints};
use crate::scalar::{derivative, seeded, Dual};
use crate::RobotModel;

/// The pass's constants and buffers for a planar chain of N joints.
#[derive(Debug, Clone)]
pub(super) struct PlanarPassAlongS<const N: usize> {
    dynamics: PlanarInverseDynamics<N>,
    /// σ_i of each joint's axis σ_i e_z.
    signs: [f64; N],
    /// The kinematics lifted along S's q rows.
    lifted: LiftedPoints<N, N>,
}

impl<const N: usize> PlanarPassAlongS<N> {
    /// The pass of `model`, or `None` unless it is a planar chain of N joints.
    pub(super) fn of(model: &RobotModel) -> Option<Self> {
        let dynamics = PlanarInverseDynamics::of(model)?;
        Some(Self {
            signs: dynamics.signs(),
            dynamics,
            lifted: LiftedPoints::zero(),
        })
    }

    /// Whether this pass applies under `params`: without the null-space damping.
    pub(super) fn applies(params: &ControllerParams) -> bool {
        params.null_space_damping == 0.0
    }

    /// Fills `rates.rate_v` (before the M⁻¹ solve), `rates.gradient` and `rates.objective`, as
    /// [`AlongS::run`] does, under parameters this pass [`applies`](Self::applies) to.
    pub(super) fn run(&mut self, along: &AlongS<'_>, rates: &mut SensitivityRates) {
        let (params, point) = (along.params, along.point);
        let m = params.task_dim().min(3);
        // On the column-major storage of S ((2N + m) rows, N columns): column d's q and q̇
        // rows, and its q_I rows.
        let ld = along.s.nrows();
        let columns: [&[f64]; N] = std::array::from_fn(|d| &along.s.as_slice()[d * ld..][..ld]);
        let rows = |d: usize, from: usize| -> &[f64; N] {
            columns[d][from..from + N].try_into().expect("N rows")
        };
        let (q_rows, v_rows): ([&[f64; N]; N], [&[f64; N]; N]) = (
            std::array::from_fn(|d| rows(d, 0)),
            std::array::from_fn(|d| rows(d, N)),
        );
        let q: [Dual<N>; N] =
            std::array::from_fn(|j| seeded(point.q[j], std::array::from_fn(|d| q_rows[d][j])));
        let v: [Dual<N>; N] =
            std::array::from_fn(|j| seeded(point.v[j], std::array::from_fn(|d| v_rows[d][j])));
        let tau_o: [Dual<N>; N] = std::array::from_fn(|j| {
            let mut e = [0.0; N];
            e[j] = 1.0;
            seeded(point.tau_o[j], e)
        });
        let mut q_i = [Dual::<N>::constant(0.0); 3];
        for k in 0..m {
            let eps = std::array::from_fn(|d| columns[d][2 * N + k]);
            q_i[k] = seeded(point.error_integral[k], eps);
        }
        let directions: [[f64; N]; N] = std::array::from_fn(|j| q[j].eps);
        let lifted = &mut self.lifted;
        lift_points(&self.signs, along.data, &directions, lifted);
        let jacobian =
            tool_jacobian_of_points(&self.signs, &lifted.position, &lifted.tool_position);
        let dual_point = OperatingPoint {
            target: point.target,
            q: &q,
            v: &v,
            error_integral: &q_i[..m],
            tau_o: &tau_o,
        };
        // τ_c, then r = ID − τ_c; with gravity compensation G(q) cancels from r.
        let mut residual = [Dual::<N>::constant(0.0); N];
        let tool = &lifted.tool_position;
        task_torque_tangents(params, &jacobian, tool, &dual_point, &mut residual);
        let qdd: [f64; N] = std::array::from_fn(|j| along.data.qdd[j]);
        let gravity = !params.gravity_compensation;
        // ID and its tangents along S's columns: the primal at the kinematics' (sin q, cos q)
        // (the lifted ones' values), the tangents along S's q rows and q̇'s seeds.
        let sin_cos = lifted.sin_cos.map(|(s, c)| (s.re, c.re));
        let id = self.dynamics.tangents_at_constant_acceleration(
            &sin_cos,
            &directions,
            &v,
            &qdd,
            gravity,
        );
        for (r, id) in residual.iter_mut().zip(&id) {
            *r = *id - *r;
        }
        let rate_v = &mut rates.rate_v.as_mut_slice()[..N * N];
        for d in 0..N {
            for j in 0..N {
                rate_v[j + d * N] = -derivative(&residual[j], d);
            }
        }
        let lifted = &self.lifted;
        let points = LinkPoints {
            tool_position: &lifted.tool_position,
            link_start: |i| &lifted.position[i],
            link_end: |i| lifted.link_end(i),
        };
        let target = &point.target.position;
        // I_a's derivatives by hand at the links' far ends (or without obstacles, where the
        // distance is not read), on dual numbers to the closest points.
        let value = match params.obstacle_distance {
            ObstacleDistance::ClosestPoint if !along.obstacles.is_empty() => {
                objective_terms_at(params, &points, &q, target, along.obstacles).total()
            }
            _ => objective_tangents_in_plane(params, &points, &q, target, along.obstacles),
        };
        rates.objective = value.re;
        for d in 0..N {
            rates.gradient[d] = derivative(&value, d);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::derivative_passes::tests::turned_planar_chain;
    use crate::dynamics::planar_chain::inverse_dynamics_at_constant_acceleration;
    use crate::robots::paper_slave;
    use crate::RobotData;

    /// The fixed-size planar inverse dynamics is the general kernel, bit for bit, value and
    /// derivatives, with and without gravity.
    #[test]
    fn the_fixed_size_inverse_dynamics_is_the_general_kernel_bit_for_bit() {
        use crate::Real;
        for model in [paper_slave(), turned_planar_chain()] {
            let chain = model.planar_chain().unwrap();
            let kernel = PlanarInverseDynamics::<3>::of(&model).unwrap();
            for state in 0..4 {
                let x =
                    |j: usize, scale: f64| scale * ((1.7 * j as f64 - 0.9 * state as f64).cos());
                let eps = |j: usize| [x(j, 0.3), x(j + 5, 0.2), x(j + 11, 0.4)];
                let q: Vec<Dual<3>> = (0..3).map(|j| seeded(x(j, 2.0), eps(j))).collect();
                let v: [Dual<3>; 3] = std::array::from_fn(|j| seeded(x(j + 3, 1.5), eps(j + 7)));
                let a: [f64; 3] = std::array::from_fn(|j| x(j + 9, 4.0));
                for gravity in [true, false] {
                    let mut general = RobotData::<Dual<3>>::new(&model);
                    for (sc, qj) in general.sin_cos.iter_mut().zip(&q) {
                        *sc = qj.sin_cos();
                    }
                    let sin_cos: [(Dual<3>, Dual<3>); 3] =
                        std::array::from_fn(|j| general.sin_cos[j]);
                    let mut fixed = [Dual::constant(f64::NAN); 3];
                    let mut force = [crate::dynamics::planar_chain::Planar::zero(); 3];
                    kernel.at_constant_acceleration(
                        &sin_cos, &v, &a, gravity, &mut force, &mut fixed,
                    );
                    inverse_dynamics_at_constant_acceleration(
                        &model,
                        chain,
                        &mut general,
                        &v,
                        &a,
                        gravity,
                    );
                    for (j, (g, f)) in general.tau.iter().zip(&fixed).enumerate() {
                        assert!(g.eps.iter().all(|e| e.abs() > 1e-6), "τ{j} moves");
                        let bits = |d: &Dual<3>| (d.re.to_bits(), d.eps.map(f64::to_bits));
                        assert_eq!(bits(g), bits(f), "τ{j}, state {state}, gravity {gravity}");
                    }
                }
            }
        }
    }
}
