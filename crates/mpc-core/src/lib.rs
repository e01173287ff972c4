//! # poise-mpc-core
//!
//! Walking MPC on the linear inverted pendulum (LIPM), from the model to the real-time
//! controller, laid out by role as HPIPM separates `ocp_qp/`, `dense_qp/` and `cond/`:
//!
//! * **problem**: the LIPM formulations A–E and their [`Params`] (DESIGN §2), their
//!   discretisation ([`LipmModel`]), the output prediction matrices
//!   ([`PredictionMatrices`], §3) and the stage-wise QP every backend solves ([`OcpQp`]),
//!   with the MPC's instance of it ([`MpcStructure`]: ZMP and COP-rate rows, a
//!   [`ConstraintSet`]).
//! * **condense**: the states eliminated through the dynamics: [`CondensedOcp`] (H, G
//!   and their state sensitivities, built once) and the single-output tracking form
//!   [`CondensedQp`] of the numerical study.
//! * **solvers**: one small trait, [`QpBackend`], and its implementations: the
//!   Riccati interior-point method [`RiccatiIpm`] (allocation-free, O(N) per iteration,
//!   the real-time default), the dual active-set method [`DualActiveSet`] on the
//!   condensed form, and Clarabel on the sparse ([`ClarabelSparse`]) and condensed
//!   ([`ClarabelCondensed`]) forms as the reference. [`BackendKind`] picks one.
//! * **control**: [`Mpc`], built once from an [`MpcConfig`] and stepped every tick
//!   without allocating, and [`TwoAxisMpc`], the two axes of a biped on two threads.
//! * **plan**: footstep plans ([`FootstepPlan`], [`Timeline`]) and the offline
//!   long-horizon planner ([`plan`]).
//! * **analysis**: the study of DESIGN §4 (paper Table II): condition number of H and
//!   closed-loop spectral radius per formulation and horizon ([`analyze`]).
//!
//! Every settings struct follows one pattern ([`poise_settings::settings!`]): defaults
//! are the specification's values, `validate()` runs at setup, and `update_settings`
//! refuses a change to a field that sized buffers (`validate_as_update`).
//!
//! The modules are private; everything public is re-exported here.

mod analysis;
mod condense;
mod control;
mod error;
mod linalg;
mod plan;
mod problem;
mod solvers;

pub use analysis::{
    analyze, condition_number_symmetric, feedback_gain, spectral_radius, study_cell, StudyCell, DEFAULT_HORIZONS,
    INV_EPS,
};
pub use condense::{CondensedOcp, CondensedQp, Condensing, ConstraintSide};
pub use control::{
    AxisError, Command, CommandSource, Measurement, Mpc, MpcConfig, MpcSetupError, Preview, StepError, SteppingCommand,
    SteppingConfig, SteppingMpc, TickProgress, TwoAxisCommands, TwoAxisMpc, TwoAxisSettings, TwoAxisSetupError,
    FAST_PATH_TOL,
};
pub use error::{ConfigError, ModelError};
pub use plan::{
    capture_point_back, capture_point_reference, capture_point_reference_into, plan, FootstepPlan, Plan, PlannerConfig,
    PlannerError, Stance, StepReach, SteppingTimeline, Support, Timeline, MAX_CONDENSED_STEPS,
};
pub use poise_settings::SetupFieldChanged;
pub use problem::{
    euler, max_violation, objective, per_tick_data_ok, validate_setup, zoh, ConstraintSet, Formulation, LipmModel,
    MpcStructure, OcpDims, OcpQp, OcpSetupError, Output, Params, ParseError, PredictionMatrices, SteppingPreview,
    SteppingStructure, SupportOwner, ADAPTED_STEPS, GRAVITY, RATE_ROW, STUDY_ROWS, ZMP_ROW,
};
pub use solvers::{
    BackendKind, BackendSettings, BackendSetupError, ClarabelCondensed, ClarabelSettings, ClarabelSparse, DasSettings,
    DualActiveSet, IpmSettings, QpBackend, QpStatus, RiccatiIpm, SolveInfo, SolvePath, SolveProgress, UnknownBackend,
    WarmStart,
};
