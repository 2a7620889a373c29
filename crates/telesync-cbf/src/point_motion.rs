//! Velocity and velocity-product acceleration of a point fixed on a link.

use nalgebra::Vector3;
use telesync_core::{JointKind, RobotData, RobotModel};

/// (v_p, a_p) of the point `point` (m, world) fixed on body `link`, at the kinematics in `data`
/// and joint velocities `v` (n): v_p = J_p q̇ and a_p = J̇_p q̇, the acceleration at q̈ = 0.
///
/// The velocity kinematics outward from the base, as in Newton–Euler: through a revolute joint
/// j the body turns at ω_j = ω_{j−1} + z_j q̇_j and its angular acceleration gains
/// ω_{j−1} × z_j q̇_j; a body origin moves with its parent, v_j = v_{j−1} + ω_{j−1} × r,
/// a_j = a_{j−1} + α_{j−1} × r + ω_{j−1} × (ω_{j−1} × r) (r = p_j − p_{j−1}), plus z_j q̇_j and
/// the Coriolis 2 ω_{j−1} × z_j q̇_j through a prismatic joint. The point then moves with its
/// body: v_p = v_i + ω_i × ρ, a_p = a_i + α_i × ρ + ω_i × (ω_i × ρ), ρ = p − p_i.
pub fn point_motion(
    model: &RobotModel,
    data: &RobotData<f64>,
    link: usize,
    point: &Vector3<f64>,
    v: &[f64],
) -> (Vector3<f64>, Vector3<f64>) {
    let mut omega = Vector3::zeros();
    let mut alpha = Vector3::zeros();
    let mut velocity = Vector3::zeros();
    let mut accel = Vector3::zeros();
    let mut previous = Vector3::zeros();
    for (j, joint) in model.joints.iter().enumerate().take(link + 1) {
        let r = data.position[j] - previous;
        accel += alpha.cross(&r) + omega.cross(&omega.cross(&r));
        velocity += omega.cross(&r);
        let zv = data.axis[j] * v[j];
        match joint.kind {
            JointKind::Revolute { .. } => {
                alpha += omega.cross(&zv);
                omega += zv;
            }
            JointKind::Prismatic => {
                accel += omega.cross(&zv) * 2.0;
                velocity += zv;
            }
        }
        previous = data.position[j];
    }
    let rho = point - previous;
    (
        velocity + omega.cross(&rho),
        accel + alpha.cross(&rho) + omega.cross(&omega.cross(&rho)),
    )
}
