//! Runs the paper slave's controller step in a loop, for profilers:
//! `profile_step [ITERATIONS] [imex] [guarded]`: with `guarded`, at the state of `telesync
//! bench`'s first line, where the joint-limit guard acts on every step.
use nalgebra::Vector3;
use telesync_core::control::{
    ControlInput, Controller, ControllerParams, ObstacleObservation, SafetyParams, TaskTarget,
};
use telesync_core::robots::paper_slave;

fn main() {
    let iterations: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(200_000);
    let mut params = ControllerParams::paper(3);
    let guarded = std::env::args().any(|a| a == "guarded");
    if std::env::args().nth(2).as_deref() == Some("imex") {
        params.sensitivity_scheme = telesync_core::control::SensitivityScheme::ImplicitExplicit;
    }
    // The state is held still, which the divergence monitor would read as a runaway and answer
    // by holding the optimal term off: off, so that every step runs the sensitivities.
    let mut safety = SafetyParams::for_model(&paper_slave(), &params);
    safety.monitor.enabled = false;
    let mut ctrl = Controller::with_safety(paper_slave(), params, safety).unwrap();
    let (q, v, obstacle) = if guarded {
        ([0.3, 0.9, 1.1], [0.05; 3], Vector3::new(0.05, -0.28, 0.0))
    } else {
        (
            [0.3, 0.4, 0.5],
            [0.2, 0.15, 0.1],
            Vector3::new(0.05, -0.2, 0.0),
        )
    };
    let obstacles = [ObstacleObservation {
        position: obstacle,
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
