//! # poise
//!
//! Model-predictive balance and walking control for legged robots, built around the
//! LIPM formulation D: a 4-state model [x, xd, xdd, p] with a jerk input in which the
//! centre of pressure p is a state of its own.
//!
//! This crate re-exports the workspace crates under short names and provides the
//! `poise` command-line tool. See DESIGN.md for the specification.

/// Models, discretisation, prediction matrices, QP assembly and the numerical study.
pub use poise_mpc_core as mpc;

/// The walking controller: gait, swing, the per-axis LIPM MPC, the MPC + WBC stack.
pub use poise_humanoid as humanoid;

/// Plants and closed-loop machinery: the exact LIPM plant and the multibody plant.
pub use poise_sim as sim;

/// MCAP logging off the control path, reading logs back, the robot display (DESIGN §8).
pub use poise_log as log;

/// Plant and controller processes over iceoryx2 shared memory (DESIGN §8).
pub use poise_ipc as ipc;

/// README.md's Rust blocks, compiled and run as doctests (its shell and Python blocks
/// are checked by `src/main.rs`'s tests and `crates/py/tests/test_readme.py`).
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
