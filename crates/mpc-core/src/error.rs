//! Typed errors of the model stage. One enum per stage (Clarabel's pattern),
//! so callers can match on what went wrong instead of parsing strings.

use crate::problem::model::{Formulation, Output};

/// A parameter set that cannot describe a physical LIPM or a usable horizon.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// A parameter that must be finite and strictly positive is not.
    #[error("parameter `{name}` must be finite and > 0, got {value}")]
    NotPositive { name: &'static str, value: f64 },
    /// A weight that must be finite and non-negative is not.
    #[error("parameter `{name}` must be finite and >= 0, got {value}")]
    Negative { name: &'static str, value: f64 },
    /// The horizon must hold at least one step.
    #[error("horizon length n must be >= 1, got {0}")]
    EmptyHorizon(usize),
    /// A horizon in seconds that does not give a whole, positive number of steps.
    #[error("horizon {horizon_s} s is not a positive multiple of dt = {dt} s")]
    BadHorizon { horizon_s: f64, dt: f64 },
    /// A horizon in seconds of more steps than anything built from it may hold
    /// ([`crate::Params::MAX_STEPS`]).
    #[error("horizon {horizon_s} s is {steps:.0} steps of dt = {dt} s, more than the {max} a horizon may have")]
    TooManySteps {
        horizon_s: f64,
        dt: f64,
        steps: f64,
        max: usize,
    },
    /// A stance whose reference lies outside its support, or non-finite.
    #[error("`{name}` must be finite with pmin <= pref <= pmax")]
    BadStance { name: &'static str },
    /// An update changed a parameter fixed at construction (`Params::validate_as_update`).
    #[error(transparent)]
    SetupFieldChanged(#[from] poise_settings::SetupFieldChanged),
}

/// A request the chosen model cannot answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A and B take the COP as their input, so it is no linear function of the state.
    #[error("formulation {formulation} has no {output} output (its COP is the input, not a state)")]
    OutputUnavailable { formulation: Formulation, output: Output },
    /// A vector argument has the wrong length.
    #[error("`{name}` has length {got}, expected {expected}")]
    WrongLength {
        name: &'static str,
        expected: usize,
        got: usize,
    },
    /// The discretisation produced non-finite matrices (absurd dt or zc).
    #[error("discretisation of {0} produced non-finite entries")]
    NonFinite(Formulation),
}
