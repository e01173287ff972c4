//! The whole-body inverse-dynamics QP (DESIGN §7), in `controller`.

mod controller;

pub use controller::*;
