//! # poise-sim
//!
//! Plants and closed-loop machinery (DESIGN §5): the exact LIPM plant, walking
//! scenarios, pushes, the closed-loop runner and the disturbance-rejection
//! benchmark. Still to come (later issues): the multibody plant of §10.

pub mod benchmark;
pub mod disturbance;
pub mod humanoid;
pub mod lipm_controller;
pub mod lipm_plant;
pub mod lipm_world;
pub mod log;
pub mod runner;
pub mod scenario;
pub mod scheme;

pub use disturbance::Disturbance;
pub use lipm_controller::{AxisCommand, LipmController};
pub use lipm_plant::LipmPlant;
pub use lipm_world::LipmWorld;
pub use runner::{run, FailReason, Failure, NoObserver, Outcome, RunConfig, RunError, RunResult, TickObserver};
pub use scenario::{Scenario, StepTiming};
pub use scheme::{ConstraintMode, QpForm, Scheme};
