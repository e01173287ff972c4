//! # poise-sim
//!
//! The plants the controllers are tested on, and the experiments run on them:
//!
//! - the exact LIPM plant of DESIGN §5 ([`LipmPlant`], [`LipmWorld`]), walking
//!   [`scenario`]s, pushes ([`Disturbance`]), the closed-loop [`runner`] with its
//!   failure rules and the disturbance-rejection [`benchmark`] (paper Table III);
//! - the multibody plant of §10 ([`multibody`]: contact, terrain, sensors);
//! - the humanoid closed loop of §11 ([`humanoid`]): `poise_humanoid`'s walking
//!   controller on the multibody plant, its scenarios and the push benchmark;
//! - [`log_observer`]: a run's ticks as `poise_log` samples;
//! - [`sweep`]: parameter studies over either closed loop (DESIGN §15).
//!
//! The controllers themselves live in `poise-mpc-core`, `poise-wbc` and
//! `poise-humanoid`; this crate only drives them. [`Scheme`], [`ConstraintMode`] and
//! [`QpForm`] are re-exported from `poise-humanoid` because the benchmarks are
//! parameterised by them.

pub mod benchmark;
pub mod disturbance;
pub mod humanoid;
pub mod lipm_fallback;
pub mod lipm_plant;
pub mod lipm_world;
pub mod log_observer;
pub mod multibody;
pub mod runner;
pub mod scenario;
pub mod sweep;

pub use disturbance::Disturbance;
pub use lipm_fallback::{CopPlan, FallbackPhase, LossFallback};
pub use lipm_plant::LipmPlant;
pub use lipm_world::LipmWorld;
pub use log_observer::{fill_sample, run_logger_config, LogObserver};
pub use multibody::{ContactGeometry, MultibodyPlant, PlantConfig, PlantError, Terrain};
pub use poise_humanoid::{ConstraintMode, QpForm, Scheme};
pub use runner::{
    run, run_stepping, AxisLanding, FailReason, Failure, LoopController, NoObserver, Outcome, RunConfig, RunError,
    RunResult, TickObserver,
};
pub use scenario::Scenario;
