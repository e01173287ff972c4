//! The humanoid closed loop of DESIGN §11: the walking controller
//! (`poise_humanoid::WalkingController`) on the multibody plant, its scenarios
//! (terrain, push), its failure rules, and the largest-push benchmark.

pub mod bench;
pub mod scenario;
pub mod walk;

pub use bench::{bench_humanoid, BenchColumn, BenchMode, HumanoidBenchConfig, HumanoidCell, PushAxis};
pub use scenario::{HumanoidScenario, PelvisPush};
pub use walk::{
    estimate_sample, pelvis_height, run_walk, settled, settled_g1, start_walk, walking_controller,
    walking_controller_at, FallReason, Landing, NoWalkObserver, PlantReadout, StateSource, WalkConfig, WalkError,
    WalkObserver, WalkOutcome, WalkResult, WalkRules, WalkStart, WalkTrace,
};
