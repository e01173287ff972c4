//! # poise-humanoid
//!
//! The walking controller of DESIGN §11: what a user embeds in a controller process.
//! It never sees a plant or the terrain; it reads the robot's state and answers joint
//! torques, and it depends on the MPC (`poise-mpc-core`), the whole-body QP
//! (`poise-wbc`) and the rigid-body model (`poise-rbd`) only.
//!
//! - [`estimation`]: the base state from encoders, IMU and foot wrenches
//!   ([`StateEstimator`], DESIGN §13).
//! - [`footsteps`]: a walk's [`StepTiming`] and its per-axis MPC references from a
//!   footstep list ([`axis_plans`]).
//! - [`gait`]: the biped gait schedule ([`GaitPlan`]): contacts, swings, phases.
//! - [`swing`]: swing-foot trajectories.
//! - [`scheme`]: the controller variants (formulation and command rule, [`Scheme`]) and
//!   how their QPs are posed ([`ConstraintMode`], [`QpForm`]).
//! - [`lipm`]: the LIPM controller, one MPC per horizontal axis ([`LipmController`]).
//! - [`posture`]: a joint-space PD posture ([`PdPosture`]).
//! - [`stack`]: gait → MPC (100 Hz) → whole-body QP (1 kHz) → joint torques
//!   ([`HumanoidStack`]).
//! - [`robot`]: what the controller knows of a biped ([`RobotDescription`]).
//! - [`walking`]: the controller a user embeds ([`WalkingController`]): observation
//!   in, joint command out, stand / walk / footstep commands between ticks.

pub mod estimation;
pub mod footsteps;
pub mod gait;
pub mod lipm;
pub mod lipm_stepping;
pub mod posture;
pub mod robot;
pub mod scheme;
pub mod stack;
pub mod swing;
pub mod walking;

pub use estimation::{EstimatorConfig, SensorReading, StateEstimator};
pub use footsteps::{axis_plans, axis_plans_into, empty_plan, StepTiming};
pub use gait::{GaitError, GaitPlan, Phase, Side};
pub use lipm::{AxisCommand, LipmConfig, LipmController, LipmError};
pub use lipm_stepping::{Landing, NextStep, SteppingLipmConfig, SteppingLipmController};
pub use posture::{PdPosture, SafeHold};
pub use robot::{RobotDescription, RobotError};
pub use scheme::{ConstraintMode, QpForm, Scheme};
pub use stack::{sole_centers, CopState, HumanoidStack, RobotState, StackConfig, StackError, StepAdaptation};
pub use swing::{HorizontalReplan, RetargetRefused, SwingSample, SwingTrajectory};
pub use walking::{JointCommand, Observation, ObservationError, WalkingConfig, WalkingController, WalkingError};
