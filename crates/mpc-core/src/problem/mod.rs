//! The problem: LIPM formulations and their parameters (DESIGN §2), discretisation,
//! the output prediction matrices (§3), and the stage-wise QP every backend solves
//! ([`OcpQp`]) with the MPC's instance of it ([`mpc_qp::MpcStructure`]).

pub(crate) mod checks;
pub(crate) mod discretize;
pub(crate) mod model;
pub(crate) mod mpc_qp;
pub(crate) mod ocp_qp;
pub(crate) mod params;
pub(crate) mod prediction;
pub(crate) mod stepping_qp;

pub use checks::{max_violation, objective, per_tick_data_ok, validate_setup, OcpSetupError};
pub use discretize::{euler, zoh, LipmModel};
pub use model::{Formulation, Output, ParseError, STUDY_ROWS};
pub use mpc_qp::{ConstraintSet, MpcStructure, RATE_ROW, ZMP_ROW};
pub use ocp_qp::{OcpDims, OcpQp};
pub use params::{Params, GRAVITY};
pub use prediction::PredictionMatrices;
pub use stepping_qp::{SteppingPreview, SteppingStructure, SupportOwner, ADAPTED_STEPS};
