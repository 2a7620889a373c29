//! Reflected rotor inertia from `<transmission>` blocks (Drake's convention).

use roxmltree::Node;

use crate::source::{child, elements, Source};
use crate::UrdfError;

/// A joint's actuator as its transmission describes it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Actuator {
    pub rotor_inertia: f64,
    pub gear_ratio: f64,
    pub line: u32,
}

impl Actuator {
    /// Reflected inertia at the joint: rotor inertia × gear ratio² (kg·m²).
    pub fn armature(&self) -> f64 {
        self.rotor_inertia * self.gear_ratio * self.gear_ratio
    }
}

/// Reads one `<transmission>`: the joint it drives and its actuator, or `None` when it has no
/// joint or no `<actuator>` with Drake's `rotor_inertia` or `gear_ratio` (ROS transmissions:
/// hardware interfaces and mechanical reductions, which do not change the dynamics). A value
/// that is not a finite number ≥ 0 is an error naming its line.
pub(crate) fn read(
    source: &Source,
    transmission: Node,
) -> Result<Option<(String, Actuator)>, UrdfError> {
    let Some(joint) = child(transmission, "joint") else {
        return Ok(None);
    };
    let joint_name = source.required(joint, "name", "the name of the joint driven")?;
    let Some(actuator) = child(transmission, "actuator") else {
        return Ok(None);
    };
    let drake = |local: &str| elements(actuator).find(|c| c.tag_name().name() == local);
    if drake("rotor_inertia").is_none() && drake("gear_ratio").is_none() {
        return Ok(None);
    }
    let value = |local: &str, default: f64| -> Result<f64, UrdfError> {
        match drake(local) {
            None => Ok(default),
            Some(node) => source
                .numbers::<1>(node, "value", None, |v| v >= 0.0, "a finite number ≥ 0")
                .map(|[v]| v),
        }
    };
    Ok(Some((
        joint_name.to_string(),
        Actuator {
            rotor_inertia: value("rotor_inertia", 0.0)?,
            gear_ratio: value("gear_ratio", 1.0)?,
            line: source.line(actuator),
        },
    )))
}
