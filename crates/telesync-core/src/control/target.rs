//! The master as one producer of the slave's target: joint readings → eq (17) → scale and
//! offset → [`TaskTarget`], with the target velocity estimated from successive readings.

use super::{ControllerParams, MasterMap, StepError, TaskTarget, VelocityEstimator};
use crate::Kinematics;

/// The paper's master side: the master's forward kinematics, the master → target map and the
/// target-velocity estimator. Feed it each master reading; hand its target to the controller.
pub struct MasterTarget {
    master: Box<dyn Kinematics + Send + Sync>,
    map: MasterMap,
    estimator: VelocityEstimator,
}

impl MasterTarget {
    /// The map X_target = scale · X_M(task axes) + offset and the velocity filter of `params`.
    pub fn new(master: Box<dyn Kinematics + Send + Sync>, params: &ControllerParams) -> Self {
        Self {
            master,
            map: MasterMap::from_params(params),
            estimator: VelocityEstimator::new(params.master_velocity_filter),
        }
    }

    /// Number of master joints.
    pub fn dof(&self) -> usize {
        self.master.dof()
    }

    /// The target for the master's joint readings `master_q` at `time` (s). A reading of the
    /// wrong size or with a non-finite entry is rejected and the estimator is left unchanged.
    pub fn target(&mut self, time: f64, master_q: &[f64]) -> Result<TaskTarget, StepError> {
        crate::error::check_vector("master q", master_q, self.master.dof())
            .map_err(StepError::from_reading)?;
        if !time.is_finite() {
            return Err(StepError::NonFiniteInput {
                what: "master time",
                index: 0,
                value: time,
            });
        }
        let position = self.map.target_from_joints(self.master.as_ref(), master_q);
        let velocity = self.estimator.update(time, &position);
        Ok(TaskTarget { position, velocity })
    }

    /// Forgets the velocity estimator's history.
    pub fn reset(&mut self) {
        self.estimator.reset();
    }
}
