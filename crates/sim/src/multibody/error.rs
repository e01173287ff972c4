//! Typed errors of the multibody plant (DESIGN §9: bad input returns a typed error
//! and leaves the plant usable; no panics on the step path).

use poise_rbd::DynamicsError;
use thiserror::Error;

/// Why the plant refused a construction argument or a step.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum PlantError {
    /// The torque vector does not have one entry per actuated dof.
    #[error("torque vector has length {got}, expected {expected} (one per actuated dof)")]
    TorqueSize { expected: usize, got: usize },
    /// A torque is NaN or infinite.
    #[error("torque {index} is not finite")]
    NonFiniteTorque { index: usize },
    /// The time step must be finite and positive.
    #[error("time step {0} s must be finite and positive")]
    BadTimeStep(f64),
    /// A terrain plane's normal has zero length (or is not finite).
    #[error("terrain plane normal has zero length or is not finite")]
    ZeroNormal,
    /// A terrain plane is vertical, overhanging or not finite.
    #[error("terrain plane: {0}")]
    BadPlane(&'static str),
    /// The terrain has no plane.
    #[error("terrain needs at least one plane")]
    EmptyTerrain,
    /// No link (body frame) of this name in the model.
    #[error("link `{0}` does not exist in the model")]
    UnknownLink(String),
    /// A setting is out of range.
    #[error("setting `{name}` = {value}: {reason}")]
    BadSetting {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
    /// All preallocated push slots are in use.
    #[error("at most {0} pushes can be scheduled")]
    TooManyPushes(usize),
    /// A state vector has the wrong size or a non-finite value.
    #[error("state: {0}")]
    BadState(DynamicsError),
    /// The step produced a non-finite state (e.g. a force blew up); the state was
    /// not advanced.
    #[error("the step produced a non-finite state; state kept at t = {t} s")]
    Diverged { t: f64 },
    /// New settings changed a field fixed when the plant was built
    /// (`PlantConfig::validate_as_update`).
    #[error(transparent)]
    SetupFieldChanged(#[from] poise_settings::SetupFieldChanged),
    /// The rigid-body algorithms refused (e.g. a singular articulated inertia).
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
}
