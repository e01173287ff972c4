//! # poise-wbc
//!
//! Rigid-body dynamics for the whole-body controller of DESIGN §7: a URDF becomes
//! an immutable [`Model`]; [`Data::new`] sizes every buffer; the algorithms are
//! free functions over `(&Model, &mut Data, ...)` that allocate nothing
//! (DESIGN §9), following Pinocchio's layout and conventions exactly so results
//! compare one to one with it (the fixtures in `fixtures/`):
//!
//! - q = [base position (3), base quaternion xyzw (4), joints]; v = [base linear,
//!   base angular] in the base frame, then joint rates; spatial vectors are
//!   `[linear; angular]`; gravity (0, 0, -9.81).
//! - [`rnea`], [`nonlinear_effects`], [`generalized_gravity`], [`crba`] (full
//!   symmetric M), [`aba`] and [`aba_with_forces`], [`forward_kinematics`], [`frame_placements`],
//!   [`compute_joint_jacobians`] + [`frame_jacobian`], [`frame_acceleration`]
//!   (the drift J̇v), [`center_of_mass`], [`jacobian_center_of_mass`],
//!   [`centroidal_map`] (the centroidal momentum matrix).
//!
//! The whole-body inverse-dynamics QP (DESIGN §7, paper eqs 22–25) is
//! [`WholeBodyController`] in [`id_qp`], its task kernels in [`tasks`], the dense
//! SOCP it reduces to and its backends (our interior-point method, Clarabel) in
//! [`socp`], and the allocation-free dense Cholesky they share in [`dense`].

pub mod aba;
pub mod com;
pub mod crba;
pub mod data;
pub mod dense;
pub mod error;
pub mod id_qp;
pub mod jacobian;
pub mod joint;
pub mod kinematics;
pub mod model;
pub mod rnea;
pub mod socp;
pub mod spatial;
pub mod tasks;
pub mod urdf;

pub use aba::{aba, aba_with_forces};
pub use com::{center_of_mass, centroidal_angular_momentum, centroidal_map, jacobian_center_of_mass};
pub use crba::crba;
pub use data::Data;
pub use error::{DynamicsError, UrdfError, WbcError};
pub use id_qp::{
    ContactSet, FootConfig, FootReference, TaskErrors, WbcConfig, WbcOutput, WbcReference, WbcSolver, WbcStatus,
    WbcWeights, WholeBodyController,
};
pub use jacobian::{compute_joint_jacobians, frame_jacobian};
pub use joint::{integrate, neutral, random_configuration, JointKind};
pub use kinematics::{
    compute_drift_kinematics, forward_kinematics, forward_kinematics_acc, frame_acceleration, frame_placement,
    frame_placements, frame_velocity,
};
pub use model::{BaseKind, Frame, FrameKind, JointModel, Model, ReferenceFrame};
pub use rnea::{generalized_gravity, nonlinear_effects, rnea};
pub use socp::{ClarabelSocp, DenseIpm, SocpBackend, SocpDims, SocpInfo, SocpProblem, SocpSettings};
pub use spatial::{Force, Inertia, Motion, Se3};
