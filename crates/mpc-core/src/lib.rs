//! # poise-mpc-core
//!
//! Linear-inverted-pendulum models for walking MPC (DESIGN §2), their discretisation,
//! prediction matrices and condensed QP (§3), and the numerical study of how each
//! formulation behaves as the horizon grows (§4).
//!
//! Everything here is built once from a [`Params`] and then read; the per-tick paths
//! (`CondensedQp::linear_term_into`) write into caller-owned buffers.

pub mod analysis;
pub mod config;
pub mod discretize;
pub mod error;
pub mod model;
pub mod prediction;
pub mod qp;

pub use analysis::{analyze, study_cell, StudyCell, DEFAULT_HORIZONS, INV_EPS};
pub use config::{Params, GRAVITY};
pub use discretize::LipmModel;
pub use error::{ConfigError, ModelError};
pub use model::{Formulation, Output, ParseError, STUDY_ROWS};
pub use prediction::PredictionMatrices;
pub use qp::CondensedQp;
