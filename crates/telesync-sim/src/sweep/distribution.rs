//! The scenarios of a sweep, drawn from documented distributions, reproducible from the seed
//! and the scenario's index alone.
//!
//! Each scenario is the paper's experiment (its slave, master, gains and 2 ms period) with:
//! - 1-3 obstacles of radius U(15, 30) mm, each entering from a random direction at 0.55 m from
//!   the slave's base, at a mean speed U(0.02, 0.3) m/s, towards a random point of the arm's
//!   reach (a point U(0.2, 1) of the way from the base to the tool's target at the arrival time,
//!   so mid-link points are included, shifted by U(−3, 3) cm): with probability ½ it stops there
//!   and dwells U(0, 8) s (half of those leave again the way they came), otherwise it passes
//!   through and leaves on the far side;
//! - the word written: one of [`WORDS`] (letters the script font has), x-height U(30, 50) mm,
//!   baseline origin U(0.06, 0.14) × U(−0.32, −0.27) m in master coordinates, width 35 mm a
//!   letter × U(0.8, 1.2) (draws the reachability check rejects are drawn again);
//! - the plant's model against the controller's: each body's mass (with its inertia) × U(0.8,
//!   1.2), its centre-of-mass offset × U(0.9, 1.1), viscous friction × 2^U(−1, 1) (0.5-2), rotor
//!   inertia × U(0.8, 1.2);
//! - encoders: ideal, or 2^12, 2^14 or 2^16 counts per revolution (each ¼);
//! - the true-position camera at 10 Hz (no rendering: the sweep measures the methods, not the
//!   vision), latency U(0, 100) ms, Gaussian noise U(0, 1) px at 640 px/m, each frame lost with
//!   a probability U(0, 0.3) (the controller keeps the last frame it got);
//! - control-period jitter: each 2 ms tick runs late by U(0, J), J ~ U(0, 0.4) ms, the plant
//!   integrating between the ticks' actual times and the controller over the measured interval.
//!
//! The frame losses and the jitter are drawn last, so that the other draws do not depend on them;
//! each run's losses and lateness are seeded by the scenario (the camera's and the encoders'
//! seeds).

use std::path::Path;

use telesync_core::rng::SplitMix64;
use toml::{Table, Value};

use crate::scenario::{Scenario, ScenarioError, PAPER_SCENARIO};

/// The words a scenario may write.
pub const WORDS: [&str; 10] = [
    "meca", "robot", "sync", "arm", "slave", "hello", "teleop", "write", "safe", "path",
];

/// Attempts at a reachable draw before a scenario is given up (it never is for the paper's
/// slave; the bound keeps a bad distribution from hanging).
const MAX_ATTEMPTS: u64 = 64;

/// A drawn scenario: its index, its TOML (what `telesync run` reads) and what it was built from.
#[derive(Debug, Clone)]
pub struct DrawnScenario {
    pub index: u64,
    pub toml: String,
    pub scenario: Scenario,
    pub word: String,
    pub obstacles: usize,
    pub latency_s: f64,
}

/// The random stream of scenario `index` of the sweep `seed`, attempt `attempt`.
fn stream(seed: u64, index: u64, attempt: u64) -> SplitMix64 {
    let mut mix = SplitMix64::new(seed ^ 0x5157_4545_5053_4545);
    let a = mix.next_u64();
    SplitMix64::new(a ^ index.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ attempt.rotate_left(32))
}

fn float(x: f64) -> Value {
    Value::Float(x)
}

fn floats(xs: &[f64]) -> Value {
    Value::Array(xs.iter().map(|&x| float(x)).collect())
}

fn section<'a>(table: &'a mut Table, key: &str) -> &'a mut Table {
    table
        .get_mut(key)
        .and_then(Value::as_table_mut)
        .expect("the paper scenario has this section")
}

/// Draws scenario `index` of the sweep `seed`, `duration` seconds long (≥ 10 s).
pub fn draw(seed: u64, index: u64, duration: f64) -> Result<DrawnScenario, ScenarioError> {
    let mut last = None;
    for attempt in 0..MAX_ATTEMPTS {
        let drawn = draw_once(&mut stream(seed, index, attempt), seed, index, duration)
            .and_then(|d| d.scenario.build().map(|_| d));
        match drawn {
            Ok(d) => return Ok(d),
            Err(e) => last = Some(e),
        }
    }
    Err(last.expect("at least one attempt"))
}

fn draw_once(
    rng: &mut SplitMix64,
    seed: u64,
    index: u64,
    duration: f64,
) -> Result<DrawnScenario, ScenarioError> {
    let mut t: Table = PAPER_SCENARIO.parse().expect("the paper scenario is TOML");
    let name = format!("sweep-{seed}-{index}");
    t.insert("name".into(), Value::String(name.clone()));
    t.insert("duration_s".into(), float(duration));
    t.insert("compare_pid_only".into(), Value::Boolean(false));
    let transient = 3.0;
    t.insert("transient_s".into(), float(transient));

    // The word.
    let word = WORDS[(rng.next_u64() % WORDS.len() as u64) as usize];
    let x_height = rng.uniform(0.03, 0.05);
    let width = 0.035 * word.len() as f64 * rng.uniform(0.8, 1.2);
    let origin = [rng.uniform(0.06, 0.14), rng.uniform(-0.32, -0.27)];
    let hold = rng.uniform(1.0, 3.0);
    let approach = 2.0;
    let write_end = duration - 1.0;
    let op = section(&mut t, "operator");
    op.insert("text".into(), Value::String(word.into()));
    op.insert("x_height_m".into(), float(x_height));
    op.insert("width_m".into(), float(width.min(0.2)));
    op.insert("origin_m".into(), floats(&origin));
    op.insert("hold_s".into(), float(hold));
    op.insert("approach_s".into(), float(approach));
    op.insert("write_end_s".into(), float(write_end));

    // The operator's path, to aim the obstacles at the arm.
    let probe_text = toml::to_string(&t).expect("a TOML table serializes");
    let probe = Scenario::parse(&probe_text, Path::new(&name))?;
    let setup = probe.build()?;
    let master = setup.master;
    let map = telesync_core::control::MasterMap::from_params(&setup.params);
    let target_at = |time: f64| -> [f64; 2] {
        let p = setup.operator.position(time);
        match master.inverse_planar(p[0], p[1]) {
            Some(q) => {
                let x = map.target_from_joints(&master, &q);
                [x[0], x[1]]
            }
            None => [0.2, -0.3],
        }
    };

    let count = 1 + (rng.next_u64() % 3) as usize;
    let mut obstacles = Vec::with_capacity(count);
    for _ in 0..count {
        let radius = rng.uniform(0.015, 0.03);
        let speed = rng.uniform(0.02, 0.3);
        let angle = rng.uniform(0.0, std::f64::consts::TAU);
        let (c, s) = (angle.cos(), angle.sin());
        let entry = [0.55 * c, 0.55 * s];
        let arrival = rng.uniform(hold + approach, 0.7 * duration);
        let tool = target_at(arrival);
        let along = rng.uniform(0.2, 1.0);
        let shift = [rng.uniform(-0.03, 0.03), rng.uniform(-0.03, 0.03)];
        let aim = [along * tool[0] + shift[0], along * tool[1] + shift[1]];
        let travel = ((aim[0] - entry[0]).hypot(aim[1] - entry[1]) / speed).max(0.5);
        let start = (arrival - travel).max(0.0);
        let arrival = start + travel;
        let mut path = vec![[0.0, entry[0], entry[1]]];
        if start > 0.0 {
            path.push([start, entry[0], entry[1]]);
        }
        path.push([arrival, aim[0], aim[1]]);
        if rng.uniform(0.0, 1.0) < 0.5 {
            // Stops at the aim point, dwells, and maybe leaves the way it came.
            let dwell = rng.uniform(0.0, 8.0);
            if rng.uniform(0.0, 1.0) < 0.5 && dwell > 0.0 {
                let leave = arrival + dwell;
                path.push([leave, aim[0], aim[1]]);
                path.push([leave + travel, entry[0], entry[1]]);
            }
        } else {
            // Passes through and leaves on the far side, as far beyond the aim as it came.
            let exit = [2.0 * aim[0] - entry[0], 2.0 * aim[1] - entry[1]];
            path.push([arrival + travel, exit[0], exit[1]]);
        }
        let mut table = Table::new();
        table.insert("radius_m".into(), float(radius));
        table.insert(
            "path".into(),
            Value::Array(path.iter().map(|w| floats(w)).collect()),
        );
        obstacles.push(Value::Table(table));
    }
    t.insert("obstacles".into(), Value::Array(obstacles));

    // The plant against the controller's model.
    let n = setup.slave.dof();
    let plant = section(&mut t, "plant");
    let mass: Vec<f64> = (0..n).map(|_| rng.uniform(0.8, 1.2)).collect();
    let com: Vec<f64> = (0..n).map(|_| rng.uniform(0.9, 1.1)).collect();
    let friction: Vec<f64> = (0..n).map(|_| 2f64.powf(rng.uniform(-1.0, 1.0))).collect();
    let rotor: Vec<f64> = (0..n).map(|_| rng.uniform(0.8, 1.2)).collect();
    plant.insert("mass_scale".into(), floats(&mass));
    plant.insert("com_scale".into(), floats(&com));
    plant.insert("friction_scale".into(), floats(&friction));
    plant.insert("rotor_inertia_scale".into(), floats(&rotor));

    // Sensors.
    let counts = [0, 1 << 12, 1 << 14, 1 << 16][(rng.next_u64() % 4) as usize];
    let encoders = section(&mut t, "encoders");
    encoders.insert("counts_per_rev".into(), Value::Integer(counts));
    encoders.insert("seed".into(), Value::Integer((rng.next_u64() >> 1) as i64));
    let latency = rng.uniform(0.0, 0.1);
    let camera = section(&mut t, "camera");
    camera.insert("mode".into(), Value::String("true_position".into()));
    camera.insert("latency_s".into(), float(latency));
    camera.insert("noise_m".into(), float(rng.uniform(0.0, 1.0) / 640.0));
    camera.insert("seed".into(), Value::Integer((rng.next_u64() >> 1) as i64));
    camera.insert("drop_probability".into(), float(rng.uniform(0.0, 0.3)));
    let jitter = rng.uniform(0.0, 0.4e-3);
    section(&mut t, "controller").insert("period_jitter_s".into(), float(jitter));

    let text = format!(
        "# Scenario {index} of the sweep with seed {seed}: `telesync run` reruns it; add a top-level\n# method = \"paper\" | \"closest_point\" | \"pid_only\" | \"potential_field\" | \"cbf\" to pick the method.\n{}",
        toml::to_string(&t).expect("a TOML table serializes")
    );
    let scenario = Scenario::parse(&text, Path::new(&format!("{name}.toml")))?;
    Ok(DrawnScenario {
        index,
        toml: text,
        scenario,
        word: word.to_string(),
        obstacles: count,
        latency_s: latency,
    })
}
