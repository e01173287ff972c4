//! Settings of the two Clarabel backends ([`super::ClarabelSparse`],
//! [`super::ClarabelCondensed`]), their translation into Clarabel's own settings and
//! Clarabel's status in ours.

use clarabel::solver::{DefaultSettings, DefaultSettingsBuilder, SolverStatus};

use crate::problem::OcpSetupError;
use crate::solvers::backend::QpStatus;

poise_settings::settings! {
    /// Tuned Clarabel settings for [`super::ClarabelSparse`] and [`super::ClarabelCondensed`]. Presolve, zero dropping, chordal
    /// decomposition and printing are always off (data updates need a fixed structure).
    #[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
    pub struct ClarabelSettings => OcpSetupError {
        /// Iteration limit (default 200, Clarabel's own default).
        pub max_iter: u32 = 200,
        /// Absolute duality gap (default 1e-14).
        ///
        /// The gap and feasibility defaults are far below Clarabel's 1e-8 because the LIPM
        /// QP is very flat in the inputs (R/Q = 1e-6, so a gap of 1e-10 leaves ~1e-4 relative
        /// error in u) and often degenerate (weakly active constraints at the ends of active
        /// arcs). Against the exact active-set solution on ~270 random LIPM instances
        /// (N = 20, 100, 250): at 1e-10 Clarabel's inputs are off by up to ~1e-5 relative, at
        /// 1e-13 by up to ~1e-6, at 1e-14 by ≤ 1.2e-7 on all but one (1.1e-6), for 2–4 more
        /// iterations than at 1e-8. At 1e-15 it often stops at `AlmostSolved`. Turning
        /// equilibration off or lowering the static regularisation makes it worse.
        pub tol_gap_abs: f64 = 1e-14,
        /// Relative duality gap (default 1e-14).
        pub tol_gap_rel: f64 = 1e-14,
        /// Relative primal and dual feasibility (default 1e-14).
        pub tol_feas: f64 = 1e-14,
        /// Absolute infeasibility certificate tolerance (default 1e-8, Clarabel's default).
        pub tol_infeas_abs: f64 = 1e-8,
        /// Relative infeasibility certificate tolerance (default 1e-8).
        pub tol_infeas_rel: f64 = 1e-8,
        /// κ/τ ratio tolerance (default 1e-7).
        pub tol_ktratio: f64 = 1e-7,
        /// Ruiz equilibration (default on).
        pub equilibrate_enable: bool = true,
        /// Whether Clarabel's `AlmostSolved` (its reduced tolerances, here 1e-8) counts as
        /// `Solved` (default true). When false it is reported as `MaxIterations`.
        pub accept_almost_solved: bool = true,
        /// Reduced tolerances used for `AlmostSolved` (default 1e-8 for gaps and feasibility).
        pub reduced_tol: f64 = 1e-8,
        /// Static regularisation added to the KKT diagonal (Clarabel's default 1e-8).
        pub static_regularization_constant: f64 = 1e-8,
    }
}

impl ClarabelSettings {
    /// Sets both gaps and the feasibility tolerance.
    pub fn tolerance(mut self, v: f64) -> Self {
        self.tol_gap_abs = v;
        self.tol_gap_rel = v;
        self.tol_feas = v;
        self
    }
    pub fn tol_infeas(mut self, abs: f64, rel: f64) -> Self {
        self.tol_infeas_abs = abs;
        self.tol_infeas_rel = rel;
        self
    }

    /// Checks ranges: tolerances finite and > 0, `reduced_tol` ≥ the gap and feasibility
    /// tolerances, `max_iter` ≥ 1.
    pub fn validate(&self) -> Result<(), OcpSetupError> {
        OcpSetupError::check_positive(&[
            ("tol_gap_abs", self.tol_gap_abs),
            ("tol_gap_rel", self.tol_gap_rel),
            ("tol_feas", self.tol_feas),
            ("tol_infeas_abs", self.tol_infeas_abs),
            ("tol_infeas_rel", self.tol_infeas_rel),
            ("tol_ktratio", self.tol_ktratio),
            ("reduced_tol", self.reduced_tol),
            ("static_regularization_constant", self.static_regularization_constant),
        ])?;
        if self.reduced_tol < self.tol_gap_abs.max(self.tol_gap_rel).max(self.tol_feas) {
            return Err(OcpSetupError::BadSetting {
                name: "reduced_tol",
                value: self.reduced_tol,
                reason: "must not be tighter than the full tolerances",
            });
        }
        OcpSetupError::check_max_iter(self.max_iter)
    }

    /// Clarabel's status in our terms; `AlmostSolved` counts as solved only when
    /// `accept_almost_solved` is set. Shared by both Clarabel backends.
    pub(crate) fn status_of(&self, s: SolverStatus) -> QpStatus {
        match s {
            SolverStatus::Solved => QpStatus::Solved,
            SolverStatus::AlmostSolved if self.accept_almost_solved => QpStatus::Solved,
            SolverStatus::AlmostSolved | SolverStatus::MaxIterations | SolverStatus::MaxTime => QpStatus::MaxIterations,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => QpStatus::PrimalInfeasible,
            SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => QpStatus::DualInfeasible,
            SolverStatus::NumericalError | SolverStatus::InsufficientProgress | SolverStatus::CallbackTerminated => {
                QpStatus::NumericalError
            }
            SolverStatus::Unsolved => QpStatus::NotSolved,
        }
    }

    pub(crate) fn to_clarabel(self) -> Result<DefaultSettings<f64>, OcpSetupError> {
        DefaultSettingsBuilder::default()
            .max_iter(self.max_iter)
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .tol_gap_abs(self.tol_gap_abs)
            .tol_gap_rel(self.tol_gap_rel)
            .tol_feas(self.tol_feas)
            .tol_infeas_abs(self.tol_infeas_abs)
            .tol_infeas_rel(self.tol_infeas_rel)
            .tol_ktratio(self.tol_ktratio)
            .reduced_tol_gap_abs(self.reduced_tol)
            .reduced_tol_gap_rel(self.reduced_tol)
            .reduced_tol_feas(self.reduced_tol)
            .equilibrate_enable(self.equilibrate_enable)
            .static_regularization_constant(self.static_regularization_constant)
            .build()
            .map_err(|e| OcpSetupError::Clarabel(e.to_string()))
    }
}
