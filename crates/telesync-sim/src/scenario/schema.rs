//! The scenario file's schema: what a TOML scenario may say, as serde types.
//!
//! Reading and writing are symmetric: a [`Scenario`] parsed from TOML is written back by
//! `toml::to_string` as an equivalent file. Unknown keys are refused (`deny_unknown_fields`),
//! fixed-size arrays must have exactly their size, and the strings that choose a variant
//! (`method`, `obstacle_distance`, `sensitivity_scheme`) are enums in lowercase snake case.
//! Ranges and the feasibility of the run are checked when the scenario is built
//! ([`Scenario::build`]).

use std::path::PathBuf;

use serde::de::Error as _;
use serde::{Deserialize, Deserializer, Serialize};
use telesync_core::control;
use telesync_vision::{CameraConfig, CameraMode, Threshold};

pub use crate::methods::Method;

/// Which point of each link the obstacle term measures from (see
/// [`control::ObstacleDistance`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObstacleDistance {
    /// The far end of each link, the paper's eq (19).
    LinkEnd,
    /// The closest point of each link segment.
    ClosestPoint,
}

impl From<ObstacleDistance> for control::ObstacleDistance {
    fn from(d: ObstacleDistance) -> Self {
        match d {
            ObstacleDistance::LinkEnd => control::ObstacleDistance::LinkEnd,
            ObstacleDistance::ClosestPoint => control::ObstacleDistance::ClosestPoint,
        }
    }
}

/// How the sensitivity equation is stepped (see [`control::SensitivityScheme`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensitivityScheme {
    ImplicitTrapezoid,
    ImplicitExplicit,
}

impl From<SensitivityScheme> for control::SensitivityScheme {
    fn from(s: SensitivityScheme) -> Self {
        match s {
            SensitivityScheme::ImplicitTrapezoid => control::SensitivityScheme::ImplicitTrapezoid,
            SensitivityScheme::ImplicitExplicit => control::SensitivityScheme::ImplicitExplicit,
        }
    }
}

/// One value for every joint, or one per joint.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum PerJoint {
    One(f64),
    List(Vec<f64>),
}

impl PerJoint {
    /// The n values; fails with the count given when it is neither 1 nor n.
    pub fn expand(&self, n: usize) -> Result<Vec<f64>, usize> {
        match self {
            PerJoint::One(x) => Ok(vec![*x; n]),
            PerJoint::List(v) if v.len() == 1 => Ok(vec![v[0]; n]),
            PerJoint::List(v) if v.len() == n => Ok(v.clone()),
            PerJoint::List(v) => Err(v.len()),
        }
    }
}

/// Deserializes `[f64; N]` from an array of exactly N numbers (serde's own array impl ignores
/// entries past the N-th).
fn exact<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<[f64; N], D::Error> {
    let values = Vec::<f64>::deserialize(d)?;
    let expected = format!("exactly {N} numbers");
    <[f64; N]>::try_from(values.as_slice())
        .map_err(|_| D::Error::invalid_length(values.len(), &expected.as_str()))
}

/// Deserializes a list of `[f64; N]`, each of exactly N numbers.
fn exact_each<'de, D: Deserializer<'de>, const N: usize>(d: D) -> Result<Vec<[f64; N]>, D::Error> {
    let rows = Vec::<Vec<f64>>::deserialize(d)?;
    rows.iter()
        .map(|row| {
            <[f64; N]>::try_from(row.as_slice()).map_err(|_| {
                let expected = format!("each entry exactly {N} numbers");
                D::Error::invalid_length(row.len(), &expected.as_str())
            })
        })
        .collect()
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SlaveSection {
    /// `builtin:slave_planar3`, `builtin:arm7`, or a URDF path relative to the scenario.
    pub urdf: String,
    pub base_link: Option<String>,
    pub tool_link: String,
    /// Gravitational acceleration in the base frame (m/s², 3).
    #[serde(deserialize_with = "exact")]
    pub gravity: [f64; 3],
    /// Joint positions at t = 0 (n, rad).
    pub initial_q: Vec<f64>,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MasterSection {
    pub l2_m: f64,
    pub l3_m: f64,
    /// The master's joints at rest (3, rad).
    #[serde(deserialize_with = "exact")]
    pub initial_q: [f64; 3],
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ControllerSection {
    pub period_s: f64,
    pub task_axes: Vec<usize>,
    pub kp: Vec<f64>,
    pub kd: Vec<f64>,
    pub ki: Vec<f64>,
    pub gamma: PerJoint,
    pub alpha: PerJoint,
    pub rho: PerJoint,
    pub mu: PerJoint,
    /// Half-ranges of the joint-limit barrier (rad); the URDF's limits if absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint_limit_rad: Option<PerJoint>,
    /// Centres of the joint ranges (rad); the URDF's if absent (0 when `joint_limit_rad` is
    /// given without centres: symmetric limits).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint_center_rad: Option<PerJoint>,
    pub barrier_margin_rad: f64,
    pub master_scale: f64,
    pub master_offset_m: Vec<f64>,
    pub master_velocity_filter_s: f64,
    pub obstacle_distance: ObstacleDistance,
    pub link_radius_m: f64,
    pub sensitivity_limit: f64,
    /// Add the model's gravity torque to τ (not in the paper).
    #[serde(default)]
    pub gravity_compensation: bool,
    pub sensitivity_scheme: SensitivityScheme,
    /// Joint damping K_N in the task's null space (N·m·s/rad, 0 ≤ K_N ≤ 10⁴; not in the
    /// paper): the term −K_N N(q) q̇ of the control torque. 0 if absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub null_space_damping: Option<f64>,
    /// Control-period jitter (s): each tick runs late by U(0, jitter) after its nominal time
    /// k·period, and the plant runs between the ticks' actual times; 0 if absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub period_jitter_s: Option<f64>,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct OperatorSection {
    pub text: String,
    pub x_height_m: f64,
    /// Width of the whole text (m); the letters are scaled horizontally to it. Natural
    /// proportions if absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub width_m: Option<f64>,
    #[serde(deserialize_with = "exact")]
    pub origin_m: [f64; 2],
    pub hold_s: f64,
    pub approach_s: f64,
    pub write_end_s: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSection {
    pub radius_m: f64,
    /// Waypoints [t (s), x (m), y (m)].
    #[serde(deserialize_with = "exact_each")]
    pub path: Vec<[f64; 3]>,
}

/// The controller's safety layer (see `telesync_core::control::SafetyParams`); every key is
/// optional, its default derived from the slave's model.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SafetySection {
    /// Box |τ_O,i| ≤ τ_O,max,i on the optimal term (N·m; one value or one per joint); default a
    /// quarter of each joint's effort limit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tau_o_limit_nm: Option<PerJoint>,
    /// Whether the joint-limit guard brakes joints near their limits (default true).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit_guard: Option<bool>,
    /// Where the guard brings a joint to rest, inside its limit (rad; default 0.05).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit_guard_margin_rad: Option<f64>,
    /// Whether the divergence monitor may reset the optimal term (default true).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub monitor: Option<bool>,
    /// How long the optimal term stays off after a reset (s; default 2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub monitor_holdoff_s: Option<f64>,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlantSection {
    pub substeps: usize,
    /// The plant's model against the controller's: factors on each body's mass (and inertia),
    /// its centre-of-mass offset, the joints' viscous friction and rotor inertia; 1 if absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_scale: Option<PerJoint>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub com_scale: Option<PerJoint>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction_scale: Option<PerJoint>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotor_inertia_scale: Option<PerJoint>,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EncoderSection {
    pub counts_per_rev: u32,
    pub noise_rad: f64,
    pub seed: u64,
}

/// The camera modes a scenario's `[camera] mode` names: the vision pipeline, or the obstacles'
/// true centres.
pub const CAMERA_MODES: [&str; 2] = ["vision", "true_position"];

/// The camera's settings as the scenario writes them (`mode` "vision" or "true_position",
/// `threshold` 0-255 or −1 for Otsu's); [`CameraSection::config`] gives the vision crate's typed
/// [`CameraConfig`], which bounds them.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CameraSection {
    pub mode: String,
    pub rate_hz: f64,
    pub latency_s: f64,
    pub noise_m: f64,
    pub width_px: u32,
    pub height_px: u32,
    #[serde(deserialize_with = "exact")]
    pub view_center_m: [f64; 2],
    pub pixels_per_m: f64,
    pub pixel_noise: f64,
    pub blur_px: f64,
    pub threshold: i32,
    pub min_area_px: u32,
    pub seed: u64,
    /// Probability that a frame is lost (never delivered; the controller keeps the last one it
    /// got), each frame drawn apart from the camera's `seed`; 0 if absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drop_probability: Option<f64>,
}

impl CameraSection {
    /// The vision crate's settings (a `mode` other than "vision" is the true-position camera; a
    /// threshold outside 0-255 is Otsu's: the scenario's checks refuse both before).
    pub fn config(&self) -> CameraConfig {
        CameraConfig {
            mode: if self.mode == "vision" {
                CameraMode::Vision
            } else {
                CameraMode::TruePosition
            },
            rate_hz: self.rate_hz,
            latency_s: self.latency_s,
            noise_m: self.noise_m,
            width_px: self.width_px,
            height_px: self.height_px,
            view_center_m: self.view_center_m,
            pixels_per_m: self.pixels_per_m,
            pixel_noise: self.pixel_noise,
            blur_px: self.blur_px,
            threshold: u8::try_from(self.threshold).map_or(Threshold::Otsu, Threshold::Fixed),
            min_area_px: self.min_area_px,
            seed: self.seed,
        }
    }
}

/// A scenario as written in TOML.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub name: String,
    /// The slave controller; the paper's if absent.
    #[serde(default)]
    pub method: Method,
    pub duration_s: f64,
    pub compare_pid_only: bool,
    pub transient_s: f64,
    pub slave: SlaveSection,
    pub master: MasterSection,
    pub controller: ControllerSection,
    pub operator: OperatorSection,
    pub plant: PlantSection,
    pub encoders: EncoderSection,
    pub camera: CameraSection,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub safety: Option<SafetySection>,
    #[serde(default)]
    pub obstacles: Vec<ObstacleSection>,
    /// Where the scenario came from (for errors and relative URDF paths); not in the TOML.
    #[serde(skip)]
    pub source: PathBuf,
    /// The text it was parsed from (for the lines of errors); empty for a scenario made in code.
    #[serde(skip)]
    pub(crate) text: String,
}
