//! # poise-log
//!
//! MCAP logging of closed-loop runs (DESIGN §8), kept off the control path (§9).
//!
//! The control loop fills a [`LogSample`] per MPC tick and hands it to a [`LogSink`].
//! [`McapLogger`] is the sink that writes: a pool of samples, all allocated by
//! [`McapLogger::create`], circulates between the control thread and a writer thread
//! over two lock-free SPSC rings (one carries filled samples to the writer, the other
//! returns empty ones). Recording never blocks, locks or allocates: when no empty
//! sample is free the tick is dropped and counted. The writer thread serialises each
//! sample to JSON, one MCAP channel per signal group (`/state`, `/reference`,
//! `/command`, `/solver`, `/disturbance`), each with a JSON schema so Foxglove plots
//! it as it is, and finishes a chunk and hands it to the OS at least every
//! `flush_interval`, so a killed process leaves a file readable up to its last chunk.
//! [`read_log`] reads such files back into columns, finalised or not.
//! [`NoLog`] is the sink that keeps nothing, so runners can be generic over logging.
//!
//! [`RobotLogger`] writes a multibody robot for Foxglove's 3D panel the same way: a
//! [`RobotLayout`] read from the rigid-body model once, then per-step samples of the
//! link poses, contacts and feet ([`display_urdf`] draws the robot from its URDF).
//! Turning a simulator's state or a runner's ticks into samples is the caller's
//! business (`poise-sim` does it for its plants and runners).
//!
//! ```no_run
//! use poise_log::{install_interrupt_flag, read_log, LogSink, LoggerConfig, McapLogger};
//! use std::sync::atomic::Ordering;
//!
//! # fn main() -> Result<(), poise_log::LogError> {
//! let stop = install_interrupt_flag()?; // Ctrl-C ends the run cleanly
//! let mut log = McapLogger::create("run.mcap", LoggerConfig::new(250))?; // allocates
//! for k in 0..1000 {
//!     if stop.load(Ordering::Relaxed) {
//!         break;
//!     }
//!     // ... one MPC tick ...
//!     log.record_with(|s| {
//!         s.t = k as f64 * 0.01; // never blocks, never allocates
//!         s.axes[0].x = 0.0;
//!         s.axes[0].predicted_cop.fill(0.0);
//!     });
//! }
//! let summary = log.finish()?; // summary section, index, footer
//! let data = read_log(&summary.path)?;
//! assert_eq!(data.channel("/state").map(|c| c.rows), Some(summary.written as usize));
//! # Ok(())
//! # }
//! ```

mod estimate;
mod interrupt;
mod pool;
pub use pool::WhenFull;
mod reader;
mod robot;
mod robot_display;
mod ros2;
mod sample;
mod schema;
mod writer;

pub use estimate::{EstimateSample, StateSummary};
pub use interrupt::install_interrupt_flag;
pub use reader::{read_log, ChannelData, Column, LogData, Skipped};
pub use robot::{ContactSample, FootSample, RobotLayout, RobotLogConfig, RobotLogFormat, RobotLogger, RobotSample};
pub use robot_display::{display_urdf, LinkEdge, LinkTree};
pub use sample::{AxisSample, LogSample, MAX_AXES};
pub use schema::{Group, GROUPS};
pub use writer::{LogCompression, LogSummary, LoggerConfig, McapLogger};

/// What can go wrong creating, writing or reading a log.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// The logger configuration is unusable.
    #[error("invalid logger configuration: {0}")]
    Config(String),
    /// Creating, writing or reading the file failed.
    #[error("log file I/O: {0}")]
    Io(#[from] std::io::Error),
    /// The MCAP library refused a record.
    #[error("MCAP: {0}")]
    Mcap(#[from] mcap::McapError),
    /// A message could not be encoded or decoded as JSON.
    #[error("JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// The file is not an MCAP file, or a message is not what poise writes.
    #[error("not a poise log: {0}")]
    Format(String),
    /// The Ctrl-C handler could not be installed.
    #[error("cannot install the interrupt handler: {0}")]
    Interrupt(String),
    /// The writer thread panicked; the file is left as the OS has it.
    #[error("the log writer thread panicked")]
    WriterPanicked,
    /// An update changed a field fixed when the logger was created
    /// (`validate_as_update`).
    #[error(transparent)]
    SetupFieldChanged(#[from] poise_settings::SetupFieldChanged),
}

/// Where a runner puts one [`LogSample`] per tick. Implementations never block.
pub trait LogSink {
    /// Whether samples are kept at all; a runner may skip filling work when not.
    fn enabled(&self) -> bool {
        true
    }

    /// Fills a sample in place and queues it. Returns false when the sample was not
    /// kept (no free slot, or a sink that keeps nothing); `fill` is then not called.
    ///
    /// The sample passed to `fill` is recycled and still holds an older tick's values:
    /// write every field that matters, and write `predicted_cop` in place (it has
    /// length N) so that the call does not allocate.
    fn record_with<F: FnOnce(&mut LogSample)>(&mut self, fill: F) -> bool;

    /// Copies `sample` into a free slot and queues it (see [`LogSink::record_with`]).
    fn record(&mut self, sample: &LogSample) -> bool {
        self.record_with(|slot| slot.copy_from(sample))
    }
}

/// The sink that keeps nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoLog;

impl LogSink for NoLog {
    fn enabled(&self) -> bool {
        false
    }

    fn record_with<F: FnOnce(&mut LogSample)>(&mut self, _fill: F) -> bool {
        false
    }
}
