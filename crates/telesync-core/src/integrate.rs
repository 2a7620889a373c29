//! The classical fourth-order Runge–Kutta step for a second-order system q̈ = a(q, q̇), on
//! preallocated stages (allocation-free), shared by the simulator's plant and the energy checks.
//!
//! With x = (q, v) and ẋ = (v, a(q, v)), one step of h:
//! k₁ = ẋ(x), k₂ = ẋ(x + h/2 k₁), k₃ = ẋ(x + h/2 k₂), k₄ = ẋ(x + h k₃),
//! x ← x + h/6 (k₁ + 2 k₂ + 2 k₃ + k₄).
//! The velocity parts of k are the stage velocities themselves, so only they and the four
//! accelerations are stored.

/// The stages of one RK4 step of an n-joint system.
#[derive(Debug, Clone)]
pub struct Rk4Stages {
    q: Vec<f64>,
    v: [Vec<f64>; 3],
    a: [Vec<f64>; 4],
}

impl Rk4Stages {
    /// Stages for n joints.
    pub fn new(n: usize) -> Self {
        let z = || vec![0.0; n];
        Self {
            q: z(),
            v: [z(), z(), z()],
            a: [z(), z(), z(), z()],
        }
    }
}

/// Advances (q, v) (n each) by one RK4 step of `h` seconds; `accel(q, v, out)` writes q̈ (n).
/// On an error from `accel`, q and v are left as they were.
pub fn rk4_step<E>(
    q: &mut [f64],
    v: &mut [f64],
    stages: &mut Rk4Stages,
    h: f64,
    mut accel: impl FnMut(&[f64], &[f64], &mut [f64]) -> Result<(), E>,
) -> Result<(), E> {
    let n = q.len();
    assert!(
        v.len() == n && stages.q.len() == n,
        "RK4 stages for {} joints, state of {n}",
        stages.q.len()
    );
    let Rk4Stages {
        q: q_s,
        v: [v2, v3, v4],
        a: [a1, a2, a3, a4],
    } = stages;
    accel(q, v, a1)?;
    for i in 0..n {
        q_s[i] = q[i] + 0.5 * h * v[i];
        v2[i] = v[i] + 0.5 * h * a1[i];
    }
    accel(q_s, v2, a2)?;
    for i in 0..n {
        q_s[i] = q[i] + 0.5 * h * v2[i];
        v3[i] = v[i] + 0.5 * h * a2[i];
    }
    accel(q_s, v3, a3)?;
    for i in 0..n {
        q_s[i] = q[i] + h * v3[i];
        v4[i] = v[i] + h * a3[i];
    }
    accel(q_s, v4, a4)?;
    for i in 0..n {
        q[i] += h / 6.0 * (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
        v[i] += h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
    }
    Ok(())
}
