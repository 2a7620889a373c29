//! Khatib's potential field: its torques are the negative gradient of its potential, and the
//! null-space variant leaves the tool's acceleration alone.

use nalgebra::{DVector, Vector3};
use telesync_core::control::{
    ControlInput, ControllerParams, ObstacleObservation, PotentialField, PotentialFieldParams,
    SlaveController, TaskTarget,
};
use telesync_core::dynamics::forward_dynamics;
use telesync_core::robots::paper_slave;
use telesync_core::RobotData;

fn obstacle(x: f64, y: f64) -> ObstacleObservation {
    ObstacleObservation {
        position: Vector3::new(x, y, 0.0),
        radius: 0.02,
        stamp: 0.0,
    }
}

/// An obstacle whose surface is `clearance` (m) from the middle of link `link` (0-based) at `q`,
/// beside the link in the plane.
fn beside_link(q: &[f64; 3], link: usize, clearance: f64) -> ObstacleObservation {
    let slave = paper_slave();
    let mut data = RobotData::new(&slave);
    telesync_core::kinematics::forward_kinematics(&slave, &mut data, q);
    let (a, b) = (data.link_start[link], data.link_end[link]);
    let along = (b - a).normalize();
    let normal = Vector3::new(-along.y, along.x, 0.0);
    let centre = (a + b) * 0.5 + normal * (clearance + 0.02 + 0.01);
    obstacle(centre.x, centre.y)
}

fn field(null_space: bool) -> PotentialField {
    let slave = paper_slave();
    let params = ControllerParams::paper(slave.dof());
    let field = PotentialFieldParams {
        null_space,
        ..PotentialFieldParams::default()
    };
    PotentialField::new(slave, params, field).expect("default parameters fit")
}

#[test]
fn repulsion_is_the_negative_gradient_of_the_potential() {
    let mut pf = field(false);
    // Obstacles within the range of influence of link 2 (mid-link) and link 3, and joint 3
    // within its limit's range (q* = 2.618 rad, ρ₀ = 0.2 rad).
    let configurations = [[0.3, 0.5, -0.4], [0.2, 0.6, 2.5], [0.1, 0.9, -0.8]];
    let step = 1e-6;
    let mut worst: f64 = 0.0;
    let mut largest: f64 = 0.0;
    for q in configurations {
        let obstacles = [beside_link(&q, 1, 0.015), beside_link(&q, 2, 0.03)];
        let tau = pf.repulsion(&q, &obstacles).clone();
        largest = largest.max(tau.amax());
        for j in 0..3 {
            let (mut plus, mut minus) = (q, q);
            plus[j] += step;
            minus[j] -= step;
            let gradient =
                (pf.potential(&plus, &obstacles) - pf.potential(&minus, &obstacles)) / (2.0 * step);
            let error = (tau[j] + gradient).abs() / (1.0 + gradient.abs());
            worst = worst.max(error);
        }
    }
    println!("largest |τ_rep| {largest:.3e} N·m, worst relative error {worst:.2e}");
    assert!(
        largest > 1e-2,
        "the configurations must be inside the field's range"
    );
    assert!(worst < 1e-5, "τ_rep ≠ −∇U: relative error {worst:.2e}");
}

#[test]
fn the_field_is_silent_beyond_its_range() {
    let mut pf = field(false);
    let tau = pf
        .repulsion(&[0.0, 0.0, 0.0], &[obstacle(0.4, 0.2)])
        .clone();
    assert_eq!(tau, DVector::zeros(3));
    assert_eq!(pf.potential(&[0.0, 0.0, 0.0], &[obstacle(0.4, 0.2)]), 0.0);
}

/// Runs one step at (q, v) with an obstacle near link 2; returns the avoidance torque applied
/// and the tool acceleration it alone causes through the model (J M⁻¹ τ_avoid).
fn avoidance_effect(null_space: bool) -> (f64, f64) {
    let mut pf = field(null_space);
    let q = [0.3, 0.5, -0.4];
    let v = [0.0; 3];
    let obstacles = [beside_link(&q, 1, 0.01)];
    let report = pf
        .step(&ControlInput {
            time: 0.0,
            q: &q,
            v: &v,
            target: TaskTarget::still([0.245, -0.2875, 0.0]),
            obstacles: &obstacles,
        })
        .expect("finite readings");
    let avoid = report.tau_o.clone();
    let slave = paper_slave();
    let mut data = RobotData::new(&slave);
    let mut with = RobotData::new(&slave);
    forward_dynamics(&slave, &mut data, &q, &v, &[0.0; 3]).unwrap();
    forward_dynamics(&slave, &mut with, &q, &v, avoid.as_slice()).unwrap();
    telesync_core::kinematics::tool_jacobian(&slave, &mut data);
    let dqdd = &with.qdd - &data.qdd;
    let tool_accel = (data.jacobian.rows(0, 2) * dqdd).norm();
    (avoid.amax(), tool_accel)
}

#[test]
fn the_null_space_projection_does_not_accelerate_the_tool() {
    let (plain_torque, plain_accel) = avoidance_effect(false);
    let (null_torque, null_accel) = avoidance_effect(true);
    println!(
        "plain: |τ_rep| {plain_torque:.3} N·m moves the tool at {plain_accel:.3} m/s²; null space: {null_torque:.3} N·m, {null_accel:.2e} m/s²"
    );
    assert!(plain_torque > 0.01 && null_torque > 1e-4);
    assert!(
        plain_accel > 0.1,
        "the unprojected field must disturb the tool here"
    );
    assert!(null_accel < 1e-6 * plain_accel.max(1.0));
}
