//! # poise-sim (placeholder)
//!
//! Will hold the LIPM plant (DESIGN §5), the multibody plant with contact (§10),
//! terrain, disturbances, scenarios, the closed-loop runner, the disturbance
//! benchmark and MCAP logging. Nothing is implemented yet; the crate exists so the
//! workspace layout of DESIGN §1 is fixed.
