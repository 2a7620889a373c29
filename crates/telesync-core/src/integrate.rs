//! The classical fourth-order Runge–Kutta step for a second-order system q̈ = a(q, q̇), on
//! preallocated stages (allocation-free), shared by the simulator's plant and the energy checks.
//!
//! With x = (q, v) and ẋ = (v, a(q, v)), one step of h:
//! k₁ = ẋ(x), k₂ = ẋ(x + h/2 k₁), k₃ = ẋ(x + h/2 k₂), k₄ = ẋ(x + h k₃),
//! x ← x + h/6 (k₁ + 2 k₂ + 2 k₃ + k₄).
//! The velocity parts of k are the stage velocities themselves, so only they and the four
//! accelerations are stored: in preallocated [`Rk4Stages`] ([`rk4_step`]) or, for N joints
//! known when compiled, on the stack ([`rk4_step_fixed`], the simulated plant's), one body for
//! both. [`rk4_step_first_order`] is the step for any first-order system ẋ = f(x) (the closed
//! loop with its PID integral, whose state is not position and velocity pairs); on x = (q, v)
//! with f = (v, a) the two give the same numbers.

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
    accel: impl FnMut(&[f64], &[f64], &mut [f64]) -> Result<(), E>,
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
    let stages = [q_s, v2, v3, v4, a1, a2, a3, a4].map(Vec::as_mut_slice);
    rk4_step_on(q, v, stages, h, accel)
}

/// [`rk4_step`] for N joints known when compiled, the stages on the stack. `accel(q, v)`
/// returns q̈. On an error from `accel`, q and v are left as they were.
#[inline]
pub fn rk4_step_fixed<const N: usize, E>(
    q: &mut [f64; N],
    v: &mut [f64; N],
    h: f64,
    mut accel: impl FnMut(&[f64; N], &[f64; N]) -> Result<[f64; N], E>,
) -> Result<(), E> {
    let mut stages = [[0.0; N]; 8];
    let stages = stages.each_mut().map(|stage| stage.as_mut_slice());
    rk4_step_on(q, v, stages, h, |q, v, a| {
        let n_each = "N joints";
        a.copy_from_slice(&accel(
            q.try_into().expect(n_each),
            v.try_into().expect(n_each),
        )?);
        Ok(())
    })
}

/// The step on (q, v) (n each) with the stages q_s, v₂, v₃, v₄, a₁, a₂, a₃, a₄ (n each).
#[inline(always)]
fn rk4_step_on<E>(
    q: &mut [f64],
    v: &mut [f64],
    [q_s, v2, v3, v4, a1, a2, a3, a4]: [&mut [f64]; 8],
    h: f64,
    mut accel: impl FnMut(&[f64], &[f64], &mut [f64]) -> Result<(), E>,
) -> Result<(), E> {
    let n = q.len();
    let (v, q_s, v2, v3, v4) = (
        &mut v[..n],
        &mut q_s[..n],
        &mut v2[..n],
        &mut v3[..n],
        &mut v4[..n],
    );
    let (a1, a2, a3, a4) = (&mut a1[..n], &mut a2[..n], &mut a3[..n], &mut a4[..n]);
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

/// The stages of one RK4 step of a first-order system of n states.
#[derive(Debug, Clone)]
pub struct Rk4FirstOrderStages {
    x: Vec<f64>,
    k: [Vec<f64>; 4],
}

impl Rk4FirstOrderStages {
    /// Stages for n states.
    pub fn new(n: usize) -> Self {
        let z = || vec![0.0; n];
        Self {
            x: z(),
            k: [z(), z(), z(), z()],
        }
    }
}

/// Advances x (n) by one RK4 step of `h` seconds of ẋ = f(x); `rate(x, out)` writes f(x) (n).
/// On an error from `rate`, x is left as it was.
pub fn rk4_step_first_order<E>(
    x: &mut [f64],
    stages: &mut Rk4FirstOrderStages,
    h: f64,
    mut rate: impl FnMut(&[f64], &mut [f64]) -> Result<(), E>,
) -> Result<(), E> {
    let n = x.len();
    assert!(
        stages.x.len() == n,
        "RK4 stages for {} states, state of {n}",
        stages.x.len()
    );
    let Rk4FirstOrderStages {
        x: x_s,
        k: [k1, k2, k3, k4],
    } = stages;
    rate(x, k1)?;
    for i in 0..n {
        x_s[i] = x[i] + 0.5 * h * k1[i];
    }
    rate(x_s, k2)?;
    for i in 0..n {
        x_s[i] = x[i] + 0.5 * h * k2[i];
    }
    rate(x_s, k3)?;
    for i in 0..n {
        x_s[i] = x[i] + h * k3[i];
    }
    rate(x_s, k4)?;
    for i in 0..n {
        x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A damped pendulum, q̈ = −sin q − 0.3 q̇.
    fn pendulum(q: f64, v: f64) -> f64 {
        -q.sin() - 0.3 * v
    }

    #[test]
    fn the_first_order_step_on_position_and_velocity_is_the_second_order_step() {
        let (mut q, mut v) = ([0.9], [-0.4]);
        let mut x = [0.9, -0.4];
        let mut stages = Rk4Stages::new(1);
        let mut first = Rk4FirstOrderStages::new(2);
        for _ in 0..1000 {
            rk4_step::<()>(&mut q, &mut v, &mut stages, 0.01, |q, v, a| {
                a[0] = pendulum(q[0], v[0]);
                Ok(())
            })
            .unwrap();
            rk4_step_first_order::<()>(&mut x, &mut first, 0.01, |x, f| {
                f[0] = x[1];
                f[1] = pendulum(x[0], x[1]);
                Ok(())
            })
            .unwrap();
        }
        assert_eq!([q[0], v[0]], x, "the same numbers, bit for bit");
    }

    /// The step with its stages on the stack against the step with preallocated stages, on a
    /// two-joint system whose joints interact.
    #[test]
    fn the_step_on_the_stack_is_the_step_on_preallocated_stages() {
        let accel = |q: &[f64], v: &[f64], a: &mut [f64]| {
            a[0] = pendulum(q[0], v[0]) + 0.2 * (q[1] - q[0]);
            a[1] = pendulum(q[1], v[1]) - 0.7 * v[0] * v[1];
        };
        let (mut q, mut v) = ([0.9, -0.3], [-0.4, 1.1]);
        let (mut qf, mut vf) = (q, v);
        let mut stages = Rk4Stages::new(2);
        for _ in 0..1000 {
            rk4_step::<()>(&mut q, &mut v, &mut stages, 0.01, |q, v, a| {
                accel(q, v, a);
                Ok(())
            })
            .unwrap();
            rk4_step_fixed::<2, ()>(&mut qf, &mut vf, 0.01, |q, v| {
                let mut a = [0.0; 2];
                accel(q, v, &mut a);
                Ok(a)
            })
            .unwrap();
        }
        assert_eq!((qf, vf), (q, v), "the same numbers, bit for bit");
    }

    #[test]
    fn a_failed_fixed_size_step_leaves_the_state_unchanged() {
        let (mut q, mut v) = ([1.0, 2.0], [3.0, 4.0]);
        let mut calls = 0;
        let result = rk4_step_fixed(&mut q, &mut v, 0.1, |_, _| {
            calls += 1;
            if calls == 4 {
                Err("singular")
            } else {
                Ok([1.0; 2])
            }
        });
        assert_eq!(result, Err("singular"));
        assert_eq!((q, v), ([1.0, 2.0], [3.0, 4.0]));
    }

    /// ẋ = λ x over 1 s in steps of h: the error of a fourth-order method falls 16-fold when h
    /// halves.
    #[test]
    fn the_first_order_step_is_fourth_order() {
        let lambda = -2.0;
        let error = |steps: usize| {
            let mut x = [1.0];
            let mut stages = Rk4FirstOrderStages::new(1);
            for _ in 0..steps {
                rk4_step_first_order::<()>(&mut x, &mut stages, 1.0 / steps as f64, |x, f| {
                    f[0] = lambda * x[0];
                    Ok(())
                })
                .unwrap();
            }
            (x[0] - lambda.exp()).abs()
        };
        let ratio = error(20) / error(40);
        assert!((14.0..18.0).contains(&ratio), "error ratio {ratio}");
    }

    #[test]
    fn a_failed_rate_leaves_the_state_unchanged() {
        let mut x = [1.0, 2.0];
        let mut stages = Rk4FirstOrderStages::new(2);
        let mut calls = 0;
        let result = rk4_step_first_order(&mut x, &mut stages, 0.1, |_, f| {
            calls += 1;
            f.fill(1.0);
            if calls == 3 {
                Err("singular")
            } else {
                Ok(())
            }
        });
        assert_eq!(result, Err("singular"));
        assert_eq!(x, [1.0, 2.0]);
    }
}
