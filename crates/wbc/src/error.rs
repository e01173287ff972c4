//! The whole-body controller's typed error (DESIGN §9: bad input returns a typed
//! error, never a panic); rigid-body errors arrive as [`DynamicsError`].

use poise_rbd::DynamicsError;
use thiserror::Error;

/// Why the whole-body controller could not be built or could not run a tick
/// (DESIGN §7, §9). After a per-tick error the controller stays usable.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum WbcError {
    #[error("setting `{name}` = {value}: {reason}")]
    BadSetting {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
    #[error("frame `{0}` does not exist in the model")]
    UnknownFrame(String),
    #[error("the whole-body QP needs a floating-base model")]
    NotFloating,
    #[error("QP solver setup failed: {0}")]
    Solver(String),
    #[error("the QP solver refused a data update (structure changed)")]
    Update,
    #[error("the reference contains a non-finite value")]
    NonFiniteReference,
    #[error("unknown whole-body QP solver `{0}` (ipm, clarabel)")]
    UnknownSolver(String),
    #[error("the mass matrix is not positive definite (pivot {0})")]
    MassMatrix(usize),
    /// [`crate::WholeBodyController::update_config`] was given a change to a
    /// field the QPs were built with.
    #[error(transparent)]
    SetupFieldChanged(#[from] poise_settings::SetupFieldChanged),
    #[error(transparent)]
    Dynamics(#[from] DynamicsError),
}

/// `value` finite and ≥ 0, else [`WbcError::BadSetting`] naming it.
pub(crate) fn nonnegative(name: &'static str, value: f64) -> Result<(), WbcError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(WbcError::BadSetting {
            name,
            value,
            reason: "must be finite and >= 0",
        })
    }
}

/// `value` finite and > 0, else [`WbcError::BadSetting`] naming it.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<(), WbcError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(WbcError::BadSetting {
            name,
            value,
            reason: "must be finite and > 0",
        })
    }
}
