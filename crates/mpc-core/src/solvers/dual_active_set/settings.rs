//! Settings of the dual active-set backend, declared with `poise_settings::settings!`
//! and validated at construction; `pd_tol` judges H at setup and is fixed after.

use crate::problem::OcpSetupError;

/// Which previous active set seeds a solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WarmStart {
    /// Every solve starts from the unconstrained optimum with nothing active.
    Off,
    /// The previous optimal active set moved one stage earlier (stage k of the last tick
    /// is stage k − 1 of this one, the receding horizon of DESIGN §3); stage 0 is dropped
    /// and terminal rows stay (and seed stage N − 1 when they are the same row).
    Shifted,
    /// The previous optimal active set as it was. The default: in closed loop the active
    /// rows are mostly those of a push recovery, anchored at the current tick rather than
    /// at absolute time (D and E keep a measured push in the prediction, DESIGN §5), and
    /// on walk-10s with pushes (tests/controller.rs) this needs ~4–5× fewer iterations
    /// than `Shifted` and ~20× fewer than a cold start.
    Unshifted,
}

poise_settings::settings! {
    /// Settings of [`super::DualActiveSet`].
    #[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
    pub struct DasSettings => OcpSetupError {
        /// Iterations (one constraint added, dropped or saturated each) before stopping with
        /// `MaxIterations` (default 10,000). Hard LIPM ticks at N = 250 take tens to a few
        /// hundred; a soft QP whose every COP row is violated (a fresh controller with the
        /// COM at 1–2 m/s) takes 4,000–5,200, each violated side entering and then saturating.
        pub max_iter: u32 = 10_000,
        /// A side counts as violated when G U − b exceeds this, in the rows' units (m for
        /// the COP, m/s for the rate; default 1e-9, the controller's fast-path tolerance).
        pub primal_tol: f64 = 1e-9,
        /// An entering normal whose part orthogonal to the active span (in the transformed
        /// space) is below this fraction of its norm is treated as dependent: the step is
        /// then purely dual, and if no multiplier limits it the problem is infeasible
        /// (Goldfarb–Idnani's test; default 1e-10).
        pub dependency_tol: f64 = 1e-10,
        /// H is refused as not numerically positive definite when its Cholesky factor has
        /// a pivot L_ii² below this fraction of max H_ii (a cheap bound on cond(H); default
        /// 1e-14). Formulations A and B at long horizons fail it (DESIGN §4).
        [setup] pub pd_tol: f64 = 1e-14,
        /// Seed each solve with the previous optimal active set (default `Unshifted`).
        pub warm_start: WarmStart = WarmStart::Unshifted,
    }
}

impl DasSettings {
    /// Checks every field (setup only).
    pub fn validate(&self) -> Result<(), OcpSetupError> {
        if self.max_iter == 0 {
            return Err(OcpSetupError::BadSetting {
                name: "max_iter",
                value: 0.0,
                reason: "must be at least 1",
            });
        }
        for (name, value) in [
            ("primal_tol", self.primal_tol),
            ("dependency_tol", self.dependency_tol),
            ("pd_tol", self.pd_tol),
        ] {
            if !(value.is_finite() && value > 0.0 && value < 1.0) {
                return Err(OcpSetupError::BadSetting {
                    name,
                    value,
                    reason: "must be in (0, 1)",
                });
            }
        }
        Ok(())
    }
}
