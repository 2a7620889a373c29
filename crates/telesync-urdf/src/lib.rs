//! Serial chains from URDF.
//!
//! [`load_file`] reads a URDF with `urdf-rs`, picks the chain from a base link to a tool link
//! (links off that path are ignored), folds fixed joints into the bodies and frames around them,
//! and builds a [`telesync_core::RobotModel`]. Rotor inertia comes from `<transmission>` blocks in
//! Drake's convention (`<actuator><drake:rotor_inertia value=…/><drake:gear_ratio value=…/>`,
//! armature = rotor inertia × gear ratio²), which urdf-rs does not read: a small pass over the
//! same document with `roxmltree` reads them, and gives the line numbers of error messages.

mod error;
mod loader;
mod source;
mod transmission;

pub use error::UrdfError;
pub use loader::{load_file, load_str, LoadOptions};
