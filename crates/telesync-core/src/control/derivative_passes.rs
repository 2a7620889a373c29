//! The dual-number passes of the closed loop's derivatives.
//!
//! Both differentiate the inverse-dynamics residual r = ID(q, q̇, q̈) − τ_c(q, q̇, q_I, τ_O) at the
//! closed loop's q̈ (see [`super::closed_loop`]): the kinematics at q are lifted into dual numbers
//! along the seeded directions (their exact tangents, [`lift_kinematics`]), then τ_c and the
//! body-frame Newton–Euler recursion run on them. [`ResidualPass`] holds one pass's seeded inputs
//! and buffers; [`AlongS`] seeds ξ along the columns of S and τ_O along the unit directions, so
//! that one pass gives the velocity rows of Ṡ = A S + B and, through the objective, ∇_τO I_a.
//! [`PlanarPassAlongS`] is that pass for a planar chain of three joints (the paper's slave) with
//! its sizes known when compiled and its buffers on the stack: the same operations, so the
//! same bits, but for the tangents of the inverse dynamics, of τ_c and of the objective,
//! which it writes out by hand (the same numbers to rounding).

use nalgebra::DMatrix;

use super::closed_loop::{
    control_torque, task_torque_tangents, OperatingPoint, SensitivityRates, DERIVATIVE_CHUNK,
    SENSITIVITY_CHUNK,
};
use super::objective::{objective_tangents_in_plane, objective_terms_at, LinkPoints};
use super::{ControllerParams, ObstacleDistance, TaskTarget};
use crate::dynamics::planar_chain::{
    inverse_dynamics_at_constant_acceleration, PlanarInverseDynamics,
};
use crate::dynamics::rnea_from_kinematics;
use crate::kinematics::planar::{lift_points, tool_jacobian_of_points, LiftedPoints};
use crate::kinematics::{lift_kinematics, tool_jacobian, Lift};
use crate::scalar::{derivative, seeded, Dual};
use crate::{RobotData, RobotModel};

/// Dual-number inputs and buffers of one pass of the inverse-dynamics residual
/// r = ID(q, q̇, q̈) − τ_c(q, q̇, q_I, τ_O), with K directions.
#[derive(Debug, Clone)]
pub(super) struct ResidualPass<const K: usize> {
    pub(super) data: RobotData<Dual<K>>,
    /// Seeded inputs: q, q̇ and τ_O (n each), q_I (m).
    pub(super) q: Vec<Dual<K>>,
    pub(super) v: Vec<Dual<K>>,
    /// q̈ (n), held constant: the passes differentiate along q, q̇, q_I and τ_O only.
    pub(super) qdd: Vec<f64>,
    /// q̈ as dual numbers, for the general inverse dynamics.
    qdd_lifted: Vec<Dual<K>>,
    pub(super) q_i: Vec<Dual<K>>,
    pub(super) tau_o: Vec<Dual<K>>,
    /// τ_c, then r.
    pub(super) residual: Vec<Dual<K>>,
}

impl<const K: usize> ResidualPass<K> {
    pub(super) fn new(model: &RobotModel, m: usize) -> Self {
        let n = model.dof();
        let zeros = |len| vec![Dual::<K>::constant(0.0); len];
        Self {
            data: RobotData::new(model),
            q: zeros(n),
            v: zeros(n),
            qdd: vec![0.0; n],
            qdd_lifted: zeros(n),
            q_i: zeros(m),
            tau_o: zeros(n),
            residual: zeros(n),
        }
    }

    /// r into `self.residual`, from the seeded inputs and the f64 kinematics `kinematics` at
    /// q lifted along the q seeds' derivative parts.
    pub(super) fn evaluate(
        &mut self,
        model: &RobotModel,
        params: &ControllerParams,
        kinematics: &RobotData<f64>,
        target: &TaskTarget,
    ) {
        let q = &self.q;
        // The planar tool Jacobian reads the points only (its axes are ±e_z); the general one
        // also the axes.
        let parts = if model.planar_chain().is_some() {
            Lift::Points
        } else {
            Lift::Jacobian
        };
        lift_kinematics(model, kinematics, |k, i| q[i].eps[k], parts, &mut self.data);
        tool_jacobian(model, &mut self.data);
        let point = OperatingPoint {
            target,
            q: &self.q,
            v: &self.v,
            error_integral: &self.q_i,
            tau_o: &self.tau_o,
        };
        control_torque(params, &self.data, &point, &mut self.residual);
        // With gravity compensation G(q) is in both ID and τ_c: it cancels from r.
        let gravity = !params.gravity_compensation;
        if let Some(chain) = model.planar_chain() {
            inverse_dynamics_at_constant_acceleration(
                model,
                chain,
                &mut self.data,
                &self.v,
                &self.qdd,
                gravity,
            );
        } else {
            for (lifted, &qdd) in self.qdd_lifted.iter_mut().zip(&self.qdd) {
                *lifted = Dual::constant(qdd);
            }
            let (q, v, qdd) = (&self.q, &self.v, &self.qdd_lifted);
            rnea_from_kinematics(model, &mut self.data, q, v, qdd, gravity);
        }
        for (r, id) in self.residual.iter_mut().zip(self.data.tau.iter()) {
            *r = *id - *r;
        }
    }
}

/// The arguments of one pass along S.
pub(super) struct AlongS<'a> {
    pub(super) model: &'a RobotModel,
    pub(super) params: &'a ControllerParams,
    pub(super) data: &'a RobotData<f64>,
    pub(super) s: &'a DMatrix<f64>,
    pub(super) point: &'a OperatingPoint<'a>,
    pub(super) obstacles: &'a [super::ObstacleObservation],
}

impl AlongS<'_> {
    /// Fills `rates.rate_v` (before the M⁻¹ solve), `rates.gradient` and `rates.objective`.
    pub(super) fn run<const K: usize>(
        &self,
        pass: &mut ResidualPass<K>,
        rates: &mut SensitivityRates,
    ) {
        let n = self.model.dof();
        for j in 0..n {
            pass.qdd[j] = rates.stiff.qdd[j];
        }
        if n == K {
            // All of S's columns in one pass, its width a compile-time constant.
            self.pass_columns(pass, rates, 0, K);
        } else {
            for start in (0..n).step_by(K) {
                self.pass_columns(pass, rates, start, K.min(n - start));
            }
        }
    }

    /// The pass along columns `start..start + width` of S (width ≤ K).
    #[inline(always)]
    fn pass_columns<const K: usize>(
        &self,
        pass: &mut ResidualPass<K>,
        rates: &mut SensitivityRates,
        start: usize,
        width: usize,
    ) {
        let n = self.model.dof();
        let m = self.params.task_dim();
        let point = self.point;
        // On the column-major storage of S ((2n + m) rows) and of Ṡ's velocity rows (n rows).
        let (s, ld) = (self.s.as_slice(), self.s.nrows());
        let columns = &s[start * ld..(start + width) * ld];
        let column = |row: usize| {
            let mut eps = [0.0; K];
            for (d, e) in eps.iter_mut().enumerate().take(width) {
                *e = columns[row + d * ld];
            }
            eps
        };
        for j in 0..n {
            pass.q[j] = seeded(point.q[j], column(j));
            pass.v[j] = seeded(point.v[j], column(n + j));
            let mut e = [0.0; K];
            if (start..start + width).contains(&j) {
                e[j - start] = 1.0;
            }
            pass.tau_o[j] = seeded(point.tau_o[j], e);
        }
        for k in 0..m {
            pass.q_i[k] = seeded(point.error_integral[k], column(2 * n + k));
        }
        pass.evaluate(self.model, self.params, self.data, point.target);
        let rate_v = &mut rates.rate_v.as_mut_slice()[start * n..(start + width) * n];
        for (d, rate) in rate_v.chunks_exact_mut(n).enumerate() {
            for (r, residual) in rate.iter_mut().zip(&pass.residual) {
                *r = -derivative(residual, d);
            }
        }
        let value = super::objective::objective_terms(
            self.params,
            &pass.data,
            &pass.q,
            &point.target.position,
            self.obstacles,
        )
        .total();
        rates.objective = value.re;
        for d in 0..width {
            rates.gradient[start + d] = derivative(&value, d);
        }
    }
}

/// [`AlongS::run`] for a planar chain of N joints known when compiled, in one pass of N
/// directions (all of S's columns), on the stack: the model's constants gathered once
/// ([`PlanarInverseDynamics`]), the seeds, the lifted points, the Jacobian, τ_c and r in
/// fixed-size arrays rather than `RobotData`'s vectors, the loops without index checks.
///
/// Each value is computed in f64 by the general pass's operations in the same order (the same
/// bits); the tangents along S are written out by hand, the same numbers in exact arithmetic,
/// so Ṡ_v and ∇I_a to rounding:
/// - the inverse dynamics' ([`PlanarInverseDynamics::tangents_at_constant_acceleration`]);
/// - τ_c's task torque's ([`task_torque_tangents`]);
/// - the objective's at the links' far ends or without obstacles: its gradient with respect to
///   the points it reads, dotted with their tangents ([`objective_tangents_in_plane`]). The
///   closest points' distances stay on dual numbers (the general pass's bits).
///
/// Without the null-space damping (K_N = 0, the default), which reads the general path's
/// buffers.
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
    /// [`AlongS::run`] does (the pass of [`Self::applies`] parameters only).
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
        let qdd: [f64; N] = std::array::from_fn(|j| rates.stiff.qdd[j]);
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
            in_plane: true,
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

/// The buffers of the pass along S: as many columns of S a pass as the chain has joints up to
/// three (no unused directions for the paper's slave; on the stack for a planar chain of three
/// joints), then four, then eight a pass (fewer, wider passes). Each derivative part is
/// computed by its own operations, whatever the width: the widths give the same numbers.
#[derive(Debug, Clone)]
pub(super) enum SPass {
    Three(Box<ResidualPass<3>>),
    PlanarThree(Box<ResidualPass<3>>, Box<PlanarPassAlongS<3>>),
    Narrow(Box<ResidualPass<SENSITIVITY_CHUNK>>),
    Wide(Box<ResidualPass<DERIVATIVE_CHUNK>>),
}

impl SPass {
    /// The pass for `model` with m task axes.
    pub(super) fn new(model: &RobotModel, m: usize) -> Self {
        match model.dof() {
            0..=3 => {
                let pass = Box::new(ResidualPass::new(model, m));
                match PlanarPassAlongS::of(model) {
                    Some(planar) => Self::PlanarThree(pass, Box::new(planar)),
                    None => Self::Three(pass),
                }
            }
            n if n <= SENSITIVITY_CHUNK => Self::Narrow(Box::new(ResidualPass::new(model, m))),
            _ => Self::Wide(Box::new(ResidualPass::new(model, m))),
        }
    }

    /// [`AlongS::run`] on this pass's buffers.
    pub(super) fn run(&mut self, along: &AlongS<'_>, rates: &mut SensitivityRates) {
        match self {
            Self::PlanarThree(_, planar) if PlanarPassAlongS::<3>::applies(along.params) => {
                planar.run(along, rates)
            }
            Self::Three(pass) | Self::PlanarThree(pass, _) => along.run(pass, rates),
            Self::Narrow(pass) => along.run(pass, rates),
            Self::Wide(pass) => along.run(pass, rates),
        }
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{DMatrix, DVector, Vector3};

    use super::*;
    use crate::control::analysis::ClosedLoop;
    use crate::control::closed_loop::Linearization;
    use crate::control::ObstacleObservation;
    use crate::robots::paper_slave;
    use crate::scalar::Dual;

    /// A planar chain with what the paper's slave lacks: a joint about −z, a turned joint frame,
    /// offsets out of the plane and centres of mass off the link lines.
    fn turned_planar_chain() -> RobotModel {
        use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion};
        let joint = |i: usize, xyz: [f64; 3], turn: f64, axis: f64, com: [f64; 3]| {
            let origin = Isometry3::from_parts(
                Translation3::new(xyz[0], xyz[1], xyz[2]),
                UnitQuaternion::from_euler_angles(0.0, 0.0, turn),
            );
            let body = crate::Inertial {
                mass: 0.4 + 0.3 * i as f64,
                com: Vector3::from(com),
                inertia: Matrix3::new(0.01, 0.001, 0.002, 0.001, 0.02, 0.003, 0.002, 0.003, 0.015),
            };
            crate::Joint::revolute(format!("j{i}"), origin, Vector3::z() * axis, body)
                .unwrap()
                .with_damping(0.1 * (i + 1) as f64)
                .unwrap()
                .with_armature(0.002 * (i + 1) as f64)
                .unwrap()
        };
        let joints = vec![
            joint(0, [0.05, -0.02, 0.1], 0.0, 1.0, [0.1, 0.02, 0.03]),
            joint(1, [0.3, 0.01, 0.05], 0.7, -1.0, [0.12, -0.03, 0.0]),
            joint(2, [0.25, -0.04, 0.0], -1.9, 1.0, [0.08, 0.05, -0.02]),
        ];
        let tool = Isometry3::translation(0.1, 0.0, 0.0);
        let model = RobotModel::new(
            "turned",
            "base",
            "tool",
            joints,
            tool,
            [0.5, -9.81, 0.3].into(),
        )
        .unwrap();
        assert!(model.planar_chain().is_some());
        model
    }

    /// The pass's planar inverse dynamics (q̈ constant, the first body's parent motion the base's)
    /// gives what the general planar inverse dynamics on dual numbers gives, bit for bit, value
    /// and derivatives, with and without gravity.
    #[test]
    fn the_inverse_dynamics_at_constant_acceleration_is_the_dual_inverse_dynamics() {
        use crate::dynamics::planar_chain::inverse_dynamics_at_constant_acceleration;
        use crate::Real;
        for model in [paper_slave(), turned_planar_chain()] {
            let chain = model.planar_chain().unwrap();
            for state in 0..4 {
                let x =
                    |j: usize, scale: f64| scale * ((1.3 * j as f64 + 0.7 * state as f64).sin());
                let eps = |j: usize| [x(j, 0.3), x(j + 5, 0.2), x(j + 11, 0.4)];
                let q: Vec<Dual<3>> = (0..3).map(|j| seeded(x(j, 2.0), eps(j))).collect();
                let v: Vec<Dual<3>> = (0..3).map(|j| seeded(x(j + 3, 1.5), eps(j + 7))).collect();
                let a: Vec<f64> = (0..3).map(|j| x(j + 9, 4.0)).collect();
                let a_dual: Vec<Dual<3>> = a.iter().map(|&a| Dual::constant(a)).collect();
                for gravity in [true, false] {
                    let mut general = RobotData::<Dual<3>>::new(&model);
                    for (sc, qj) in general.sin_cos.iter_mut().zip(&q) {
                        *sc = qj.sin_cos();
                    }
                    let mut fast = general.clone();
                    rnea_from_kinematics(&model, &mut general, &q, &v, &a_dual, gravity);
                    inverse_dynamics_at_constant_acceleration(
                        &model, chain, &mut fast, &v, &a, gravity,
                    );
                    for (j, (g, f)) in general.tau.iter().zip(fast.tau.iter()).enumerate() {
                        assert!(g.eps.iter().all(|e| e.abs() > 1e-6), "τ{j} moves");
                        let bits = |d: &Dual<3>| (d.re.to_bits(), d.eps.map(f64::to_bits));
                        assert_eq!(bits(g), bits(f), "τ{j}, state {state}, gravity {gravity}");
                    }
                }
            }
        }
    }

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

    /// The pass along S of a planar chain of three joints on the stack gives the general pass's
    /// I_a bit for bit (the same operations), and its Ṡ_v and ∇I_a to rounding: 1e-13 of the
    /// largest |Ṡ_v|, of the largest |∇I_a| (the tangents of the inverse dynamics, of τ_c and,
    /// at the links' far ends, of I_a are written out by hand there, the same numbers in exact
    /// arithmetic, not the same operations). The paper's slave and a turned chain, one to three task axes, both
    /// obstacle distances, with and without gravity compensation, at several states.
    #[test]
    fn the_planar_pass_along_s_is_the_general_pass_to_rounding_and_its_objective_bit_for_bit() {
        use crate::control::ObstacleDistance;
        let (mut checked, mut largest, mut largest_gradient) = (0, 0.0_f64, 0.0_f64);
        for model in [paper_slave(), turned_planar_chain()] {
            let mut planar = PlanarPassAlongS::<3>::of(&model).unwrap();
            for (axes, distance, compensation) in [
                (vec![0, 1], ObstacleDistance::LinkEnd, false),
                (vec![0, 1], ObstacleDistance::ClosestPoint, true),
                (vec![1], ObstacleDistance::LinkEnd, true),
                (vec![0, 1, 2], ObstacleDistance::ClosestPoint, false),
            ] {
                let m = axes.len();
                let params = ControllerParams {
                    task_axes: axes,
                    kp: vec![1000.0, 800.0, 600.0][..m].to_vec(),
                    kd: vec![40.0, 30.0, 20.0][..m].to_vec(),
                    ki: vec![5.0, 3.0, 1.0][..m].to_vec(),
                    master_offset: vec![0.05, -0.1, 0.0][..m].to_vec(),
                    obstacle_distance: distance,
                    gravity_compensation: compensation,
                    ..ControllerParams::paper(3)
                };
                assert!(PlanarPassAlongS::<3>::applies(&params));
                let mut closed_loop = ClosedLoop::new(model.clone(), params.clone()).unwrap();
                for state in 0..5 {
                    let x = |j: usize, scale: f64| {
                        scale * ((0.9 * j as f64 + 1.3 * state as f64 + 0.2).sin())
                    };
                    let target = TaskTarget {
                        position: [x(20, 0.3), x(21, 0.3), x(22, 0.1)],
                        velocity: [x(23, 0.05), x(24, 0.05), x(25, 0.05)],
                    };
                    let q: Vec<f64> = (0..3).map(|j| x(j, 1.2)).collect();
                    let v: Vec<f64> = (0..3).map(|j| x(j + 3, 0.8)).collect();
                    let q_i: Vec<f64> = (0..m).map(|k| x(k + 6, 0.02)).collect();
                    let tau_o: Vec<f64> = (0..3).map(|j| x(j + 9, 0.1)).collect();
                    let point = OperatingPoint {
                        target: &target,
                        q: &q,
                        v: &v,
                        error_integral: &q_i,
                        tau_o: &tau_o,
                    };
                    closed_loop.evaluate_torque(&point);
                    closed_loop.dynamics_at_torque(&q, &v).unwrap();
                    let s = DMatrix::from_fn(6 + m, 3, |i, j| 0.02 * x(i + 7 * j + 30, 1.0));
                    let all_obstacles = [
                        ObstacleObservation {
                            position: Vector3::new(x(40, 0.3), x(41, 0.3), 0.0),
                            radius: 0.02,
                            stamp: 0.0,
                        },
                        ObstacleObservation {
                            position: Vector3::new(x(42, 0.4), x(43, 0.4), x(44, 0.1)),
                            radius: 0.03,
                            stamp: 0.0,
                        },
                    ];
                    // Every other state without obstacles: then the distance is not read,
                    // and the pass takes its hand-written objective for either distance.
                    let obstacles: &[ObstacleObservation] =
                        if state % 2 == 0 { &all_obstacles } else { &[] };
                    let along = AlongS {
                        model: closed_loop.model(),
                        params: closed_loop.params(),
                        data: closed_loop.data(),
                        s: &s,
                        point: &point,
                        obstacles,
                    };
                    let rates = || {
                        let mut stiff = Linearization::new(3, m);
                        stiff.qdd.copy_from(&along.data.qdd);
                        SensitivityRates {
                            stiff,
                            rate_v: DMatrix::from_element(3, 3, f64::NAN),
                            gradient: DVector::from_element(3, f64::NAN),
                            objective: f64::NAN,
                        }
                    };
                    let (mut general, mut fixed) = (rates(), rates());
                    along.run(&mut ResidualPass::<3>::new(along.model, m), &mut general);
                    planar.run(&along, &mut fixed);
                    assert!(general.rate_v.iter().all(|r| r.abs() > 1e-9));
                    assert!(general.gradient.iter().all(|g| g.abs() > 1e-12));
                    let case = format!("{}, {:?}, state {state}", model.name, params.task_axes);
                    let scale = general.rate_v.amax();
                    let difference = (&fixed.rate_v - &general.rate_v).amax();
                    assert!(
                        difference <= 1e-13 * scale,
                        "Ṡ_v, {case}: {} against {} (|Ṡ_v| up to {scale})",
                        fixed.rate_v,
                        general.rate_v
                    );
                    largest = largest.max(difference / scale);
                    let gradient_scale = general.gradient.amax();
                    let gradient_difference = (&fixed.gradient - &general.gradient).amax();
                    assert!(
                        gradient_difference <= 1e-13 * gradient_scale,
                        "∇I_a, {case}: {} against {}",
                        fixed.gradient,
                        general.gradient
                    );
                    largest_gradient = largest_gradient.max(gradient_difference / gradient_scale);
                    assert_eq!(
                        fixed.objective.to_bits(),
                        general.objective.to_bits(),
                        "{case}"
                    );
                    checked += 1;
                }
            }
        }
        assert_eq!(checked, 2 * 4 * 5);
        println!("largest |ΔṠ_v| / max |Ṡ_v|: {largest:e}");
        println!("largest |Δ∇I_a| / max |∇I_a|: {largest_gradient:e}");
    }

    /// On a planar chain the tool Jacobian of the kinematics lifted without the joint axes (what
    /// the passes lift) is the one lifted with them, bit for bit.
    #[test]
    fn the_planar_tool_jacobian_needs_no_lifted_axes() {
        use crate::kinematics::forward_kinematics;
        for model in [paper_slave(), turned_planar_chain()] {
            let mut kinematics = RobotData::<f64>::new(&model);
            forward_kinematics(&model, &mut kinematics, &[0.4, -1.1, 0.8]);
            let direction = |k: usize, i: usize| 0.3 * (k as f64 + 1.0) - 0.2 * i as f64;
            let lifted = |parts| {
                let mut data = RobotData::<Dual<3>>::new(&model);
                lift_kinematics(&model, &kinematics, direction, parts, &mut data);
                tool_jacobian(&model, &mut data);
                data.jacobian
            };
            let (points, with_axes) = (lifted(Lift::Points), lifted(Lift::Jacobian));
            assert!(with_axes
                .iter()
                .all(|x| x.eps.iter().any(|e| e.abs() > 1e-3) || x.re == 0.0));
            let bits = |d: &Dual<3>| (d.re.to_bits(), d.eps.map(f64::to_bits));
            for (p, a) in points.iter().zip(with_axes.iter()) {
                assert_eq!(bits(p), bits(a));
            }
        }
    }

    /// The pass along S of the paper's slave with three directions (one pass of a compile-time
    /// width) gives what the passes of four and eight directions give (a width read at run time).
    #[test]
    fn the_one_pass_of_full_width_gives_the_wider_passes_numbers() {
        let mut closed_loop = ClosedLoop::new(paper_slave(), ControllerParams::paper(3)).unwrap();
        let target = TaskTarget {
            position: [0.2, -0.3, 0.0],
            velocity: [0.01, -0.02, 0.0],
        };
        let (q, v) = ([0.4, -0.9, 1.0], [0.7, -0.3, 0.2]);
        let point = OperatingPoint {
            target: &target,
            q: &q,
            v: &v,
            error_integral: &[0.01, -0.02],
            tau_o: &[0.05, -0.03, 0.02],
        };
        closed_loop.evaluate_torque(&point);
        closed_loop.dynamics_at_torque(&q, &v).unwrap();
        let s = DMatrix::from_fn(8, 3, |i, j| 0.01 * (i as f64 - 2.5 * j as f64 + 0.3));
        let obstacles = [ObstacleObservation {
            position: Vector3::new(0.05, -0.2, 0.0),
            radius: 0.02,
            stamp: 0.0,
        }];
        let along = AlongS {
            model: closed_loop.model(),
            params: closed_loop.params(),
            data: closed_loop.data(),
            s: &s,
            point: &point,
            obstacles: &obstacles,
        };
        let rates = || {
            let mut stiff = Linearization::new(3, 2);
            stiff.qdd.copy_from(&along.data.qdd);
            SensitivityRates {
                stiff,
                rate_v: DMatrix::zeros(3, 3),
                gradient: DVector::zeros(3),
                objective: 0.0,
            }
        };
        let (mut three, mut four, mut eight) = (rates(), rates(), rates());
        along.run(&mut ResidualPass::<3>::new(along.model, 2), &mut three);
        along.run(&mut ResidualPass::<4>::new(along.model, 2), &mut four);
        along.run(&mut ResidualPass::<8>::new(along.model, 2), &mut eight);
        assert!(three.rate_v.amax() > 1e-3 && three.gradient.amax() > 1e-6);
        for (wide, k) in [(&four, 4), (&eight, 8)] {
            assert_eq!(three.rate_v, wide.rate_v, "Ṡ_v, {k} directions");
            assert_eq!(three.gradient, wide.gradient, "∇I_a, {k} directions");
            assert_eq!(three.objective, wide.objective, "I_a, {k} directions");
        }
    }
}
