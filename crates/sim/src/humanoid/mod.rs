//! The humanoid walking stack of DESIGN §11: the gait schedule (contacts, swings,
//! and the MPC's per-axis references of the same walk), the swing-foot
//! trajectories, the controller stack (MPC → WBC), the scenarios, and the closed
//! loop on the multibody plant with its failure rules.

pub mod bench;
pub mod gait;
pub mod scenario;
pub mod stack;
pub mod swing;
pub mod walk;

pub use bench::{bench_humanoid, BenchColumn, BenchMode, HumanoidBenchConfig, HumanoidCell, PushAxis};
pub use gait::{GaitError, GaitPlan, Phase, Side};
pub use scenario::{HumanoidScenario, PelvisPush};
pub use stack::{sole_centers, CopState, HumanoidStack, RobotState, StackConfig, StackError};
pub use swing::{SwingSample, SwingTrajectory};
pub use walk::{
    gait_for, robot_state, run_walk, settled_g1, sole_positions, FallReason, Landing, NoWalkObserver, WalkConfig,
    WalkError, WalkObserver, WalkOutcome, WalkResult, WalkTrace,
};
