//! Runs the paper slave's forward dynamics in a loop, for profilers and instruction counts:
//! `profile_dynamics [ITERATIONS] [crba|aba] [dual|dual9] [general]` (mass matrix + Cholesky by
//! default, or the articulated-body algorithm; f64, or three dual directions along q, q̇ and τ, or
//! all nine ∂/∂q, ∂/∂q̇, ∂/∂τ; the planar kernel, or the general 6-D algorithms).
use telesync_core::dynamics::{articulated_body_forward_dynamics, forward_dynamics};
use telesync_core::robots::paper_slave;
use telesync_core::scalar::{seeded, Real};
use telesync_core::{ModelError, RobotData, RobotModel};

type Dynamics<T> = fn(&RobotModel, &mut RobotData<T>, &[T], &[T], &[T]) -> Result<(), ModelError>;

fn run<T: Real>(
    iterations: usize,
    aba: bool,
    general: bool,
    lift: impl Fn(f64, usize, usize) -> T,
) -> f64 {
    let model = if general {
        paper_slave().without_planar_kernel()
    } else {
        paper_slave()
    };
    let mut data = RobotData::<T>::new(&model);
    let f: Dynamics<T> = if aba {
        articulated_body_forward_dynamics
    } else {
        forward_dynamics
    };
    let (mut q, v, tau) = (
        [lift(0.3, 0, 0), lift(0.4, 0, 1), lift(0.5, 0, 2)],
        [lift(0.2, 1, 0), lift(0.15, 1, 1), lift(0.1, 1, 2)],
        [lift(0.1, 2, 0), lift(0.2, 2, 1), lift(0.3, 2, 2)],
    );
    let mut sum = 0.0;
    for k in 0..iterations {
        q[0] = lift(0.3 + 1e-9 * k as f64, 0, 0);
        f(&model, &mut data, &q, &v, &tau).unwrap();
        sum += data.qdd[0].value();
    }
    sum
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let iterations: usize = args
        .get(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(2_000_000);
    let aba = args.iter().any(|a| a == "aba");
    let general = args.iter().any(|a| a == "general");
    // Vector k (q, q̇, τ), joint i: one direction per vector, or one per entry (3k + i).
    let sum = if args.iter().any(|a| a == "dual9") {
        run(iterations, aba, general, |x, k, i| {
            let mut e = [0.0; 9];
            e[3 * k + i] = 1.0;
            seeded::<9>(x, e)
        })
    } else if args.iter().any(|a| a == "dual") {
        run(iterations, aba, general, |x, k, _| {
            let mut e = [0.0; 3];
            e[k] = 1.0;
            seeded::<3>(x, e)
        })
    } else {
        run(iterations, aba, general, |x, _, _| x)
    };
    println!("{sum}");
}
