//! `telesync model`: one state of a URDF chain, as JSON.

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
    #[arg(long, allow_hyphen_values = true, required = true, value_delimiter = ',', value_parser = number)]
    q: Vec<f64>,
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

/// Every entry of a result finite, or an error naming the quantity.
fn check_finite<'a>(name: &str, values: impl IntoIterator<Item = &'a f64>) -> Result<()> {
    if let Some((i, x)) = values.into_iter().enumerate().find(|(_, x)| !x.is_finite()) {
        bail!("{name} is not finite at this state (entry {i} is {x}): the model or the state is out of range");
    }
    Ok(())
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
    let options = LoadOptions {
        base: args.base.clone(),
        tool: args.tool.clone(),
        gravity: Vector3::new(gravity[0], gravity[1], gravity[2]),
    };
    let model = telesync_urdf::load_file(&args.urdf, &options)?;
    let n = model.dof();
    let q = args.q.clone();
    let v = args.v.clone().unwrap_or_else(|| vec![0.0; n]);
    let tau = args.tau.clone().unwrap_or_else(|| vec![0.0; n]);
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
    check_finite("tool_position", data.tool_position.iter())?;
    check_finite(
        "link_end_positions",
        data.link_end.iter().flat_map(|p| p.iter()),
    )?;
    check_finite("jacobian", jacobian.iter().flatten())?;
    check_finite("mass_matrix", mass.iter().flatten())?;
    check_finite("gravity_torque", &gravity_torque)?;
    check_finite("bias", &bias)?;
    check_finite("acceleration", data.qdd.iter())?;
    check_finite("kinetic_energy", [&kinetic])?;
    check_finite("potential_energy", [&potential])?;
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
