//! # poise-wbc
//!
//! The whole-body inverse-dynamics QP of DESIGN §7 (paper eqs 22–25):
//! [`WholeBodyController`] in [`id_qp`], its task kernels in [`tasks`], the dense
//! SOCP it reduces to and its backends (our interior-point method, Clarabel) in
//! [`socp`], and the allocation-free dense Cholesky they share in [`dense`]. The
//! rigid-body dynamics it reads (M, h, J, J̇v, the centroidal map) come from
//! `poise-rbd`.

pub mod dense;
pub mod error;
pub mod id_qp;
pub mod socp;
pub mod tasks;

pub use error::WbcError;
pub use id_qp::{
    ContactSet, FootConfig, FootReference, TaskErrors, WbcConfig, WbcOutput, WbcReference, WbcSolver, WbcStatus,
    WbcWeights, WholeBodyController,
};
pub use socp::{ClarabelSocp, DenseIpm, SocpBackend, SocpDims, SocpInfo, SocpProblem, SocpSettings};
