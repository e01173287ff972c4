//! # poise-sim
//!
//! Plants and closed-loop machinery. So far: the exact LIPM plant of DESIGN §5.
//! Still to come (later issues): scenarios, disturbances, the closed-loop runner,
//! the disturbance benchmark, MCAP logging and the multibody plant of §10.

pub mod lipm_plant;
pub mod log;

pub use lipm_plant::LipmPlant;
