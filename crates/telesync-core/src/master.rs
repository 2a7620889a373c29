//! The paper's master robot: closed-form kinematics of eq (17).

use nalgebra::Vector3;

use crate::Kinematics;

/// The 3-DOF master of the paper (Fig. 1), a pantograph-like mechanism whose third angle is
/// absolute (eq 17 uses cos q3, not cos(q2 + q3)). y is up, as in the paper's section 6:
///
/// x = (l2 cos q2 + l3 cos q3) cos q1, y = −(l2 sin q2 + l3 sin q3), z = (l2 cos q2 + l3 cos q3) sin q1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PantographMaster {
    /// Length of the second link (m).
    pub l2: f64,
    /// Length of the third link (m).
    pub l3: f64,
}

impl Default for PantographMaster {
    /// The paper's master: l2 = 0.25 m, l3 = 0.26 m.
    fn default() -> Self {
        Self { l2: 0.25, l3: 0.26 }
    }
}

impl PantographMaster {
    /// Joint angles (rad) that put the end effector at (x, y) in the plane q1 = 0, on the branch
    /// of the paper's initial pose (q2 = π/2, q3 = 0 at (0.26, −0.25)). `None` if unreachable.
    pub fn inverse_planar(&self, x: f64, y: f64) -> Option<[f64; 3]> {
        let (a, b) = (self.l2, self.l3);
        // (x, −y) = a (cos q2, sin q2) + b (cos q3, sin q3).
        let (ux, uy) = (x, -y);
        let d2 = ux * ux + uy * uy;
        let d = d2.sqrt();
        if !(d.is_finite()) || d > a + b || d < (a - b).abs() || d == 0.0 {
            return None;
        }
        let cos_beta = ((a * a + d2 - b * b) / (2.0 * a * d)).clamp(-1.0, 1.0);
        let q2 = uy.atan2(ux) + cos_beta.acos();
        let q3 = (uy - a * q2.sin()).atan2(ux - a * q2.cos());
        Some([0.0, q2, q3])
    }
}

impl Kinematics for PantographMaster {
    fn dof(&self) -> usize {
        3
    }

    fn tool_position(&self, q: &[f64]) -> Vector3<f64> {
        let reach = self.l2 * q[1].cos() + self.l3 * q[2].cos();
        Vector3::new(
            reach * q[0].cos(),
            -(self.l2 * q[1].sin() + self.l3 * q[2].sin()),
            reach * q[0].sin(),
        )
    }
}
