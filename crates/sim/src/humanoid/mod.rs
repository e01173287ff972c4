//! Pieces of the humanoid walking stack of DESIGN §11 that need no robot: the gait
//! schedule (contacts, swings, and the MPC's per-axis references of the same walk) and
//! the swing-foot trajectories.

pub mod gait;
pub mod stack;
pub mod swing;

pub use gait::{GaitError, GaitPlan, Phase, Side};
pub use stack::{sole_centers, CopState, HumanoidStack, RobotState, StackConfig, StackError};
pub use swing::{SwingSample, SwingTrajectory};
