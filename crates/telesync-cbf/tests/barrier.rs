//! The CBF filter on the paper's slave: its point kinematics against finite differences, and
//! every barrier kept non-negative with a static obstacle in the arm's way.

use nalgebra::Vector3;
use telesync_cbf::{distance_barrier, point_motion, CbfFilter, CbfParams, MovingObstacle};
use telesync_core::control::{
    segment_distance, ControlInput, ControllerParams, ObstacleObservation, PidOnly, SafetyParams,
    SlaveController, TaskTarget,
};
use telesync_core::dynamics::forward_dynamics;
use telesync_core::kinematics::forward_kinematics;
use telesync_core::robots::paper_slave;
use telesync_core::{RobotData, RobotModel};

#[test]
fn point_velocity_and_acceleration_match_finite_differences() {
    let model = paper_slave();
    let mut data = RobotData::new(&model);
    let q = [0.3, -0.7, 1.1];
    let v = [1.5, -0.8, 2.0];
    let link = 1;
    // A point 40 % along link 2, followed through q(t) = q + t v (q̈ = 0).
    let point_at = |data: &RobotData<f64>| {
        data.link_start[link] + (data.link_end[link] - data.link_start[link]) * 0.4
    };
    forward_kinematics(&model, &mut data, &q);
    let p0 = point_at(&data);
    let (velocity, accel) = point_motion(&model, &data, link, &p0, &v);
    let h = 1e-4;
    let mut at = |t: f64| {
        let qt: Vec<f64> = q.iter().zip(&v).map(|(q, v)| q + t * v).collect();
        forward_kinematics(&model, &mut data, &qt);
        point_at(&data)
    };
    let (plus, minus) = (at(h), at(-h));
    let fd_velocity = (plus - minus) / (2.0 * h);
    let fd_accel = (plus - 2.0 * p0 + minus) / (h * h);
    let (ev, ea) = (
        (velocity - fd_velocity).norm(),
        (accel - fd_accel).norm() / accel.norm(),
    );
    println!(
        "|v_p| {:.3} m/s error {ev:.2e}; |a_p| {:.3} m/s² relative error {ea:.2e}",
        velocity.norm(),
        accel.norm()
    );
    assert!(ev < 1e-7 && ea < 1e-5);
}

#[test]
fn the_barrier_second_derivative_matches_the_motion() {
    // h(t) along q(t) = q + t v + ½ t² a, for a moving obstacle near the middle of link 2.
    let model = paper_slave();
    let mut data = RobotData::new(&model);
    let (q, v, a) = ([0.3, -0.7, 1.1], [1.5, -0.8, 2.0], [3.0, -5.0, 4.0]);
    let centre = Vector3::new(0.12, -0.25, 0.0);
    // The obstacle moves at constant velocity.
    let centre_velocity = Vector3::new(-0.2, 0.1, 0.0);
    let margin = 0.03;
    forward_kinematics(&model, &mut data, &q);
    let mut gradient = vec![0.0; 3];
    let obstacle = MovingObstacle {
        centre,
        velocity: centre_velocity,
        margin,
    };
    let rates = distance_barrier(&model, &data, 1, &obstacle, &v, &mut gradient).unwrap();
    let predicted = gradient.iter().zip(&a).map(|(g, a)| g * a).sum::<f64>() + rates.drift;
    let mut h_at = |t: f64| {
        let qt: Vec<f64> = (0..3)
            .map(|i| q[i] + t * v[i] + 0.5 * t * t * a[i])
            .collect();
        forward_kinematics(&model, &mut data, &qt);
        let centre = centre + centre_velocity * t;
        segment_distance(&centre, &data.link_start[1], &data.link_end[1]) - margin
    };
    let step = 1e-4;
    let (plus, zero, minus) = (h_at(step), h_at(0.0), h_at(-step));
    let h_dot = (plus - minus) / (2.0 * step);
    let h_ddot = (plus - 2.0 * zero + minus) / (step * step);
    println!(
        "h {:.4} m, ḣ {:.4} (fd {h_dot:.4}) m/s, ḧ {predicted:.4} (fd {h_ddot:.4}) m/s²",
        rates.h, rates.h_dot
    );
    assert!((rates.h - zero).abs() < 1e-12);
    assert!((rates.h_dot - h_dot).abs() < 1e-6);
    assert!((predicted - h_ddot).abs() < 1e-4 * (1.0 + h_ddot.abs()));
}

/// RK4 with the torque held over two 1 ms substeps.
fn advance(
    model: &RobotModel,
    data: &mut RobotData<f64>,
    q: &mut [f64; 3],
    v: &mut [f64; 3],
    tau: &[f64],
) {
    let h = 0.001;
    for _ in 0..2 {
        let mut accel = |q: &[f64; 3], v: &[f64; 3]| {
            forward_dynamics(model, data, q, v, tau).unwrap();
            [data.qdd[0], data.qdd[1], data.qdd[2]]
        };
        let add = |x: &[f64; 3], k: &[f64; 3], s: f64| {
            [x[0] + s * k[0], x[1] + s * k[1], x[2] + s * k[2]]
        };
        let a1 = accel(q, v);
        let (q2, v2) = (add(q, v, 0.5 * h), add(v, &a1, 0.5 * h));
        let a2 = accel(&q2, &v2);
        let (q3, v3) = (add(q, &v2, 0.5 * h), add(v, &a2, 0.5 * h));
        let a3 = accel(&q3, &v3);
        let (q4, v4) = (add(q, &v3, h), add(v, &a3, h));
        let a4 = accel(&q4, &v4);
        for i in 0..3 {
            q[i] += h / 6.0 * (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
            v[i] += h / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
        }
    }
}

/// The PID alone as the reference the filter is judged against: with the joint-limit guard's
/// speed envelope off, so that what the reference does wrong is the PID's, and the filter's
/// barriers, not the guard, are what keeps the filtered arm safe.
fn pid_reference(params: &ControllerParams) -> PidOnly {
    let model = paper_slave();
    let mut safety = SafetyParams::for_model(&model, params);
    safety.limit_guard.speed_limit.fill(f64::INFINITY);
    PidOnly::with_safety(model, params.clone(), safety).unwrap()
}

/// Drives `controller` for 3 s from the hanging pose to a target right of the arm, past a static
/// obstacle; returns the smallest link clearance and the smallest joint-limit distance (to the
/// limits q* of the parameters), both true values from the plant's state.
fn drive(controller: &mut dyn SlaveController) -> (f64, f64, usize) {
    let model = paper_slave();
    let mut data = RobotData::new(&model);
    let (mut q, mut v) = ([0.0; 3], [0.0; 3]);
    let obstacle = ObstacleObservation {
        position: Vector3::new(0.07, -0.3, 0.0),
        radius: 0.02,
        stamp: 0.0,
    };
    let limit = controller.params().joint_limit[0];
    let (mut clearance, mut limit_distance, mut relaxed) = (f64::INFINITY, f64::INFINITY, 0);
    for k in 0..1500 {
        let report = controller
            .step(&ControlInput {
                time: k as f64 * 0.002,
                q: &q,
                v: &v,
                target: TaskTarget::still([0.245, -0.2875, 0.0]),
                obstacles: &[obstacle],
            })
            .expect("finite readings");
        relaxed += report.constraints_relaxed as usize;
        let tau = [report.tau[0], report.tau[1], report.tau[2]];
        advance(&model, &mut data, &mut q, &mut v, &tau);
        forward_kinematics(&model, &mut data, &q);
        for i in 0..3 {
            let d = segment_distance(&obstacle.position, &data.link_start[i], &data.link_end[i]);
            clearance = clearance.min(d - obstacle.radius - 0.01);
            limit_distance = limit_distance.min(limit - q[i].abs());
        }
    }
    (clearance, limit_distance, relaxed)
}

#[test]
fn the_filter_keeps_every_barrier_non_negative_with_an_obstacle_in_the_way() {
    let params = ControllerParams::paper(3);
    let mut pid = pid_reference(&params);
    let (pid_clearance, _, _) = drive(&mut pid);
    let mut cbf = CbfFilter::new(paper_slave(), params, CbfParams::default()).unwrap();
    let (clearance, limit_distance, relaxed) = drive(&mut cbf);
    println!(
        "PID alone: min clearance {:.1} mm; CBF: min clearance {:.2} mm, joint-limit distance {limit_distance:.3} rad, {relaxed} relaxed ticks",
        1e3 * pid_clearance,
        1e3 * clearance
    );
    assert!(pid_clearance < 0.0, "the obstacle must be in the PID's way");
    assert_eq!(relaxed, 0);
    assert!(clearance >= 0.0 && limit_distance >= 0.0);
}

/// Largest |q̇_i| over 2 s of `controller` from the hanging pose towards a target on the other
/// side of the base, with no obstacle (rad/s).
fn fastest_joint(controller: &mut dyn SlaveController) -> f64 {
    swing(controller).0
}

/// [`fastest_joint`], and the ticks where the joint-limit guard braked some joint.
fn swing(controller: &mut dyn SlaveController) -> (f64, usize) {
    let model = paper_slave();
    let mut data = RobotData::new(&model);
    let (mut q, mut v) = ([0.0; 3], [0.0; 3]);
    let mut fastest: f64 = 0.0;
    let mut guarded = 0;
    for k in 0..1000 {
        let report = controller
            .step(&ControlInput {
                time: k as f64 * 0.002,
                q: &q,
                v: &v,
                target: TaskTarget::still([-0.3, 0.2, 0.0]),
                obstacles: &[],
            })
            .expect("finite readings");
        guarded += (report.guarded_joints > 0) as usize;
        let tau = [report.tau[0], report.tau[1], report.tau[2]];
        advance(&model, &mut data, &mut q, &mut v, &tau);
        fastest = v.iter().fold(fastest, |m, x| m.max(x.abs()));
    }
    (fastest, guarded)
}

#[test]
fn the_filter_keeps_every_joint_within_its_velocity_limit() {
    let params = ControllerParams::paper(3);
    let limit = paper_slave().joints[0].limits.velocity;
    let mut pid = pid_reference(&params);
    let free = fastest_joint(&mut pid);
    let mut cbf = CbfFilter::new(paper_slave(), params, CbfParams::default()).unwrap();
    let filtered = fastest_joint(&mut cbf);
    println!("fastest joint: PID alone {free:.2} rad/s, CBF {filtered:.3} rad/s, limit {limit}");
    assert!(free > limit, "the PID alone must exceed the limit here");
    assert!(filtered <= limit * (1.0 + 1e-3), "{filtered} rad/s");
}

/// The filter's joint conditions are the guard's envelope one period ahead: on a swing where
/// the PID alone runs past the speed limit (and the guard brakes it), the filter's torque
/// leaves the guard silent; without those conditions the guard overrides the filter.
#[test]
fn the_guard_stays_silent_on_the_filtered_torque() {
    let params = ControllerParams::paper(3);
    let mut pid = PidOnly::new(paper_slave(), params.clone()).unwrap();
    let (_, pid_guarded) = swing(&mut pid);
    let mut cbf = CbfFilter::new(paper_slave(), params.clone(), CbfParams::default()).unwrap();
    let (fastest, guarded) = swing(&mut cbf);
    let without = CbfParams {
        guard_envelope: false,
        ..CbfParams::default()
    };
    let mut unaware = CbfFilter::new(paper_slave(), params, without).unwrap();
    let (_, unaware_guarded) = swing(&mut unaware);
    println!(
        "ticks with the guard braking: PID alone {pid_guarded}, CBF {guarded} (fastest joint {fastest:.2} rad/s), CBF without the envelope {unaware_guarded}"
    );
    assert!(pid_guarded > 0, "the guard must brake the PID alone here");
    assert!(unaware_guarded > 0, "and the filter without the envelope");
    assert_eq!(guarded, 0);
}
