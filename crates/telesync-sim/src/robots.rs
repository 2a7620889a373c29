//! The robots telesync ships, ready to drive.

use std::path::Path;

use telesync_core::control::ControllerParams;
use telesync_core::RobotModel;
use telesync_urdf::LoadOptions;

use crate::scenario::ARM7_URDF;

/// The Franka Panda's "ready" pose (rad).
pub const ARM7_READY: [f64; 7] = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];

/// `arm7` (models/arm7.urdf, embedded), base `panda_link0`, tool `panda_link8`, gravity −z.
pub fn arm7() -> RobotModel {
    telesync_urdf::load_str(
        ARM7_URDF,
        Path::new("builtin:arm7"),
        &LoadOptions::tool("panda_link8"),
    )
    .expect("the embedded arm7 loads")
}

/// The paper's gains on a 3-D task (x, y, z) for a spatial arm: the joint-limit barrier spans
/// each joint's URDF range, and gravity is compensated (a spatial arm cannot hold itself up
/// through a Cartesian PID alone). `offset` places the master's workspace in the arm's (m).
///
/// The gains are [`ControllerParams::paper`]'s (the one source of the paper's values in code),
/// the x gain repeated on z.
pub fn spatial_params(model: &RobotModel, offset: [f64; 3]) -> ControllerParams {
    let mut params = ControllerParams::paper(model.dof());
    params.task_axes = vec![0, 1, 2];
    let on_xyz = |gains: &[f64]| vec![gains[0], gains[1], gains[0]];
    params.kp = on_xyz(&params.kp);
    params.kd = on_xyz(&params.kd);
    params.ki = on_xyz(&params.ki);
    params.master_offset = offset.to_vec();
    params.gravity_compensation = true;
    params.joint_limit = model
        .joints
        .iter()
        .map(|j| 0.5 * (j.limits.upper - j.limits.lower))
        .collect();
    params.joint_center = model
        .joints
        .iter()
        .map(|j| 0.5 * (j.limits.upper + j.limits.lower))
        .collect();
    params
}
