//! Rigid-body inertial parameters.

use nalgebra::{Isometry3, Matrix3, Vector3};

use crate::ModelError;

/// Mass properties of one rigid body, expressed in the body's own frame B.
#[derive(Debug, Clone, PartialEq)]
pub struct Inertial {
    /// Mass (kg), ≥ 0.
    pub mass: f64,
    /// Centre of mass p_BC in the body frame (m).
    pub com: Vector3<f64>,
    /// Rotational inertia about the centre of mass, axes of B (kg·m², 3 × 3 symmetric).
    pub inertia: Matrix3<f64>,
}

impl Inertial {
    /// A body with no mass (a pure frame).
    pub fn massless() -> Self {
        Self {
            mass: 0.0,
            com: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        }
    }

    /// Relative tolerance of the physical-consistency checks of [`Inertial::validate`], as a
    /// fraction of the trace of the tensor: moments rounded to four or five significant digits,
    /// as URDFs write them, pass.
    pub const TOLERANCE: f64 = 1e-4;

    /// Checks the physics a body must obey: a finite mass m ≥ 0 (zero is a massless frame) and a
    /// finite symmetric rotational inertia whose principal moments I₁, I₂, I₃ are ≥ 0 (positive
    /// semi-definite: a point mass has all three zero) and obey the triangle inequality
    /// I₁ ≤ I₂ + I₃ (I₁ = ∫(y² + z²) dm ≤ ∫(x² + z²) dm + ∫(x² + y²) dm), both within
    /// [`Inertial::TOLERANCE`] × (I₁ + I₂ + I₃). `body` names the body in errors.
    pub fn validate(&self, body: &str) -> Result<(), ModelError> {
        if !(self.mass.is_finite() && self.mass >= 0.0) {
            return Err(ModelError::NonPositiveMass {
                body: body.into(),
                mass: self.mass,
            });
        }
        let not_psd = |eigenvalues| ModelError::InertiaNotPositiveDefinite {
            body: body.into(),
            eigenvalues,
        };
        if self.inertia.iter().any(|x| !x.is_finite()) || self.com.iter().any(|x| !x.is_finite()) {
            return Err(not_psd([f64::NAN; 3]));
        }
        let sym = 0.5 * (self.inertia + self.inertia.transpose());
        let eig = sym.symmetric_eigenvalues();
        let mut moments = [eig[0], eig[1], eig[2]];
        moments.sort_by(f64::total_cmp);
        let asymmetric = (self.inertia - self.inertia.transpose()).abs().max()
            > 1e-12 * self.inertia.abs().max().max(1e-300);
        let tolerance = Self::TOLERANCE * moments.iter().map(|m| m.abs()).sum::<f64>();
        if asymmetric || moments[0] < -tolerance {
            return Err(not_psd(moments));
        }
        if moments[2] > moments[0] + moments[1] + tolerance {
            return Err(ModelError::InertiaBreaksTriangleInequality {
                body: body.into(),
                moments,
            });
        }
        Ok(())
    }

    /// The same body described in a frame A, given the pose X_AB of B in A.
    pub fn expressed_in(&self, x_ab: &Isometry3<f64>) -> Self {
        let r = x_ab.rotation.to_rotation_matrix().into_inner();
        Self {
            mass: self.mass,
            com: x_ab.transform_point(&self.com.into()).coords,
            inertia: r * self.inertia * r.transpose(),
        }
    }

    /// The composite of two bodies expressed in the same frame (parallel-axis theorem).
    pub fn merged(&self, other: &Self) -> Self {
        let mass = self.mass + other.mass;
        if mass == 0.0 {
            return Self::massless();
        }
        let com = (self.com * self.mass + other.com * other.mass) / mass;
        let shift = |b: &Self| {
            let d = b.com - com;
            b.inertia + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * b.mass
        };
        Self {
            mass,
            com,
            inertia: shift(self) + shift(other),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    fn rod(mass: f64, length: f64) -> Inertial {
        // A thin rod along x: m l²/12 about y and z, nothing about x.
        let i = mass * length * length / 12.0;
        Inertial {
            mass,
            com: Vector3::zeros(),
            inertia: Matrix3::from_diagonal(&Vector3::new(0.0, i, i)),
        }
    }

    #[test]
    fn a_fixed_child_merges_by_the_parallel_axis_theorem() {
        // Parent: a 2 kg cube of side 0.1 m centred 0.05 m above the joint. Child, welded 0.3 m
        // along x and turned 90° about z: a 0.5 kg rod of 0.2 m, along the child's x axis.
        let side: f64 = 0.1;
        let cube = Inertial {
            mass: 2.0,
            com: Vector3::new(0.0, 0.0, 0.05),
            inertia: Matrix3::identity() * (2.0 * side * side / 6.0),
        };
        let weld = Isometry3::from_parts(
            Translation3::new(0.3, 0.0, 0.0),
            UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2),
        );
        let child = rod(0.5, 0.2).expressed_in(&weld);
        let composite = cube.merged(&child);
        // Total mass and centre of mass: Σ m, Σ m c / Σ m.
        assert_eq!(composite.mass, 2.5);
        let com = Vector3::new(0.5 * 0.3 / 2.5, 0.0, 2.0 * 0.05 / 2.5);
        assert!((composite.com - com).norm() < 1e-15, "{}", composite.com);
        // The rod now lies along the parent's y axis. Inertia about the joint (the origin), each
        // body by Steiner: I_O = I_C + m (|c|² 1 − c cᵀ).
        let about_origin = |b: &Inertial| {
            b.inertia
                + (Matrix3::identity() * b.com.norm_squared() - b.com * b.com.transpose()) * b.mass
        };
        let rod_i = 0.5 * 0.04 / 12.0;
        let cube_i = 2.0 * side * side / 6.0;
        let expected = Matrix3::new(
            cube_i + rod_i + 2.0 * 0.05 * 0.05,
            0.0,
            0.0,
            0.0,
            cube_i + 2.0 * 0.05 * 0.05 + 0.5 * 0.3 * 0.3,
            0.0,
            0.0,
            0.0,
            cube_i + rod_i + 0.5 * 0.3 * 0.3,
        );
        assert!(
            (about_origin(&composite) - expected).abs().max() < 1e-15,
            "{}",
            about_origin(&composite)
        );
        composite.validate("the composite").unwrap();
    }

    #[test]
    fn point_masses_and_massless_frames_are_bodies() {
        let point = Inertial {
            mass: 0.1,
            com: Vector3::new(0.0, 0.0, 0.02),
            inertia: Matrix3::zeros(),
        };
        point.validate("a point mass").unwrap();
        Inertial::massless().validate("a frame").unwrap();
        rod(1.0, 0.3).validate("a thin rod").unwrap();
    }

    #[test]
    fn a_tensor_no_body_can_have_is_refused() {
        let mut flat = rod(1.0, 0.3);
        flat.inertia[(0, 0)] = 0.1; // 0.1 > 2 × 0.0075
        let error = flat.validate("link `l`").unwrap_err();
        assert!(
            matches!(error, ModelError::InertiaBreaksTriangleInequality { .. }),
            "{error}"
        );
        // A thin plate has I_z = I_x + I_y exactly; rounded to five digits it passes, off by
        // 0.014 % it does not.
        let plate = |iz| Inertial {
            mass: 1.0,
            com: Vector3::zeros(),
            inertia: Matrix3::from_diagonal(&Vector3::new(0.001234, 0.002346, iz)),
        };
        plate(0.0035801).validate("a plate").unwrap();
        assert!(plate(0.003581).validate("a plate").is_err());
        let mut negative = rod(1.0, 0.3);
        negative.inertia[(1, 1)] = -0.01;
        assert!(matches!(
            negative.validate("l").unwrap_err(),
            ModelError::InertiaNotPositiveDefinite { .. }
        ));
        let mut nan = rod(1.0, 0.3);
        nan.inertia[(2, 2)] = f64::NAN;
        assert!(nan.validate("l").is_err());
        let heavy = Inertial {
            mass: -1.0,
            ..Inertial::massless()
        };
        assert!(matches!(
            heavy.validate("l").unwrap_err(),
            ModelError::NonPositiveMass { .. }
        ));
    }
}
