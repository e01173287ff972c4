//! The Foxglove robot log of a multibody run for `poise sim` and `poise walk`: the
//! `--log FILE` and `--log-every N` flags onto `poise_sim::multibody::PlantLog`, its
//! errors under the CLI's words, and the line that says what the file holds.

use std::collections::BTreeMap;
use std::num::NonZeroUsize;
use std::path::PathBuf;

use anyhow::Context as _;
use poise::log::{EstimateSample, RobotLogFormat};
use poise::sim::multibody::MultibodyPlant;

/// The log the flags asked for (none: records nothing).
pub struct PlantLog(Option<poise::sim::multibody::PlantLog>);

impl PlantLog {
    /// A log to `path` of the robot in `urdf`, every `every`-th plant step, with room
    /// for `records` records.
    pub fn new(
        path: Option<PathBuf>,
        urdf: &'static str,
        every: usize,
        records: usize,
        metadata: BTreeMap<String, String>,
        format: &str,
    ) -> anyhow::Result<Self> {
        let every = NonZeroUsize::new(every).context("--log-every must be at least 1")?;
        let format: RobotLogFormat = format.parse()?;
        Ok(Self(path.map(|path| {
            poise::sim::multibody::PlantLog::new(path, urdf, every, records, metadata).with_format(format)
        })))
    }

    /// Call after every plant step, with the state estimator's view of it when
    /// the controller reads its sensors.
    pub fn record(&mut self, plant: &MultibodyPlant, estimate: Option<EstimateSample>) {
        if let Some(log) = &mut self.0 {
            log.record_with_estimate(plant, estimate);
        }
    }

    /// The error of the first step, if the log could not be created.
    pub fn check(&mut self) -> anyhow::Result<()> {
        match &mut self.0 {
            Some(log) => log.take_error().context("cannot write the MCAP log"),
            None => Ok(()),
        }
    }

    /// Finishes the file and says what it holds; `dt` is the plant step. With
    /// `strict`, a record lost is an error (after the file is complete).
    pub fn finish(mut self, dt: f64, strict: bool) -> anyhow::Result<()> {
        self.check()?;
        let Some(log) = self.0 else { return Ok(()) };
        let every = log.every();
        let Some(summary) = log.finish().context("cannot finish the MCAP log")? else {
            return Ok(());
        };
        println!(
            "wrote {} ({} records at {:.0} Hz, {} dropped, {:.1} MB): open it in Foxglove (3D panel), or ros2 bag play it if written with --log-format ros2",
            summary.path.display(),
            summary.written,
            1.0 / (dt * every as f64),
            summary.dropped,
            summary.bytes as f64 / 1e6
        );
        check_strict(strict, summary.dropped)
    }
}

/// `--log-strict`: a log that lost records is a failure.
pub fn check_strict(strict: bool, dropped: u64) -> anyhow::Result<()> {
    if strict && dropped > 0 {
        anyhow::bail!("the log lost {dropped} record(s) (--log-strict)");
    }
    Ok(())
}
