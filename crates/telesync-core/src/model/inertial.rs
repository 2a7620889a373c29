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

    /// Checks the physics a body must obey: finite non-negative mass and, for a massive body, a
    /// symmetric positive-definite rotational inertia. `joint` names the body in errors.
    pub fn validate(&self, body: &str) -> Result<(), ModelError> {
        if !(self.mass.is_finite() && self.mass >= 0.0) {
            return Err(ModelError::NonPositiveMass {
                body: body.into(),
                mass: self.mass,
            });
        }
        if self.mass == 0.0 {
            return Ok(());
        }
        let sym = 0.5 * (self.inertia + self.inertia.transpose());
        let eig = sym.symmetric_eigenvalues();
        let eigenvalues = [eig[0], eig[1], eig[2]];
        let asymmetric = (self.inertia - self.inertia.transpose()).abs().max()
            > 1e-12 * self.inertia.abs().max().max(1e-300);
        if asymmetric || eigenvalues.iter().any(|&e| !(e.is_finite() && e > 0.0)) {
            return Err(ModelError::InertiaNotPositiveDefinite {
                body: body.into(),
                eigenvalues,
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
