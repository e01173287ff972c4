//! The humanoid closed loop of DESIGN §11: the walking controller
//! (`poise_humanoid::HumanoidStack`) on the multibody plant, its scenarios
//! (terrain, push), its failure rules, and the largest-push benchmark.

pub mod bench;
pub mod scenario;
pub mod walk;

pub use bench::{bench_humanoid, BenchColumn, BenchMode, HumanoidBenchConfig, HumanoidCell, PushAxis};
pub use scenario::{HumanoidScenario, PelvisPush};
pub use walk::{
    gait_for, robot_state, run_walk, settled_g1, sole_positions, FallReason, Landing, NoWalkObserver, WalkConfig,
    WalkError, WalkObserver, WalkOutcome, WalkResult, WalkTrace,
};
