//! Reflected rotor inertia from `<transmission>` blocks (Drake's convention).

use std::collections::HashMap;

use crate::source::Source;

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

/// Reads every `<transmission>`: joint name → actuator. A value that is not a number is an
/// error naming its line.
pub(crate) fn read(source: &Source) -> Result<HashMap<String, Actuator>, (u32, String)> {
    let mut actuators = HashMap::new();
    for tr in source
        .doc
        .root_element()
        .children()
        .filter(|n| n.has_tag_name("transmission"))
    {
        let Some(joint) = tr.children().find(|c| c.has_tag_name("joint")) else {
            continue;
        };
        let Some(joint_name) = joint.attribute("name") else {
            return Err((
                source.line(joint),
                "<joint> in <transmission> needs a name".into(),
            ));
        };
        let Some(actuator) = tr.children().find(|c| c.has_tag_name("actuator")) else {
            continue;
        };
        let value = |local: &str, default: f64| -> Result<f64, (u32, String)> {
            match actuator.children().find(|c| c.tag_name().name() == local) {
                None => Ok(default),
                Some(node) => {
                    let text = node.attribute("value").unwrap_or("");
                    text.trim()
                        .parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite() && *v >= 0.0)
                        .ok_or((
                            source.line(node),
                            format!("<{local} value=\"{text}\">: expected a finite number ≥ 0"),
                        ))
                }
            }
        };
        actuators.insert(
            joint_name.to_string(),
            Actuator {
                rotor_inertia: value("rotor_inertia", 0.0)?,
                gear_ratio: value("gear_ratio", 1.0)?,
                line: source.line(actuator),
            },
        );
    }
    Ok(actuators)
}
