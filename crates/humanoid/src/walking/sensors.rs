//! The walking controller from the robot's sensors (DESIGN §13): the state
//! estimator turns a [`SensorReading`] into the observation [`WalkingController::step`]
//! takes.

use nalgebra::DVector;

use super::{JointCommand, Observation, WalkingController, WalkingError};
use crate::estimation::{SensorReading, StateEstimator};

impl WalkingController {
    /// One control tick from the robot's sensors: the estimator's q and v
    /// (attitude filter, contact-aided Kalman filter, stance from the foot loads or
    /// the gait schedule) and the reading's foot wrenches, less the offsets the
    /// estimator learns while each foot is in the air, as the observation of
    /// [`WalkingController::step`]. A bad reading is
    /// [`WalkingError::Observation`] and changes nothing; the next good one works.
    /// Allocation-free.
    pub fn step_sensors(&mut self, reading: &SensorReading) -> Result<&JointCommand, WalkingError> {
        let schedule = self.stack.stance();
        // Taken out for the call (an empty DVector does not allocate), put back after.
        let mut q = std::mem::replace(&mut self.estimated_q, DVector::zeros(0));
        let mut v = std::mem::replace(&mut self.estimated_v, DVector::zeros(0));
        let result = self
            .estimator
            .update(reading, schedule, &mut q, &mut v)
            .map_err(WalkingError::from)
            .and_then(|()| {
                // The wrenches less the offsets the estimator learnt in swing.
                let wrenches = *self.estimator.foot_wrenches();
                let observation = Observation {
                    t: reading.t,
                    q: &q,
                    v: &v,
                    foot_wrenches: reading.foot_wrenches.map(|_| &wrenches),
                };
                let filter_com = self.config.estimator.com_filter.is_some();
                self.step_with(&observation, filter_com).map(|_| ())
            });
        self.estimated_q = q;
        self.estimated_v = v;
        result.map(|()| &self.command)
    }

    /// The q and v the estimator gave at the last [`WalkingController::step_sensors`].
    pub fn estimated_state(&self) -> (&DVector<f64>, &DVector<f64>) {
        (&self.estimated_q, &self.estimated_v)
    }

    pub fn estimator(&self) -> &StateEstimator {
        &self.estimator
    }
}
