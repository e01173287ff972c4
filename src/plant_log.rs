//! The Foxglove robot log of a multibody run, for `poise sim` and `poise walk`:
//! every `every`-th plant step into an MCAP. The logger needs the plant's model, so
//! it is created at the first recorded step; an error there is kept and reported
//! once the run is over.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::Context as _;
use poise::log::{LogError, RobotLayout, RobotLogger};
use poise::sim::multibody::MultibodyPlant;

pub struct PlantLog {
    path: Option<PathBuf>,
    urdf: &'static str,
    capacity: usize,
    metadata: BTreeMap<String, String>,
    every: usize,
    step: usize,
    log: Option<(RobotLogger, RobotLayout)>,
    error: Option<LogError>,
}

impl PlantLog {
    /// A log to `path` (none: records nothing) of the robot in `urdf`, with room
    /// for `records` records (offline: the writer never drops one).
    pub fn new(
        path: Option<PathBuf>,
        urdf: &'static str,
        every: usize,
        records: usize,
        metadata: BTreeMap<String, String>,
    ) -> anyhow::Result<Self> {
        if every == 0 {
            anyhow::bail!("--log-every must be at least 1");
        }
        Ok(Self {
            path,
            urdf,
            capacity: records.clamp(16, 20_000),
            metadata,
            every,
            step: 0,
            log: None,
            error: None,
        })
    }

    /// Call after every plant step.
    pub fn record(&mut self, plant: &MultibodyPlant) {
        let Some(path) = &self.path else { return };
        if self.log.is_none() && self.error.is_none() {
            let mut config = plant.log_config(self.urdf);
            config.capacity = self.capacity;
            config.metadata.extend(std::mem::take(&mut self.metadata));
            match RobotLogger::create(path, plant.model(), config) {
                Ok(logger) => {
                    let layout = logger.layout().clone();
                    self.log = Some((logger, layout));
                }
                Err(err) => self.error = Some(err),
            }
        }
        if let Some((logger, layout)) = &mut self.log {
            if self.step % self.every == 0 {
                logger.record_with(|s| plant.fill_log_sample(layout, s));
            }
        }
        self.step += 1;
    }

    /// The error of the first step, if the log could not be created.
    pub fn check(&mut self) -> anyhow::Result<()> {
        match self.error.take() {
            Some(err) => Err(anyhow::Error::new(err).context("cannot write the MCAP log")),
            None => Ok(()),
        }
    }

    /// Finishes the file and says what it holds; `dt` is the plant step.
    pub fn finish(mut self, dt: f64) -> anyhow::Result<()> {
        self.check()?;
        let Some((logger, _)) = self.log else { return Ok(()) };
        let summary = logger.finish().context("cannot finish the MCAP log")?;
        println!(
            "wrote {} ({} records at {:.0} Hz, {} dropped, {:.1} MB): open it in Foxglove, 3D panel",
            summary.path.display(),
            summary.written,
            1.0 / (dt * self.every as f64),
            summary.dropped,
            summary.bytes as f64 / 1e6
        );
        Ok(())
    }
}
