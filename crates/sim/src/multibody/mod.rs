//! The multibody plant of DESIGN §10: the full-body simulator the whole-body
//! controller is tested on (the paper used Gazebo).
//!
//! - [`MultibodyPlant`] ([`plant`]): floating-base dynamics by `poise_wbc`'s ABA with
//!   the contact forces as external forces, semi-implicit Euler, torque saturation,
//!   joint-limit springs, pushes; allocation-free steps.
//! - [`contact`]: the compliant normal / stiction-with-sliding-anchor law and the
//!   contact points of the vendored robots.
//! - [`terrain`]: planes with height, pitch and roll; presets flat, pitch5, roll10.
//! - [`sensors`]: encoder, IMU and foot force/torque readings with seeded noise.
//! - [`robots`]: the vendored robots, their contact points and a PD standing posture.

pub mod contact;
pub mod error;
mod logging;
pub mod plant;
pub mod robots;
pub mod sensors;
pub mod terrain;

pub use contact::{ContactForce, ContactGeometry, ContactParams, FootPoints};
pub use error::PlantError;
pub use plant::{Foot, MultibodyPlant, PlantConfig, Push, MAX_PUSHES};
pub use robots::{PdPosture, Robot};
pub use sensors::{Measurement, SensorNoise, Sensors};
pub use terrain::{Plane, Terrain, TerrainPoint};
