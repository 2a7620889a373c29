//! Comparing the dynamics of two models of the same chain.

#![allow(dead_code)]

use std::path::Path;

use telesync_core::dynamics::{bias_at_kinematics, forward_dynamics, mass_matrix};
use telesync_core::kinematics::forward_kinematics;
use telesync_core::rng::SplitMix64;
use telesync_core::{RobotData, RobotModel};
use telesync_urdf::{LoadOptions, Loaded, Urdf, UrdfError};

/// Largest difference between two models' mass matrices, bias forces C v + B v + G and forward
/// dynamics M⁻¹(τ − bias) over `states` random states, each relative to max(1, |entry|).
pub fn dynamics_difference(a: &RobotModel, b: &RobotModel, states: usize, seed: u64) -> f64 {
    assert_eq!(a.dof(), b.dof());
    let n = a.dof();
    let (mut da, mut db) = (RobotData::<f64>::new(a), RobotData::<f64>::new(b));
    let mut rng = SplitMix64::new(seed);
    let mut worst: f64 = 0.0;
    let mut compare = |x: &[f64], y: &[f64]| {
        for (x, y) in x.iter().zip(y) {
            worst = worst.max((x - y).abs() / x.abs().max(1.0));
        }
    };
    for _ in 0..states {
        let q = rng.vector(n, -2.0, 2.0);
        let v = rng.vector(n, -1.5, 1.5);
        let tau = rng.vector(n, -10.0, 10.0);
        mass_matrix(a, &mut da, &q);
        mass_matrix(b, &mut db, &q);
        compare(da.mass_matrix.as_slice(), db.mass_matrix.as_slice());
        forward_kinematics(a, &mut da, &q);
        forward_kinematics(b, &mut db, &q);
        bias_at_kinematics(a, &mut da, &v);
        bias_at_kinematics(b, &mut db, &v);
        compare(da.tau.as_slice(), db.tau.as_slice());
        forward_dynamics(a, &mut da, &q, &v, &tau).unwrap();
        forward_dynamics(b, &mut db, &q, &v, &tau).unwrap();
        compare(da.qdd.as_slice(), db.qdd.as_slice());
    }
    worst
}

/// The chain from the root to `tool` of URDF text named `file`, without the dynamics check.
pub fn chain(text: &str, file: &str, tool: &str) -> Result<Loaded, UrdfError> {
    Urdf::parse(text, Path::new(file))?.chain(&LoadOptions::tool(tool))
}

/// The error text of a load that must fail.
pub fn refused<T: std::fmt::Debug>(result: Result<T, UrdfError>) -> String {
    result.expect_err("the URDF must be refused").to_string()
}
