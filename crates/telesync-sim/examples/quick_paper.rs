//! Runs the paper's experiment with the true-position camera and prints both summaries.
use telesync_sim::sensors::TruePositionCamera;
use telesync_sim::{Experiment, Scenario};

fn main() {
    let setup = Scenario::paper().build().unwrap();
    let experiment = Experiment::new(setup);
    for optimal in [true, false] {
        let mut camera = TruePositionCamera::new(0.0, 1);
        let summary = experiment.run(optimal, &mut camera, &mut |_| Ok(()), &mut |_| {}).unwrap();
        println!("{summary:#?}");
    }
}
