//! The dual-number passes of the closed loop's derivatives.
//!
//! Both differentiate the inverse-dynamics residual r = ID(q, q̇, q̈) − τ_c(q, q̇, q_I, τ_O) at the
//! closed loop's q̈ (see [`super::closed_loop`]): the kinematics at q are lifted into dual numbers
//! along the seeded directions (their exact tangents, [`lift_kinematics`]), then τ_c
//! ([`control_torque`]) and the body-frame Newton–Euler recursion run on them. With q̈ held, the
//! derivative part of r along a direction (δq, δq̇, δq_I, δτ_O) is ∂r·(δq, δq̇, δq_I, δτ_O), and
//! δq̈ = −M⁻¹ ∂r·(…).
//!
//! [`ResidualPass`] holds one pass's seeded inputs and buffers, with K directions. [`AlongS`]
//! seeds ξ along the columns of S and τ_O along the unit directions, so that one pass gives the
//! velocity rows of Ṡ = A S + B (before the M⁻¹ solve) and, through the objective,
//! ∇_τO I_a = (∂I_a/∂ξ) S; the widths K of the passes give the same numbers.

use nalgebra::DMatrix;

use super::control_law::{control_torque, OperatingPoint, SensitivityRates};
use super::objective::objective_terms;
use super::obstacle::ObstacleObservation;
use super::params::ControllerParams;
use super::step::TaskTarget;
use crate::dynamics::planar_chain::inverse_dynamics_at_constant_acceleration;
use crate::dynamics::rnea_from_kinematics;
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
    pub(super) obstacles: &'a [ObstacleObservation],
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
            pass.qdd[j] = self.data.qdd[j];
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
        let value = objective_terms(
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

#[cfg(test)]
pub(crate) mod tests {
    use nalgebra::Vector3;

    use super::*;
    use crate::robots::paper_slave;

    /// A planar chain with what the paper's slave lacks: a joint about −z, a turned joint frame,
    /// offsets out of the plane and centres of mass off the link lines.
    pub(crate) fn turned_planar_chain() -> RobotModel {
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
}
