//! # poise-rbd
//!
//! Rigid-body dynamics from URDF, following Pinocchio's layout and conventions exactly
//! so that results compare one to one with it (the fixtures in `fixtures/`): a URDF
//! becomes an immutable [`Model`]; [`Data::new`] sizes every buffer; the algorithms
//! are free functions over `(&Model, &mut Data, ...)` that allocate nothing
//! (DESIGN §9).
//!
//! - q = [base position (3), base quaternion xyzw (4), joints]; v = [base linear,
//!   base angular] in the base frame, then joint rates; spatial vectors are
//!   `[linear; angular]`; gravity (0, 0, -9.81).
//! - [`rnea()`], [`nonlinear_effects`], [`generalized_gravity`], [`crba()`] (full
//!   symmetric M), [`aba()`] and [`aba_with_forces`], [`forward_kinematics`],
//!   [`frame_placements`], [`compute_joint_jacobians`] + [`frame_jacobian`],
//!   [`frame_acceleration`] (the drift J̇v), [`center_of_mass`],
//!   [`jacobian_center_of_mass`], [`centroidal_map`] (the centroidal momentum matrix).
//! - [`integrate`], [`neutral`] and [`random_configuration`] hide the quaternion in q.
//! - [`robots`]: the vendored robots with their feet, IMU link and standing posture.
//! - [`mujoco`]: MuJoCo's floating-base layout to Pinocchio's and back ([`from_mujoco`], [`to_mujoco`]).

pub mod aba;
pub mod com;
pub mod crba;
pub mod data;
pub mod error;
pub mod jacobian;
pub mod joint;
pub mod kinematics;
pub mod model;
pub mod mujoco;
pub mod rnea;
pub mod robots;
pub mod spatial;
pub mod urdf;

pub use aba::{aba, aba_with_forces};
pub use com::{
    center_of_mass, center_of_mass_and_velocity, centroidal_angular_momentum, centroidal_map, jacobian_center_of_mass,
};
pub use crba::{crba, effective_joint_inertia};
pub use data::Data;
pub use error::{check_configuration, check_len, check_vec, DynamicsError, UrdfError, UNIT_NORM_TOLERANCE};
pub use jacobian::{compute_joint_jacobians, frame_jacobian};
pub use joint::{integrate, neutral, random_configuration, JointKind};
pub use kinematics::{
    compute_drift_kinematics, forward_kinematics, forward_kinematics_acc, frame_acceleration, frame_placement,
    frame_placements, frame_velocity,
};
pub use model::{BaseKind, Frame, FrameKind, JointModel, Model, ReferenceFrame};
pub use mujoco::{from_mujoco, to_mujoco, LayoutError};
pub use rnea::{generalized_gravity, nonlinear_effects, rnea};
pub use robots::{Foot, Robot, UnknownRobot};
pub use spatial::{Force, Inertia, Motion, Se3};
