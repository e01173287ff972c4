//! The one parameter struct of DESIGN §2–3: plant (zc, g), sampling (dt), horizon (n)
//! and cost weights (q, r). Defaults are the specification's values.
//!
//! Declared with the workspace's one settings pattern (`poise_settings::settings!`):
//! public fields, a `Default` with the spec values, by-value setters, `validate()`, and
//! `validate_as_update`, which refuses a change to the fields that shape the model's
//! matrices and size the buffers (zc, g, dt, n); the weights q and r are free.

use crate::error::ConfigError;

/// Gravity of DESIGN §2, m/s².
pub const GRAVITY: f64 = 9.81;

poise_settings::settings! {
    /// Model, horizon and cost parameters shared by every formulation.
    #[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
    pub struct Params => ConfigError {
        /// COM height above the ground, m (DESIGN default 1.05).
        [setup] pub zc: f64 = 1.05,
        /// Gravity, m/s² (9.81).
        [setup] pub g: f64 = GRAVITY,
        /// Sampling period T, s (0.01).
        [setup] pub dt: f64 = 0.01,
        /// Prediction horizon N in steps (250 = 2.5 s, the benchmark horizon of DESIGN §5).
        [setup] pub n: usize = 250,
        /// Tracking weight Q (1).
        pub q: f64 = 1.0,
        /// Input weight R (1e-6). Only the ratio R/Q enters H.
        pub r: f64 = 1e-6,
    }
}

impl Params {
    /// Checks every field; call before building anything from the parameters.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (name, value) in [("zc", self.zc), ("g", self.g), ("dt", self.dt), ("q", self.q)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(ConfigError::NotPositive { name, value });
            }
        }
        if !(self.r.is_finite() && self.r >= 0.0) {
            return Err(ConfigError::Negative {
                name: "r",
                value: self.r,
            });
        }
        if self.n == 0 {
            return Err(ConfigError::EmptyHorizon(self.n));
        }
        Ok(())
    }

    /// w = sqrt(g / zc), the LIPM's natural frequency (DESIGN §2).
    pub fn omega(&self) -> f64 {
        (self.g / self.zc).sqrt()
    }

    /// zc / g, the COP's sensitivity to COM acceleration in the cart-table model.
    pub fn zc_over_g(&self) -> f64 {
        self.zc / self.g
    }

    /// The ratio R/Q that regularises H (DESIGN §3).
    pub fn input_weight_ratio(&self) -> f64 {
        self.r / self.q
    }

    /// The most steps a horizon in seconds may have ([`Params::steps_for`]): a
    /// 10 000 s plan at 100 Hz, about 2 GB of stage-wise QP.
    pub const MAX_STEPS: usize = 1_000_000;

    /// Number of steps for a horizon given in seconds, `round(horizon_s / dt)`, at
    /// most [`Params::MAX_STEPS`].
    pub fn steps_for(&self, horizon_s: f64) -> Result<usize, ConfigError> {
        let steps = (horizon_s / self.dt).round();
        if !(steps.is_finite() && steps >= 1.0) {
            return Err(ConfigError::BadHorizon { horizon_s, dt: self.dt });
        }
        if steps > Self::MAX_STEPS as f64 {
            return Err(ConfigError::TooManySteps {
                horizon_s,
                dt: self.dt,
                steps,
                max: Self::MAX_STEPS,
            });
        }
        Ok(steps as usize)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_spec_values_and_valid() {
        let p = Params::default();
        assert_eq!((p.zc, p.g, p.dt, p.n, p.q, p.r), (1.05, 9.81, 0.01, 250, 1.0, 1e-6));
        assert!(p.validate().is_ok());
        assert!((p.omega() - (9.81f64 / 1.05).sqrt()).abs() < 1e-15);
    }

    #[test]
    fn invalid_fields_are_named() {
        let err = Params::default().dt(-0.01).validate().unwrap_err();
        assert_eq!(
            err,
            ConfigError::NotPositive {
                name: "dt",
                value: -0.01
            }
        );
        assert!(Params::default().zc(f64::NAN).validate().is_err());
        assert!(Params::default().r(-1.0).validate().is_err());
        assert_eq!(Params::default().n(0).validate(), Err(ConfigError::EmptyHorizon(0)));
    }

    #[test]
    fn an_update_may_change_the_weights_but_not_the_model_or_the_horizon() {
        let p = Params::default();
        assert_eq!(p.q(2.0).r(1e-4).validate_as_update(&p), Ok(()));
        for (field, update) in [("zc", p.zc(0.9)), ("g", p.g(9.8)), ("dt", p.dt(0.005)), ("n", p.n(300))] {
            assert_eq!(
                update.validate_as_update(&p),
                Err(ConfigError::SetupFieldChanged(poise_settings::SetupFieldChanged {
                    field
                }))
            );
        }
        assert!(p.r(-1.0).validate_as_update(&p).is_err());
        assert_eq!(Params::SETUP_FIELDS, &["zc", "g", "dt", "n"]);
    }

    #[test]
    fn horizon_seconds_round_to_steps() {
        let p = Params::default();
        assert_eq!(p.steps_for(2.5).unwrap(), 250);
        assert_eq!(p.steps_for(5.5).unwrap(), 550);
        assert!(p.steps_for(0.001).is_err());
        assert!(p.steps_for(f64::INFINITY).is_err());
        assert_eq!(p.steps_for(1e4).unwrap(), Params::MAX_STEPS);
        assert!(matches!(p.steps_for(1e7), Err(ConfigError::TooManySteps { .. })));
    }
}
