//! `telesync model`: one state of a URDF chain, as JSON.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;
use nalgebra::Vector3;
use serde_json::json;
use telesync_core::dynamics::{
    bias_at_kinematics, forward_dynamics_at_kinematics, gravity_at_kinematics,
    kinetic_energy_from_mass_matrix, mass_matrix_at_kinematics, potential_energy_at_kinematics,
};
use telesync_core::kinematics::{forward_kinematics, tool_jacobian};
use telesync_core::RobotData;
use telesync_urdf::LoadOptions;

#[derive(Args)]
pub struct ModelArgs {
    /// URDF file.
    urdf: PathBuf,
    /// Tool link (end of the chain).
    #[arg(long)]
    tool: String,
    /// Base link (start of the chain); the root of the tool's tree if omitted.
    #[arg(long)]
    base: Option<String>,
    /// Joint positions, comma-separated (rad or m).
    #[arg(long, allow_hyphen_values = true)]
    q: String,
    /// Joint velocities (zeros if omitted).
    #[arg(long, allow_hyphen_values = true)]
    v: Option<String>,
    /// Joint torques for the forward dynamics (zeros if omitted).
    #[arg(long, allow_hyphen_values = true)]
    tau: Option<String>,
    /// Gravity in the base frame (m/s²).
    #[arg(long, allow_hyphen_values = true, default_value = "0,0,-9.81")]
    gravity: String,
}

/// Parses "a,b,c" into numbers, naming the option on error.
pub fn parse_list(option: &str, text: &str) -> Result<Vec<f64>> {
    text.split(',')
        .map(|s| s.trim())
        .filter(|s| !s.is_empty())
        .enumerate()
        .map(|(i, s)| {
            s.parse::<f64>()
                .with_context(|| format!("--{option}: entry {} ({s:?}) is not a number", i + 1))
        })
        .collect()
}

fn rows(m: &nalgebra::DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|r| m.row(r).iter().copied().collect())
        .collect()
}

pub fn model(args: &ModelArgs) -> Result<()> {
    let gravity = parse_list("gravity", &args.gravity)?;
    if gravity.len() != 3 {
        bail!("--gravity needs 3 numbers, got {}", gravity.len());
    }
    let options = LoadOptions {
        base: args.base.clone(),
        tool: args.tool.clone(),
        gravity: Vector3::new(gravity[0], gravity[1], gravity[2]),
    };
    let model = telesync_urdf::load_file(&args.urdf, &options)?;
    let n = model.dof();
    let q = parse_list("q", &args.q)?;
    let v = match &args.v {
        Some(text) => parse_list("v", text)?,
        None => vec![0.0; n],
    };
    let tau = match &args.tau {
        Some(text) => parse_list("tau", text)?,
        None => vec![0.0; n],
    };
    model.check_joint_vector("q", &q)?;
    model.check_joint_vector("v", &v)?;
    model.check_joint_vector("tau", &tau)?;
    let mut data = RobotData::<f64>::new(&model);
    forward_kinematics(&model, &mut data, &q);
    tool_jacobian(&model, &mut data);
    let jacobian: Vec<Vec<f64>> = (0..3)
        .map(|r| data.jacobian.row(r).iter().copied().collect())
        .collect();
    gravity_at_kinematics(&model, &mut data);
    let gravity_torque: Vec<f64> = data.tau.iter().copied().collect();
    bias_at_kinematics(&model, &mut data, &v);
    let bias: Vec<f64> = data.tau.iter().copied().collect();
    mass_matrix_at_kinematics(&model, &mut data);
    let mass = rows(&data.mass_matrix);
    let kinetic = kinetic_energy_from_mass_matrix(&data, &v);
    let potential = potential_energy_at_kinematics(&model, &data);
    forward_dynamics_at_kinematics(&model, &mut data, &q, &v, &tau)?;
    let out = json!({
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
        "acceleration": data.qdd.iter().copied().collect::<Vec<f64>>(),
        "kinetic_energy": kinetic,
        "potential_energy": potential,
    });
    crate::outln!("{}", serde_json::to_string_pretty(&out)?);
    Ok(())
}
