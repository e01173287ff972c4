//! Condensing: the states eliminated through the dynamics, leaving the inputs U as the
//! only variables (DESIGN §3, HPIPM's `cond/`). Matrices are built once, vectors per tick.

pub(crate) mod ocp;
pub(crate) mod tracking;

pub use ocp::{CondensedOcp, ConstraintSide};
pub use tracking::CondensedQp;
