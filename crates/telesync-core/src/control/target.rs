//! The master as one producer of the slave's target: joint readings → eq (17) → scale and
//! offset → [`TaskTarget`], with the target velocity estimated from successive readings.
//!
//! A reading is taken in two steps so that a step the controller rejects leaves the estimator
//! as it was: [`MasterTarget::propose`] computes the target and the estimator state it leads to
//! without changing anything, and [`MasterTarget::commit`] keeps that state once the controller
//! has accepted the step.

use super::{ControllerParams, MasterMap, StepError, TaskTarget, VelocityEstimator};
use crate::Kinematics;

/// The paper's master side: the master's forward kinematics, the master → target map and the
/// target-velocity estimator. Feed it each master reading; hand its target to the controller.
pub struct MasterTarget {
    master: Box<dyn Kinematics + Send + Sync>,
    map: MasterMap,
    estimator: VelocityEstimator,
}

/// The target of one master reading and the estimator state that taking the reading leads to.
#[derive(Debug, Clone, Copy, PartialEq)]
#[must_use = "hand `target` to the controller and commit the reading once the step is accepted"]
pub struct MasterReading {
    /// The slave's target: position (m) and estimated velocity (m/s) on the task axes.
    pub target: TaskTarget,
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

    /// The target for the master's joint readings `master_q` at `time` (s), nothing changed:
    /// [`commit`](Self::commit) the reading once the controller accepted the step. A reading of
    /// the wrong size or with a non-finite entry is rejected.
    pub fn propose(&self, time: f64, master_q: &[f64]) -> Result<MasterReading, StepError> {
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
        let mut estimator = self.estimator;
        let velocity = estimator.update(time, &position);
        Ok(MasterReading {
            target: TaskTarget { position, velocity },
            estimator,
        })
    }

    /// Keeps the estimator state of `reading` (from [`propose`](Self::propose) on this master):
    /// the reading is now part of the velocity estimate.
    pub fn commit(&mut self, reading: &MasterReading) {
        self.estimator = reading.estimator;
    }

    /// [`propose`](Self::propose) and [`commit`](Self::commit) at once, for a caller whose
    /// controller cannot reject the step that follows.
    pub fn target(&mut self, time: f64, master_q: &[f64]) -> Result<TaskTarget, StepError> {
        let reading = self.propose(time, master_q)?;
        self.commit(&reading);
        Ok(reading.target)
    }

    /// The current target-velocity estimate (m/s on the task axes; zero before two readings).
    pub fn velocity_estimate(&self) -> [f64; 3] {
        self.estimator.velocity()
    }

    /// The last reading committed: its time (s) and target position (m); None before the first.
    pub fn last_reading(&self) -> Option<(f64, [f64; 3])> {
        self.estimator.previous()
    }

    /// Forgets the velocity estimator's history.
    pub fn reset(&mut self) {
        self.estimator.reset();
    }
}
