//! The plant and controller process loops (DESIGN §8): what `poise plant` and
//! `poise controller` run between opening their endpoint and printing a summary.
//!
//! [`run_plant`] drives the LIPM world of DESIGN §5 against a controller in
//! another process, in lockstep (deterministic: the in-process runner's traces
//! bit for bit) or in real time (1 kHz on the wall clock), and returns its
//! ending, traces, timings and faults as a [`PlantRun`]. [`run_controller`]
//! answers states with the scenario's `LipmController` through [`tick`], which
//! allocates nothing (§9), and returns its counts as a [`ControllerRun`].
//! Progress the operator should see as it happens (a fault, a reconnection, a
//! lost plant) goes to stderr; everything else is in the returned value.

mod controller;
mod plant;
mod plant_modes;
mod tick;

use std::time::Duration;

pub use controller::{run_controller, ControllerRun, ControllerSettings};
pub use plant::{run_plant, Ending, Fault, PlantRun, PlantSummary};
pub use tick::tick;

use crate::IpcError;

/// How the plant paces the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Mode {
    /// Deterministic: each state waits for its answer.
    #[default]
    Lockstep,
    /// One 1 ms plant step per wall-clock slot; a missing answer holds the last command.
    Realtime,
}

impl Mode {
    /// "lockstep" or "realtime", as the CLI and the JSON summary spell it.
    pub fn label(self) -> &'static str {
        match self {
            Mode::Lockstep => "lockstep",
            Mode::Realtime => "realtime",
        }
    }
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.label())
    }
}

/// What the plant does when its controller is lost (dead, gone or never there).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum OnControllerLoss {
    /// Hold the fallback and wait up to the connect timeout for a reconnection
    /// (lockstep: sim time frozen).
    #[default]
    Wait,
    /// End the run with [`Ending::ControllerLost`].
    End,
}

/// How [`run_plant`] runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantSettings {
    pub mode: Mode,
    pub on_loss: OnControllerLoss,
    /// How long to wait for a controller, at the start and after a loss.
    pub connect_timeout: Duration,
    /// Lockstep: an answer later than this from a live controller gets the fallback.
    pub answer_timeout: Duration,
    /// Lockstep: publish tick k no earlier than k T `pace` of wall time after the
    /// start (1: real time; 0: as fast as the controller). Changes no result.
    pub pace: f64,
}

impl Default for PlantSettings {
    fn default() -> Self {
        Self {
            mode: Mode::Lockstep,
            on_loss: OnControllerLoss::Wait,
            connect_timeout: Duration::from_secs(30),
            answer_timeout: Duration::from_secs(1),
            pace: 0.0,
        }
    }
}

/// What can end a process loop with an error (rather than with an [`Ending`]).
#[derive(Debug, thiserror::Error)]
pub enum LoopError {
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The plant's LIPM world could not be built for the scenario.
    #[error(transparent)]
    World(#[from] poise_sim::RunError),
    /// The controller's MPCs could not be built for the scenario.
    #[error(transparent)]
    Controller(#[from] poise_humanoid::LipmError),
}
