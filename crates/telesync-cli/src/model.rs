//! `telesync model`: one state of a URDF chain, as JSON.
//!
//! A chain without forward dynamics (some joint moves no inertia) still gets its kinematics,
//! mass matrix and bias forces; the acceleration is left out, `acceleration_unavailable` says
//! why, and the command exits with an error after printing.

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::Args;
use nalgebra::Vector3;
use serde_json::json;
use telesync_core::dynamics::{
    bias_at_kinematics, forward_dynamics_at_kinematics, gravity_at_kinematics,
    kinetic_energy_from_mass_matrix, mass_matrix_at_kinematics, potential_energy_at_kinematics,
};
use telesync_core::kinematics::{forward_kinematics, tool_jacobian};
use telesync_core::RobotData;
use telesync_urdf::{LoadOptions, Urdf};

#[derive(Args)]
pub struct ModelArgs {
    /// URDF file.
    urdf: PathBuf,
    /// Tool link (end of the chain); without it, the command lists the chains' ends.
    #[arg(long)]
    tool: Option<String>,
    /// Base link (start of the chain); the root of the tool's tree if omitted.
    #[arg(long)]
    base: Option<String>,
    /// Joint positions, comma-separated (rad or m).
    #[arg(long, allow_hyphen_values = true, value_delimiter = ',', value_parser = number)]
    q: Option<Vec<f64>>,
    /// Joint velocities (zeros if omitted).
    #[arg(long, allow_hyphen_values = true, value_delimiter = ',', value_parser = number)]
    v: Option<Vec<f64>>,
    /// Joint torques for the forward dynamics (zeros if omitted).
    #[arg(long, allow_hyphen_values = true, value_delimiter = ',', value_parser = number)]
    tau: Option<Vec<f64>>,
    /// Gravity in the base frame (m/s²).
    #[arg(long, allow_hyphen_values = true, value_delimiter = ',', value_parser = number,
          default_value = "0,0,-9.81")]
    gravity: Vec<f64>,
}

/// One entry of a comma-separated list: a number, and an empty entry is an error.
pub fn number(text: &str) -> Result<f64, String> {
    let text = text.trim();
    if text.is_empty() {
        return Err(
            "an empty entry (two commas in a row, or one at an end): expected a number".into(),
        );
    }
    text.parse::<f64>()
        .map_err(|_| format!("{text:?} is not a number"))
}

fn rows(m: &nalgebra::DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|r| m.row(r).iter().copied().collect())
        .collect()
}

pub fn model(args: &ModelArgs) -> Result<()> {
    let gravity = &args.gravity;
    if gravity.len() != 3 {
        bail!("--gravity needs 3 numbers, got {}", gravity.len());
    }
    let urdf = Urdf::read_file(&args.urdf)?;
    let Some(tool) = &args.tool else {
        bail!("{}", tools_hint(&urdf));
    };
    let options = LoadOptions {
        base: args.base.clone(),
        tool: tool.clone(),
        gravity: Vector3::new(gravity[0], gravity[1], gravity[2]),
    };
    let loaded = urdf.chain(&options)?;
    for warning in &loaded.warnings {
        eprintln!("telesync: warning: {warning}");
    }
    let model = &loaded.model;
    let n = model.dof();
    let Some(q) = &args.q else {
        bail!(
            "--q is required: {n} joint positions ({})",
            model
                .joints
                .iter()
                .map(|j| j.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        );
    };
    let q = q.clone();
    let v = args.v.clone().unwrap_or_else(|| vec![0.0; n]);
    let tau = args.tau.clone().unwrap_or_else(|| vec![0.0; n]);
    model.check_joint_vector("q", &q)?;
    model.check_joint_vector("v", &v)?;
    model.check_joint_vector("tau", &tau)?;
    let mut data = RobotData::<f64>::new(model);
    forward_kinematics(model, &mut data, &q);
    tool_jacobian(model, &mut data);
    let jacobian: Vec<Vec<f64>> = (0..3)
        .map(|r| data.jacobian.row(r).iter().copied().collect())
        .collect();
    gravity_at_kinematics(model, &mut data);
    let gravity_torque: Vec<f64> = data.tau.iter().copied().collect();
    bias_at_kinematics(model, &mut data, &v);
    let bias: Vec<f64> = data.tau.iter().copied().collect();
    mass_matrix_at_kinematics(model, &mut data);
    let mass = rows(&data.mass_matrix);
    let kinetic = kinetic_energy_from_mass_matrix(&data, &v);
    let potential = potential_energy_at_kinematics(model, &data);
    let mut out = json!({
        "robot": model.name,
        "base": model.base,
        "tool": model.tool,
        "joints": model.joints.iter().map(|j| j.name.clone()).collect::<Vec<_>>(),
        "tool_position": data.tool_position.iter().copied().collect::<Vec<f64>>(),
        "link_end_positions": data.link_end.iter().map(|p| vec![p.x, p.y, p.z]).collect::<Vec<_>>(),
        "jacobian": jacobian,
        "mass_matrix": mass,
        "gravity_torque": gravity_torque,
        "bias": bias,
        "kinetic_energy": kinetic,
        "potential_energy": potential,
    });
    let dynamics = loaded.check_dynamics();
    match &dynamics {
        Ok(()) => {
            forward_dynamics_at_kinematics(model, &mut data, &q, &v, &tau)?;
            out["acceleration"] = json!(data.qdd.iter().copied().collect::<Vec<f64>>());
        }
        Err(e) => out["acceleration_unavailable"] = json!(e.to_string()),
    }
    // In the order they are computed, so that the first quantity named is the cause.
    for key in [
        "tool_position",
        "link_end_positions",
        "jacobian",
        "mass_matrix",
        "gravity_torque",
        "bias",
        "kinetic_energy",
        "potential_energy",
        "acceleration",
    ] {
        if let Some(value) = out.get(key) {
            check_finite(value, key)?;
        }
    }
    crate::outln!("{}", serde_json::to_string_pretty(&out)?);
    if let Err(e) = dynamics {
        bail!("no acceleration for this chain: {e}");
    }
    Ok(())
}

/// Refuses a result with a non-finite number (JSON would print it as null), naming it.
fn check_finite(value: &serde_json::Value, path: &str) -> Result<()> {
    match value {
        serde_json::Value::Null => bail!("{path} is not finite (the state is too large for f64)"),
        serde_json::Value::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                check_finite(item, &format!("{path}[{i}]"))?;
            }
        }
        serde_json::Value::Object(map) => {
            for (key, item) in map {
                check_finite(item, key)?;
            }
        }
        _ => {}
    }
    Ok(())
}

/// Which tools (chain ends) the URDF offers, for a command run without `--tool`.
fn tools_hint(urdf: &Urdf) -> String {
    let (chains, _) = crate::urdf::chains(urdf);
    let tools: Vec<String> = chains
        .iter()
        .map(|c| match (&c.loaded, &c.dynamics) {
            (Ok(l), Ok(())) => format!(
                "  {} (from {}, {} moving joints)",
                c.tool,
                c.root,
                l.model.dof()
            ),
            (Ok(l), Err(_)) => format!(
                "  {} (from {}, {} moving joints; no forward dynamics)",
                c.tool,
                c.root,
                l.model.dof()
            ),
            (Err(_), _) => format!(
                "  {} (from {}; cannot be loaded, see `telesync urdf`)",
                c.tool, c.root
            ),
        })
        .collect();
    if tools.is_empty() {
        return format!(
            "{}: --tool is required, but no link has a moving joint above it",
            urdf.file.display()
        );
    }
    format!(
        "--tool is required; the chains of {} end at:\n{}",
        urdf.file.display(),
        tools.join("\n")
    )
}
