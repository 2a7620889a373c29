//! Runs the paper slave's forward dynamics in f64 in a loop, for profilers:
//! `profile_dynamics [ITERATIONS]`.
use telesync_core::dynamics::forward_dynamics;
use telesync_core::planar::paper_slave;
use telesync_core::RobotData;

fn main() {
    let iterations: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(2_000_000);
    let model = paper_slave();
    let mut data = RobotData::<f64>::new(&model);
    let (mut q, v, tau) = ([0.3, 0.4, 0.5], [0.2, 0.15, 0.1], [0.1, 0.2, 0.3]);
    let mut sum = 0.0;
    for k in 0..iterations {
        q[0] = 0.3 + 1e-9 * k as f64;
        forward_dynamics(&model, &mut data, &q, &v, &tau).unwrap();
        sum += data.qdd[0];
    }
    println!("{sum}");
}
