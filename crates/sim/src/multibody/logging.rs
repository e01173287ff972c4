//! The multibody plant's state into the Foxglove robot log (DESIGN §8, §10):
//! [`MultibodyPlant::log_config`] names its contact points and feet,
//! [`MultibodyPlant::fill_log_sample`] copies one instant into a record without
//! recomputing anything (after `step`, the plant's Data already holds the frame
//! placements of that instant), and [`PlantLog`] writes every n-th step of a run
//! into an MCAP file.

use std::collections::BTreeMap;
use std::num::NonZeroUsize;
use std::path::PathBuf;

use poise_log::{
    ContactSample, EstimateSample, FootSample, LogError, LogSummary, RobotLayout, RobotLogConfig, RobotLogFormat,
    RobotLogger, RobotSample,
};

use super::plant::MultibodyPlant;

impl MultibodyPlant {
    /// [`RobotLogConfig`] defaults for this plant and the URDF its Model came from:
    /// contact points named `link/i` (feet) or `link` (other points), feet by link.
    pub fn log_config(&self, urdf: &str) -> RobotLogConfig {
        let mut seen = vec![0usize; self.feet().len()];
        let names = self
            .contacts()
            .iter()
            .enumerate()
            .map(|(i, c)| match c.foot {
                Some(k) => {
                    seen[k] += 1;
                    format!("{}/{}", self.feet()[k].link, seen[k] - 1)
                }
                None => format!("point{i}"),
            })
            .collect();
        let feet = self.feet().iter().map(|f| f.link.clone()).collect();
        RobotLogConfig::new(urdf, names, feet)
    }

    /// Copies the current instant into `sample` (allocation-free): link placements,
    /// joint positions, velocities and applied torques, COM, per-point forces, foot
    /// and overall COPs, the non-foot-contact flag.
    pub fn fill_log_sample(&self, layout: &RobotLayout, sample: &mut RobotSample) {
        let nv = self.model().nv;
        let v0 = nv - self.actuated();
        sample.t = self.time();
        // The generalised torque on each dof: zero on the base, the applied
        // (saturated) torque on the actuated dofs.
        let tau = self.applied_torque();
        let effort = |i: usize| {
            if i >= v0 {
                tau.get(i - v0).copied().unwrap_or(0.0)
            } else {
                0.0
            }
        };
        sample.set_kinematics(
            layout,
            self.data(),
            self.q().as_slice(),
            Some(self.v().as_slice()),
            None,
        );
        layout.fill_efforts(&mut sample.joint_effort, effort);
        let (com, vel, acc) = (self.com(), self.com_velocity(), self.com_acceleration());
        sample.com = [com.x, com.y, com.z];
        sample.com_velocity = [vel.x, vel.y, vel.z];
        sample.com_acceleration = [acc.x, acc.y, acc.z];
        for (slot, c) in sample.contacts.iter_mut().zip(self.contacts()) {
            *slot = ContactSample {
                position: [c.position.x, c.position.y, c.position.z],
                force: [c.force.x, c.force.y, c.force.z],
            };
        }
        for (k, slot) in sample.feet.iter_mut().enumerate() {
            let normal: f64 = self
                .contacts()
                .iter()
                .filter(|c| c.foot == Some(k))
                .map(|c| c.normal_force)
                .sum();
            let cop = self.foot_cops().get(k).copied().flatten().unwrap_or_default();
            let wrench = self.foot_wrench(k);
            *slot = FootSample {
                cop: [cop.x, cop.y, cop.z],
                normal_force: normal,
                wrench: std::array::from_fn(|i| wrench[i]),
            };
        }
        let cop = self.cop().unwrap_or_default();
        sample.cop = [cop.x, cop.y, cop.z];
        sample.non_foot_contact = self.non_foot_contact();
    }
}

/// The Foxglove robot log of a multibody run (`poise sim`, `poise walk`): every
/// `every`-th plant step into an MCAP file. The logger needs the plant's model and
/// contact layout, so it is created at the first recorded step; an error there is
/// kept (the run goes on) and reported by [`PlantLog::take_error`] or
/// [`PlantLog::finish`] once the run is over.
pub struct PlantLog {
    path: PathBuf,
    urdf: &'static str,
    capacity: usize,
    metadata: BTreeMap<String, String>,
    every: usize,
    format: RobotLogFormat,
    step: usize,
    log: Option<(RobotLogger, RobotLayout)>,
    error: Option<LogError>,
}

impl PlantLog {
    /// The most records a log buffers: enough for 10 s at 2 kHz, every step.
    pub const MAX_CAPACITY: usize = 20_000;

    /// A log to `path` of the robot in `urdf` (the URDF the plant's model came
    /// from), with room for `records` records, clamped to 16..=[`Self::MAX_CAPACITY`]
    /// (offline: the writer never drops one). `metadata` goes into the file with the
    /// logger's own.
    pub fn new(
        path: impl Into<PathBuf>,
        urdf: &'static str,
        every: NonZeroUsize,
        records: usize,
        metadata: BTreeMap<String, String>,
    ) -> Self {
        Self {
            path: path.into(),
            urdf,
            capacity: records.clamp(16, Self::MAX_CAPACITY),
            metadata,
            every: every.get(),
            format: RobotLogFormat::Foxglove,
            step: 0,
            log: None,
            error: None,
        }
    }

    /// The same log in another encoding (Foxglove's JSON by default).
    pub fn with_format(mut self, format: RobotLogFormat) -> Self {
        self.format = format;
        self
    }

    /// The records a run of `duration` at plant step `dt` needs when every
    /// `every`-th step is logged (the first step included).
    pub fn records_for(duration: f64, dt: f64, every: NonZeroUsize) -> usize {
        (duration / dt / every.get() as f64).ceil() as usize + 1
    }

    /// Logging every this many plant steps.
    pub fn every(&self) -> usize {
        self.every
    }

    /// Call after every plant step.
    pub fn record(&mut self, plant: &MultibodyPlant) {
        self.record_with_estimate(plant, None);
    }

    /// [`PlantLog::record`] with the state estimator's view of this step beside
    /// the truth (the `/estimate` channel).
    pub fn record_with_estimate(&mut self, plant: &MultibodyPlant, estimate: Option<EstimateSample>) {
        if self.log.is_none() && self.error.is_none() {
            let mut config = plant.log_config(self.urdf);
            config.capacity = self.capacity;
            config.format = self.format;
            // Offline: wait for the writer rather than lose a record.
            config.when_full = poise_log::WhenFull::Wait;
            config.metadata.extend(std::mem::take(&mut self.metadata));
            match RobotLogger::create(&self.path, plant.model(), config) {
                Ok(logger) => {
                    let layout = logger.layout().clone();
                    self.log = Some((logger, layout));
                }
                Err(err) => self.error = Some(err),
            }
        }
        if let Some((logger, layout)) = &mut self.log {
            if self.step % self.every == 0 {
                logger.record_with(|s| {
                    plant.fill_log_sample(layout, s);
                    s.estimate = estimate;
                });
            }
        }
        self.step += 1;
    }

    /// The error of the first step, if the log could not be created (once: taken).
    pub fn take_error(&mut self) -> Result<(), LogError> {
        match self.error.take() {
            Some(err) => Err(err),
            None => Ok(()),
        }
    }

    /// Finishes the file and says what it holds; `None` if no step was recorded.
    /// A creation error not yet taken is returned here.
    pub fn finish(mut self) -> Result<Option<LogSummary>, LogError> {
        self.take_error()?;
        match self.log {
            Some((logger, _)) => logger.finish().map(Some),
            None => Ok(None),
        }
    }
}
