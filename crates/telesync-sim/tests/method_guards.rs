//! Every method goes through the same safety layer as the paper's controller: from a start near
//! a joint limit, with a target that pulls that joint beyond it and an obstacle that chases the
//! arm towards it, no method lets the joint reach q*, and no torque leaves the effort limits.
//! The same runs without the joint-limit guard do reach q* (for the methods with nothing of
//! their own to stop them), so the guard is what holds.

use nalgebra::Vector3;
use telesync_core::control::{ControlInput, ObstacleObservation, SafetyParams, TaskTarget};
use telesync_core::kinematics::forward_kinematics;
use telesync_core::robots::paper_slave;
use telesync_core::RobotData;
use telesync_sim::methods::{self, Method};
use telesync_sim::{Plant, Scenario};

/// An obstacle of radius 2 cm whose surface is 2 mm from the middle of link 3, on the side that
/// pushes the arm towards increasing joint angles, at the kinematics in `data`.
fn chasing(data: &RobotData<f64>, time: f64) -> ObstacleObservation {
    let (a, b) = (data.link_start[2], data.link_end[2]);
    let along = (b - a).normalize();
    let behind = Vector3::new(along.y, -along.x, 0.0);
    ObstacleObservation {
        position: (a + b) * 0.5 + behind * (0.002 + 0.02 + 0.01),
        radius: 0.02,
        stamp: time,
    }
}

/// Largest |q_i − c_i| / q*_i and |τ_i| / effort_i over 3 s of `method` from rest at `q0`
/// towards the tool position of `beyond`, an obstacle [`chasing`] the arm, with the guard on or
/// off.
fn run(method: Method, q0: [f64; 3], beyond: [f64; 3], guard: bool) -> (f64, f64) {
    let setup = Scenario::paper().build().unwrap();
    let slave = paper_slave();
    let params = &setup.params;
    let mut safety = SafetyParams::for_model(&slave, params);
    safety.limit_guard.enabled = guard;
    let mut controller = methods::build(method, slave.clone(), params, &safety).unwrap();
    let mut data = RobotData::new(&slave);
    forward_kinematics(&slave, &mut data, &beyond);
    let target = [data.tool_position[0], data.tool_position[1], 0.0];
    let mut plant = Plant::new(slave.clone(), &q0);
    let efforts: Vec<f64> = slave.effort_limits().collect();
    let (mut limits, mut effort) = (0.0_f64, 0.0_f64);
    let mut tau = [0.0; 3];
    for k in 0..1500 {
        for i in 0..3 {
            let x = (plant.q[i] - params.joint_center[i]).abs() / params.joint_limit[i];
            limits = limits.max(x);
        }
        let (q, v) = (plant.q.clone(), plant.v.clone());
        let time = k as f64 * params.period;
        forward_kinematics(&slave, &mut data, q.as_slice());
        let obstacles = [chasing(&data, time)];
        let report = controller
            .step(&ControlInput {
                time,
                q: q.as_slice(),
                v: v.as_slice(),
                target: TaskTarget::still(target),
                obstacles: &obstacles,
            })
            .unwrap();
        for i in 0..3 {
            tau[i] = report.tau[i];
            effort = effort.max(tau[i].abs() / efforts[i]);
        }
        plant.advance(&tau, params.period, 2).unwrap();
    }
    (limits, effort)
}

#[test]
fn no_method_pulls_a_joint_onto_its_limit() {
    // Joint 1 starts 0.12 rad inside q* = 2.618 rad; the target is where the tool is with
    // joint 1 at 3.1 rad, the others straight: only joint 1 beyond its limit reaches it.
    let (q0, beyond) = ([2.5, 0.0, 0.0], [3.1, 0.0, 0.0]);
    for method in Method::available_all() {
        let (guarded, effort) = run(method, q0, beyond, true);
        let (free, _) = run(method, q0, beyond, false);
        eprintln!(
            "{method}: max |q − c|/q* {guarded:.4} with the guard, {free:.4} without; \
             max |τ|/effort {effort:.3}"
        );
        assert!(
            guarded < 1.0,
            "{method}: a joint reached {guarded:.4} of its limit through the guard"
        );
        assert!(effort <= 1.0, "{method}: a torque beyond its effort limit");
        if method != Method::Cbf {
            // The CBF has joint barriers of its own; the others have only the guard.
            assert!(
                free >= 1.0,
                "{method}: the joint stays inside even without the guard ({free:.4}): the \
                 test tests nothing"
            );
        }
    }
}
