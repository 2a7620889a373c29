use nalgebra::{Const, DMatrix, DVector, Dyn};

use super::act::{act, guard, Dynamics};
use super::envelope::{
    joint_share, largest_fitting_share, mass_times_plus_bias, AtState, Shares, MAX_BRAKE_FACTOR,
};
use super::*;
use crate::control::ControllerParams;
use crate::dynamics::forward_dynamics;
use crate::robots::{paper_slave, uniform_chain};
use crate::{RobotData, RobotModel};

/// States across the range, at rest and moving towards and away from the limits, and
/// torques from gentle to the effort limits: silent, braking, scaled-back and saturated ticks.
fn cases(n: usize, limit: f64) -> Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let mut cases = Vec::new();
    for k in 0..64 {
        let phase = k as f64 * 0.77;
        let reach = limit * (0.5 + 0.5 * ((k % 8) as f64 / 7.0));
        let q = (0..n).map(|i| reach * (phase + i as f64).sin()).collect();
        let speed = [0.0, 0.5, 2.0, 6.0][k % 4];
        let v = (0..n)
            .map(|i| speed * (1.3 * phase - i as f64).cos())
            .collect();
        let push = [0.1, 1.0, 5.0, 30.0][(k / 4) % 4];
        let tau = (0..n)
            .map(|i| push * (0.4 * phase + 2.0 * i as f64).cos())
            .collect();
        cases.push((q, v, tau));
    }
    cases
}

/// `tau` (n) with each joint's torque cut to its effort limit.
fn cut_to_effort(model: &RobotModel, tau: &[f64]) -> Vec<f64> {
    tau.iter()
        .zip(model.effort_limits())
        .map(|(t, e)| t.clamp(-e, e))
        .collect()
}

/// The guard on the closed loop's dynamics (M, its factor and N at the measured state,
/// computed there under another torque) gives the torque of the guard with its own forward
/// dynamics, bit for bit, on every path of the guard.
#[test]
fn the_guard_on_the_closed_loops_dynamics_is_the_guard_on_its_own() {
    for model in [paper_slave(), uniform_chain(7), uniform_chain(9)] {
        let n = model.dof();
        let params = ControllerParams::paper(n);
        let guard_params = LimitGuardParams::for_model(&model, &params);
        let mut own = LimitGuard::new(&model, guard_params.clone());
        let mut shared = LimitGuard::new(&model, guard_params);
        let mut closed_loop = RobotData::new(&model);
        let (mut braked, mut scaled) = (0, 0);
        let (mut cut_braked, mut whole_braked) = (0, 0);
        for (q, v, command) in cases(n, params.joint_limit[0]) {
            let tau = cut_to_effort(&model, &command);
            // The closed loop's torque is the uncut command, not the guard's input.
            forward_dynamics(&model, &mut closed_loop, &q, &v, &command).unwrap();
            let (mut expected, mut got) = (tau.clone(), tau.clone());
            let a = own.apply(&model, &params, &q, &v, &mut expected).unwrap();
            let b =
                shared.apply_at_dynamics(&model, &params, &q, &v, &closed_loop, &command, &mut got);
            assert_eq!(a, b, "n = {n}, q = {q:?}, v = {v:?}");
            assert_eq!(expected, got, "n = {n}, q = {q:?}, v = {v:?}");
            braked += (a.braking > 0) as usize;
            scaled += (a.command_scale < 1.0) as usize;
            // q̈ under the closed loop's torque serves where the guard's input is that torque.
            let cut = tau != command;
            (cut_braked, whole_braked) = (
                cut_braked + (cut && a.braking > 0) as usize,
                whole_braked + (!cut && a.braking > 0) as usize,
            );
        }
        // The cases reach the brake and the scaled-back command, where M and N enter, with
        // the command cut to the effort limits and whole.
        assert!(
            braked >= 10 && scaled >= 3 && cut_braked >= 3 && whole_braked >= 3,
            "n = {n}: {braked} braked ({cut_braked} cut, {whole_braked} whole), {scaled} scaled"
        );
    }
}

/// The bound that proves the guard silent holds only where the guard's own shares are all
/// zero: wherever it holds, the full computation brakes no joint and leaves τ as it was, bit
/// for bit. The states sweep each joint up to and past its envelope (position and speed),
/// with commanded accelerations of either sign, so that the bound both holds and fails.
#[test]
fn the_bound_that_proves_the_guard_silent_holds_only_where_it_is_silent() {
    fn check<const N: usize>(model: RobotModel) {
        let n = N;
        let params = ControllerParams::paper(n);
        let mut g = LimitGuardParams::for_model(&model, &params);
        // A finite speed limit within reach of the sweep, so that σ_v is exercised too.
        g.speed_limit = vec![3.0; n];
        let mut shares = Shares::zeros(Const::<N>);
        let (mass_matrix, bias) = (DMatrix::identity(n, n), DVector::zeros(n));
        let (mut proven, mut braked, mut silent_unproven) = (0, 0, 0);
        for k in 0..4000 {
            let phase = k as f64 * 0.618;
            // One joint swept up to and past its envelope, the others well inside it.
            let active = k % n;
            let sweep = |i: usize, far: f64, near: f64| if i == active { far } else { near };
            let q: Vec<f64> = (0..n)
                .map(|i| {
                    let side = (1.7 * phase - i as f64).cos();
                    let depth = 0.2 + 0.85 * (phase + i as f64).sin().abs();
                    let reach = params.joint_limit[i] * sweep(i, depth * side.signum(), 0.3 * side);
                    params.joint_center[i] + reach
                })
                .collect();
            let speed = [0.0, 0.3, 1.0, 2.5, 4.0][(k / n) % 5];
            let v: Vec<f64> = (0..n)
                .map(|i| sweep(i, speed, 0.1) * (2.3 * phase + i as f64).sin())
                .collect();
            let push = [0.0, 1.0, 30.0, 300.0][(k / (5 * n)) % 4];
            let qdd: Vec<f64> = (0..n)
                .map(|i| sweep(i, push, 1.0) * (0.7 * phase - 3.0 * i as f64).cos())
                .collect();
            let clear = g.clear_of_envelope(&params, &q, &v, &qdd);
            let tau: Vec<f64> = (0..n).map(|i| 0.1 * (i as f64 + phase).sin()).collect();
            let mut got = tau.clone();
            shares.command.copy_from_slice(&qdd);
            let at_state = AtState {
                q: &q,
                v: &v,
                mass_matrix: &mass_matrix,
                bias: &bias,
            };
            let action = act(&mut shares, &g, &model, &params, &at_state, &mut got);
            if clear {
                proven += 1;
                assert_eq!(
                    action,
                    GuardAction::silent(),
                    "q = {q:?}, v = {v:?}, q̈ = {qdd:?}"
                );
                assert_eq!(got, tau);
            }
            braked += (action.braking > 0) as usize;
            silent_unproven += (!clear && action.braking == 0) as usize;
        }
        // The sweep reaches both sides of the bound and of the guard's own decision.
        assert!(
            proven > 200 && braked > 200 && silent_unproven > 0,
            "n = {n}: {proven} proven silent, {braked} braked, {silent_unproven} silent unproven"
        );
    }
    check::<3>(paper_slave());
    check::<7>(uniform_chain(7));
}

/// The guard's one body on the chain's size known when compiled gives the torque and the action
/// of the same body on the size read at run time, bit for bit, on silent, braking, scaled-back
/// (the command, and at λ = 0 the decay) and saturated ticks; so does the guard's entry, which
/// dispatches on the size.
#[test]
fn the_fixed_size_guard_is_the_run_time_size_guard() {
    fn compare<const N: usize>(model: &RobotModel) -> [usize; 4] {
        let params = ControllerParams::paper(N);
        let g = LimitGuardParams::for_model(model, &params);
        let mut entry = LimitGuard::new(model, g.clone());
        let (mut fixed, mut general) = (Shares::zeros(Const::<N>), Shares::zeros(Dyn(N)));
        let mut data = RobotData::new(model);
        // Braked, λ < 1, κ < 1 at λ = 0, saturated.
        let mut paths = [0; 4];
        let fast = cases(N, params.joint_limit[0])
            .into_iter()
            .map(|(q, v, tau)| {
                let v = v.iter().map(|v| 5.0 * v).collect();
                (q, v, tau.iter().map(|t| 10.0 * t).collect())
            });
        for (q, v, tau) in cases(N, params.joint_limit[0]).into_iter().chain(fast) {
            forward_dynamics(model, &mut data, &q, &v, &tau).unwrap();
            let at_state = AtState {
                q: &q,
                v: &v,
                mass_matrix: &data.mass_matrix,
                bias: &data.tau,
            };
            fixed.command.copy_from(&data.qdd);
            general.command.copy_from(&data.qdd);
            let (mut fixed_tau, mut general_tau) = (tau.clone(), tau.clone());
            let a = act(&mut fixed, &g, model, &params, &at_state, &mut fixed_tau);
            let b = act(
                &mut general,
                &g,
                model,
                &params,
                &at_state,
                &mut general_tau,
            );
            let bits = |x: &[f64]| x.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(a, b, "q = {q:?}, v = {v:?}, τ = {tau:?}");
            assert_eq!(bits(&fixed_tau), bits(&general_tau), "q = {q:?}, v = {v:?}");
            // The whole guard on the closed loop's dynamics, under the command cut to the
            // effort limits (one more solve) and whole: by the entry and on the run-time size.
            let cut = cut_to_effort(model, &tau);
            let dynamics = Dynamics {
                data: &data,
                torque: Some(&tau),
            };
            for input in [&cut, &tau] {
                let (mut entry_tau, mut general_tau) = (input.clone(), input.clone());
                let (q, v) = (q.as_slice(), v.as_slice());
                let a = entry.apply_at_dynamics(model, &params, q, v, &data, &tau, &mut entry_tau);
                let b = guard(
                    &mut general,
                    &g,
                    model,
                    &params,
                    &at_state,
                    dynamics,
                    &mut general_tau,
                );
                assert_eq!(a, b, "q = {q:?}, v = {v:?}, τ = {input:?}");
                assert_eq!(bits(&entry_tau), bits(&general_tau), "q = {q:?}, v = {v:?}");
            }
            paths[0] += (a.braking > 0) as usize;
            paths[1] += (a.command_scale > 0.0 && a.command_scale < 1.0) as usize;
            paths[2] += (a.braking > 0 && a.command_scale == 0.0 && !a.saturated) as usize;
            paths[3] += a.saturated as usize;
        }
        paths
    }
    let paper = compare::<3>(&paper_slave());
    let seven = compare::<7>(&uniform_chain(7));
    for (n, paths) in [(3, paper), (7, seven)] {
        assert!(paths[0] > 10 && paths[1] > 3, "n = {n}: {paths:?}");
    }
    let both = |k: usize| paper[k] + seven[k];
    assert!(both(2) > 0 && both(3) > 0, "{paper:?}, {seven:?}");
}

/// Each joint's share, brake and speed flag are those of the guard's first formulation (its
/// clamps, NaN checks and signum, kept here as written), bit for bit, over distances and
/// speeds on either side of zero and of the bands, for ±0, NaN and infinite inputs.
#[test]
fn the_joint_shares_are_those_of_the_clamps_and_nan_checks() {
    fn braking_deceleration(d: f64, u: f64, a: f64) -> f64 {
        if u <= 0.0 {
            a
        } else if d <= 0.0 {
            MAX_BRAKE_FACTOR * a
        } else {
            (u * u / (2.0 * d)).clamp(a, MAX_BRAKE_FACTOR * a)
        }
    }
    fn fraction(sigma: f64) -> f64 {
        if sigma.is_nan() {
            1.0
        } else {
            sigma.clamp(0.0, 1.0)
        }
    }
    let share = |g: &LimitGuardParams, x: f64, limit: f64, a: f64, v: f64, qdd: f64| {
        let (period, speed_limit) = (0.002, 3.0);
        let ahead = |speed: f64, accel: f64| speed + period * accel.max(0.0);
        let reach = limit - g.margin;
        let width = a * g.band;
        let brake_fraction =
            |d: f64, u: f64| fraction(1.0 + (u - (2.0 * a * d.max(0.0)).sqrt()) / width);
        let upper = brake_fraction(reach - x, ahead(v, qdd));
        let lower = brake_fraction(reach + x, ahead(-v, -qdd));
        let (sigma, brake) = if upper >= lower {
            (-upper, braking_deceleration(reach - x, v, a))
        } else {
            (lower, braking_deceleration(reach + x, -v, a))
        };
        let towards = v.signum();
        let u = ahead(v.abs(), towards * qdd);
        let fast = fraction(1.0 + (u - speed_limit) / width.min(0.5 * speed_limit));
        let got = joint_share(g, period, x, limit, a, v, qdd, speed_limit);
        let expected = if fast > sigma.abs() {
            (-towards * fast, a, true)
        } else {
            (sigma, brake, false)
        };
        (got, expected)
    };
    let model = paper_slave();
    let params = ControllerParams::paper(3);
    let g = LimitGuardParams::for_model(&model, &params);
    let odd = [0.0, -0.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
    let positions = (-40..=40).map(|k| k as f64 * 0.05).chain(odd);
    let (mut braked, mut fast, mut above) = (0, 0, 0);
    for x in positions {
        for v in (-12..=12).map(|k| k as f64 * 0.4).chain(odd) {
            let accelerations = [0.0, -0.0, 3.0, -40.0, 900.0, -1600.0, 1600.0, -5000.0];
            // Hard brakes too, so that the speed share leads far from the lines, and with a
            // band a T_w beyond half the speed limit.
            for (qdd, a) in accelerations
                .into_iter()
                .chain([f64::NAN])
                .flat_map(|qdd| [(qdd, 0.3 + x.abs().min(5.0)), (qdd, 40.0), (qdd, 400.0)])
            {
                let ((s, b, f), (s0, b0, f0)) = share(&g, x, 1.5, a, v, qdd);
                let same = |x: f64, y: f64| x.to_bits() == y.to_bits() || x.is_nan() && y.is_nan();
                assert!(
                    same(s, s0) && same(b, b0) && f == f0,
                    "x = {x}, v = {v}, q̈ = {qdd}: {:?} against {:?}",
                    (s, b, f),
                    (s0, b0, f0)
                );
                braked += (s != 0.0) as usize;
                fast += f as usize;
                above += (b > a) as usize;
            }
        }
    }
    // The grid reaches the brake, the speed share and the brake above the parabola.
    assert!(
        braked > 1000 && fast > 100 && above > 100,
        "{braked}, {fast}, {above}"
    );
}

/// The largest fitting share is that of `f64::min` as first written, bit for bit, for
/// segments that start at, inside and beyond the limits, moving either way or not at all,
/// with NaN and infinite torques.
#[test]
fn the_largest_fitting_share_is_that_of_f64_min() {
    fn with_min(start: &[f64], end: &[f64], effort: &[f64]) -> f64 {
        let mut share = 1.0_f64;
        for ((&t0, &t1), &effort) in start.iter().zip(end).zip(effort) {
            let slope = t1 - t0;
            if slope > 0.0 {
                share = share.min((effort - t0) / slope);
            } else if slope < 0.0 {
                share = share.min((-effort - t0) / slope);
            }
        }
        share.clamp(0.0, 1.0)
    }
    let effort = [10.0, 4.0, f64::INFINITY];
    let values = [
        -10.0,
        10.0,
        -4.0,
        4.0,
        0.0,
        -0.0,
        3.7,
        -25.0,
        12.0,
        f64::NAN,
        f64::INFINITY,
    ];
    let mut inside = 0;
    for (k, &a) in values.iter().enumerate() {
        for (l, &b) in values.iter().enumerate() {
            for &c in &values {
                let start = [a, values[(k + 3) % values.len()], c];
                let end = [b, values[(l + 5) % values.len()], a];
                let got = largest_fitting_share(&start, &end, effort.iter().copied());
                let expected = with_min(&start, &end, &effort);
                assert_eq!(got.to_bits(), expected.to_bits(), "{start:?} → {end:?}");
                inside += (got > 0.0 && got < 1.0) as usize;
            }
        }
    }
    assert!(inside > 50, "{inside} shares strictly between 0 and 1");
}

/// τ = N + M q̈ by the guard's own loop is nalgebra's `gemv` on N, bit for bit.
#[test]
fn the_guards_mass_times_acceleration_is_nalgebras_gemv_bit_for_bit() {
    for n in 1..=9 {
        for k in 0..20 {
            let phase = 0.7 * k as f64 + n as f64;
            let mass_matrix =
                DMatrix::from_fn(n, n, |i, j| (phase + 1.3 * i as f64 - 0.7 * j as f64).sin());
            let bias = DVector::from_fn(n, |i, _| 10.0 * (phase * i as f64).cos());
            let accel = DVector::from_fn(n, |i, _| 300.0 * (2.0 * phase - i as f64).sin());
            let mut expected = bias.clone();
            expected.gemv(1.0, &mass_matrix, &accel, 1.0);
            let mut got = vec![f64::NAN; n];
            mass_times_plus_bias(&mass_matrix, &bias, accel.as_slice(), &mut got);
            assert_eq!(got, expected.as_slice(), "n = {n}, k = {k}");
        }
    }
}

/// Where the guard scales the command (or, at λ = 0, the velocity decay) back, it takes
/// away no more than the effort limits need: the share kept is the largest that fits, so
/// that some joint's torque is at its effort limit.
#[test]
fn the_guard_scales_back_only_until_a_joint_reaches_its_effort_limit() {
    for model in [paper_slave(), uniform_chain(7)] {
        let n = model.dof();
        let params = ControllerParams::paper(n);
        let mut guard = LimitGuard::new(&model, LimitGuardParams::for_model(&model, &params));
        let effort: Vec<f64> = model.effort_limits().collect();
        let mut scaled = 0;
        for (q, v, command) in cases(n, params.joint_limit[0]) {
            let mut tau = cut_to_effort(&model, &command);
            let action = guard.apply(&model, &params, &q, &v, &mut tau).unwrap();
            if action.braking == 0 || action.command_scale == 1.0 || action.saturated {
                continue;
            }
            scaled += 1;
            let closest = tau
                .iter()
                .zip(&effort)
                .map(|(t, e)| (e - t.abs()) / e)
                .fold(f64::INFINITY, f64::min);
            assert!(
                closest <= 1e-12,
                "n = {n}, λ = {}: every joint {closest:.3e} of its effort below the limit, \
                 q = {q:?}, v = {v:?}",
                action.command_scale
            );
        }
        assert!(scaled >= 3, "n = {n}: {scaled} scaled ticks");
    }
}
