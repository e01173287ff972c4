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
mod settings;
mod tick;

pub use controller::{run_controller, ControllerRun};
pub use plant::{run_plant, Ending, Fault, PlantRun, PlantSummary};
pub use settings::{ControllerSettings, Mode, OnControllerLoss, PlantSettings, SettingsError};
pub use tick::tick;

use crate::IpcError;

/// What can end a process loop with an error (rather than with an [`Ending`]).
#[derive(Debug, thiserror::Error)]
pub enum LoopError {
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The loop's settings were refused.
    #[error(transparent)]
    Settings(#[from] SettingsError),
    /// The plant's LIPM world could not be built for the scenario.
    #[error(transparent)]
    World(#[from] poise_sim::RunError),
    /// The controller's MPCs could not be built for the scenario.
    #[error(transparent)]
    Controller(#[from] poise_humanoid::LipmError),
}
