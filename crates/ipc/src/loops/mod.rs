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
pub mod humanoid;
mod plant;
mod plant_modes;
mod settings;
mod tick;

pub use controller::{run_controller, ControllerRun};
pub use humanoid::{
    run_humanoid_controller, run_humanoid_plant, HoldSample, HumanoidEnding, HumanoidPlantRun, HumanoidTick,
};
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
    /// The humanoid pair's walk (plant or controller) could not be built.
    #[error(transparent)]
    Walk(#[from] poise_sim::humanoid::WalkError),
    #[error(transparent)]
    Urdf(#[from] poise_rbd::UrdfError),
    /// A state whose sizes do not fit the controller's robot (the robots of the
    /// two processes differ).
    #[error("the plant's robot does not fit the controller's: {0}")]
    Sizes(#[from] crate::messages::Invalid),
    /// The robot has more coordinates than a message carries.
    #[error("the robot has nq = {nq}, nv = {nv}; a message carries at most {max}")]
    RobotTooLarge { nq: usize, nv: usize, max: usize },
}
