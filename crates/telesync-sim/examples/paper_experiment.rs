//! The paper's experiment from Rust: both runs with the true-position camera, summaries printed.
//!
//! `cargo run --release -p telesync-sim --example paper_experiment`

use telesync_sim::sensors::TruePositionCamera;
use telesync_sim::{Experiment, Scenario};

fn main() {
    let setup = Scenario::paper()
        .build()
        .expect("the embedded scenario builds");
    let experiment = Experiment::new(setup);
    for optimal in [true, false] {
        let mut camera = TruePositionCamera::new(0.0, 1);
        let summary = experiment
            .run(optimal, &mut camera, &mut |_| Ok(()), &mut |_| {})
            .expect("the run finishes");
        println!("{summary:#?}");
    }
}
