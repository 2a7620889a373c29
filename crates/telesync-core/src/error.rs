//! Errors of model construction and of the numerical algorithms.

use thiserror::Error;

/// Why a robot model could not be built or an algorithm could not finish.
#[derive(Debug, Clone, Error, PartialEq)]
#[non_exhaustive]
pub enum ModelError {
    /// A body's mass is negative or not finite (zero is a massless frame).
    #[error("{body} has mass {mass} kg; a mass must be finite and ≥ 0")]
    NonPositiveMass { body: String, mass: f64 },
    /// A body's inertia tensor about its centre of mass is not finite, symmetric and positive
    /// semi-definite.
    #[error("{body} has an inertia tensor that is not symmetric positive semi-definite (eigenvalues {eigenvalues:?} kg·m²)")]
    InertiaNotPositiveDefinite { body: String, eigenvalues: [f64; 3] },
    /// A body's principal moments of inertia break the triangle inequality I₁ ≤ I₂ + I₃: no
    /// distribution of mass has them.
    #[error("{body} has principal moments of inertia {moments:?} kg·m²; one exceeds the sum of the other two, which no rigid body can (triangle inequality)")]
    InertiaBreaksTriangleInequality { body: String, moments: [f64; 3] },
    /// A joint axis has zero length or is not finite.
    #[error("joint `{joint}` has axis {axis:?}; an axis must be a non-zero finite vector")]
    BadAxis { joint: String, axis: [f64; 3] },
    /// A numeric parameter is not finite or out of its range.
    #[error("joint `{joint}`: {what} is {value}, expected {expected}")]
    BadParameter {
        joint: String,
        what: &'static str,
        value: f64,
        expected: &'static str,
    },
    /// The model has no moving joint.
    #[error("the chain from `{base}` to `{tool}` has no moving joint")]
    NoJoints { base: String, tool: String },
    /// The chain has more moving joints than the algorithms' fixed-size buffers take.
    #[error("the chain from `{base}` to `{tool}` has {count} moving joints; telesync takes at most {max}")]
    TooManyJoints {
        base: String,
        tool: String,
        count: usize,
        max: usize,
    },
    /// A joint moves no inertia at any configuration: M(q) has a zero row and forward dynamics
    /// is undefined.
    #[error("joint `{joint}` moves no inertia (every body after it is massless, or lies on its axis, and it has no rotor inertia): the mass matrix is singular and forward dynamics undefined; give it a rotor inertia or end the chain before it")]
    JointMovesNoInertia { joint: String },
    /// A joint moves only inertia that the joints before it already move in the same way: M(q)
    /// is singular at every configuration tried.
    #[error("joint `{joint}` moves no inertia that the joints before it do not already move the same way (mass matrix singular at pivot {index}): forward dynamics undefined")]
    JointsMoveSameInertia { joint: String, index: usize },
    /// A vector argument has the wrong length.
    #[error("{what} has {given} entries, the model needs {required}")]
    SizeMismatch {
        what: &'static str,
        given: usize,
        required: usize,
    },
    /// A joint value is not finite.
    #[error("{what}[{index}] is not finite ({value})")]
    NonFinite {
        what: &'static str,
        index: usize,
        value: f64,
    },
    /// The mass matrix lost positive definiteness during the Cholesky factorization.
    #[error("mass matrix is not positive definite (pivot {index} is {pivot})")]
    NotPositiveDefinite { index: usize, pivot: f64 },
}

/// Checks that `x` has `required` entries, all finite.
pub fn check_vector(what: &'static str, x: &[f64], required: usize) -> Result<(), ModelError> {
    if x.len() != required {
        return Err(ModelError::SizeMismatch {
            what,
            given: x.len(),
            required,
        });
    }
    if let Some((index, &value)) = x.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(ModelError::NonFinite { what, index, value });
    }
    Ok(())
}
