//! Runs the paper slave's controller step in a loop, for profilers:
//! `profile_step [ITERATIONS] [imex]`.
use nalgebra::Vector3;
use telesync_core::control::{
    ControlInput, Controller, ControllerParams, ObstacleObservation, TaskTarget,
};
use telesync_core::planar::paper_slave;

fn main() {
    let iterations: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(200_000);
    let mut params = ControllerParams::paper(3);
    if std::env::args().nth(2).as_deref() == Some("imex") {
        params.sensitivity_scheme = telesync_core::control::SensitivityScheme::ImplicitExplicit;
    }
    let mut ctrl = Controller::new(paper_slave(), params).unwrap();
    let (q, v) = ([0.3, 0.4, 0.5], [0.2, 0.15, 0.1]);
    let obstacles = [ObstacleObservation {
        position: Vector3::new(0.05, -0.2, 0.0),
        radius: 0.02,
        stamp: 0.0,
    }];
    let mut sum = 0.0;
    for k in 0..iterations {
        let input = ControlInput {
            time: k as f64 * 0.002,
            q: &q,
            v: &v,
            target: TaskTarget::still([0.2, -0.3, 0.0]),
            obstacles: &obstacles,
        };
        sum += ctrl.step(&input).unwrap().tau[0];
    }
    println!("{sum}");
}
