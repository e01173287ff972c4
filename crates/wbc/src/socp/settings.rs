//! Settings shared by the SOCP backends, declared once through
//! `poise_settings::settings!`.

use crate::error::{positive, WbcError};

poise_settings::settings! {
    /// Settings shared by the backends: defaults per field, one by-value setter
    /// each, checked by [`SocpSettings::validate`] when a backend is built. A
    /// backend keeps the settings it was built with.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct SocpSettings => WbcError {
        /// Iteration limit.
        pub max_iter: u32 = 100,
        /// Relative primal/dual feasibility and gap tolerance.
        pub tolerance: f64 = 1e-10,
        /// Iterative-refinement steps per reduced KKT solve of
        /// [`crate::socp::DenseIpm`] (default 0: with ds taken from the primal
        /// linearisation the Newton direction is accurate enough without it, and
        /// each step costs a product with H and another reduced solve). Clarabel
        /// ignores it.
        pub refinement_steps: u32 = 0,
    }
}

impl SocpSettings {
    /// `max_iter` ≥ 1 and `tolerance` finite and > 0.
    pub fn validate(&self) -> Result<(), WbcError> {
        if self.max_iter == 0 {
            return Err(WbcError::BadSetting {
                name: "max_iter",
                value: 0.0,
                reason: "must be >= 1",
            });
        }
        positive("tolerance", self.tolerance)
    }
}
