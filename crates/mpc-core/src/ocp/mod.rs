//! The stage-wise optimal-control QP and its structure-exploiting solvers.
//!
//! * [`RiccatiIpm`]: interior point with a Riccati Newton step, allocation-free solves.
//! * [`ClarabelSparse`]: the same problem posed sparse for Clarabel (the reference).

mod clarabel_sparse;
mod common;
mod qp;
mod riccati;

pub(crate) use clarabel_sparse::csc_from_triplets;
pub use clarabel_sparse::{ClarabelSettings, ClarabelSparse};
pub use common::{max_violation, objective, per_tick_data_ok, validate_setup, OcpSetupError};
pub use qp::{OcpDims, OcpQp};
pub use riccati::{IpmSettings, RiccatiIpm, SolvePath};
