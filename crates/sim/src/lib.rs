//! # poise-sim
//!
//! Plants and closed-loop machinery (DESIGN §5): the exact LIPM plant, walking
//! scenarios, pushes, the closed-loop runner and the disturbance-rejection
//! benchmark; and the multibody plant of §10 ([`multibody`]).

pub mod benchmark;
pub mod disturbance;
pub mod humanoid;
pub mod lipm_plant;
pub mod lipm_world;
pub mod log_observer;
pub mod multibody;
pub mod runner;
pub mod scenario;

pub use disturbance::Disturbance;
pub use lipm_plant::LipmPlant;
pub use lipm_world::LipmWorld;
pub use log_observer::{fill_sample, run_logger_config, LogObserver};
pub use multibody::{ContactGeometry, MultibodyPlant, PlantConfig, PlantError, Terrain};
pub use poise_humanoid::{ConstraintMode, QpForm, Scheme};
pub use runner::{run, FailReason, Failure, NoObserver, Outcome, RunConfig, RunError, RunResult, TickObserver};
pub use scenario::Scenario;
