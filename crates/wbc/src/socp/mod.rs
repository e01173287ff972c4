//! The dense SOCP and its backends (DESIGN §7), in `ipm`.

mod ipm;

pub use ipm::*;
