//! # poise-mpc-core
//!
//! Linear-inverted-pendulum models for walking MPC (DESIGN §2), their discretisation,
//! prediction matrices and condensed QP (§3), and the numerical study of how each
//! formulation behaves as the horizon grows (§4).
//!
//! Everything here is built once from a [`Params`] and then read; the per-tick paths
//! (`CondensedQp::linear_term_into`) write into caller-owned buffers.

pub mod analysis;
pub mod backend;
pub mod condensed;
pub mod config;
pub mod controller;
pub mod discretize;
pub mod dual_active_set;
pub mod error;
pub mod footsteps;
pub mod model;
pub mod mpc_qp;
pub mod ocp;
pub mod planner;
pub mod prediction;
pub mod qp;
pub mod two_axis;

pub use analysis::{analyze, study_cell, StudyCell, DEFAULT_HORIZONS, INV_EPS};
pub use backend::{BackendKind, BackendSetupError, QpBackend, QpStatus, SolveInfo, SolveProgress, UnknownBackend};
pub use config::{Params, GRAVITY};
pub use controller::{
    Command, CommandSource, Measurement, Mpc, MpcConfig, MpcSetupError, Preview, StepError, TickProgress,
};
pub use discretize::LipmModel;
pub use dual_active_set::{DasSettings, DualActiveSet, WarmStart};
pub use error::{ConfigError, ModelError};
pub use footsteps::{FootstepPlan, Stance, Support, Timeline};
pub use model::{Formulation, Output, ParseError, STUDY_ROWS};
pub use mpc_qp::ConstraintSet;
pub use ocp::{OcpDims, OcpQp};
pub use planner::{plan, Plan, PlannerConfig, PlannerError};
pub use prediction::PredictionMatrices;
pub use qp::CondensedQp;
pub use two_axis::{AxisError, TwoAxisCommands, TwoAxisMpc, TwoAxisSettings, TwoAxisSetupError};
