//! The one small trait every QP backend implements, and the status it reports.
//!
//! Every backend solves the same stage-wise problem, an [`OcpQp`]: the condensed
//! backends condense it internally, the sparse ones keep its banded structure. A
//! backend is built once from an `OcpQp` and captures its constant matrices (A, B, Q,
//! R, S, D, E); each `solve` then reads only the per-tick vectors (x0, linear costs,
//! bounds), as HPIPM splits `cond_lhs` from `cond_rhs`.

use nalgebra::DMatrix;

use crate::problem::{OcpQp, OcpSetupError};
use crate::solvers::clarabel_condensed::ClarabelCondensed;
use crate::solvers::dual_active_set::{DasSettings, DualActiveSet};
use crate::solvers::{ClarabelSettings, ClarabelSparse, IpmSettings, RiccatiIpm};

/// Outcome of one QP solve (HPIPM's status set, plus the fast path).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum QpStatus {
    /// Converged to the requested tolerance.
    Solved,
    /// The unconstrained optimum satisfied every constraint; no iterative solver ran.
    FastPath,
    /// Stopped at the iteration limit; the iterate is the best available, not optimal.
    MaxIterations,
    /// The constraints admit no solution (certificate or detection).
    PrimalInfeasible,
    /// The objective is unbounded below (cannot happen with R > 0; kept for completeness).
    DualInfeasible,
    /// Non-finite iterates or a failed factorisation.
    NumericalError,
    /// No solve has run yet.
    #[default]
    NotSolved,
}

impl QpStatus {
    /// The snake_case name used in logs and JSON: "solved", "primal_infeasible", ...
    pub fn label(self) -> &'static str {
        match self {
            QpStatus::Solved => "solved",
            QpStatus::FastPath => "fast_path",
            QpStatus::MaxIterations => "max_iterations",
            QpStatus::PrimalInfeasible => "primal_infeasible",
            QpStatus::DualInfeasible => "dual_infeasible",
            QpStatus::NumericalError => "numerical_error",
            QpStatus::NotSolved => "not_solved",
        }
    }

    /// Whether the solution may be applied as optimal.
    pub fn is_optimal(self) -> bool {
        matches!(self, QpStatus::Solved | QpStatus::FastPath)
    }
}

/// What a solve reports besides the solution.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct SolveInfo {
    pub status: QpStatus,
    /// Iterations of the iterative solver (0 on the fast path).
    pub iterations: u32,
    /// Objective of the returned point as [`OcpQp::objective`] defines it (stage-0
    /// constants and soft penalties included), so backends compare directly.
    pub objective: f64,
    /// Largest constraint violation of the returned point (absolute, ∞-norm).
    pub primal_residual: f64,
}

impl SolveInfo {
    /// The report of a solve that returned no usable point (bad data, a failed
    /// factorisation): `status`, no iterations, NaN objective and residual.
    pub const fn unsolved(status: QpStatus) -> Self {
        Self {
            status,
            iterations: 0,
            objective: f64::NAN,
            primal_residual: f64::NAN,
        }
    }
}

/// Where a solve split into slices stands ([`QpBackend::start`], [`QpBackend::resume`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SolveProgress {
    /// Still iterating; `iterations` so far.
    Running { iterations: u32 },
    /// Done: the same report `solve` gives.
    Finished(SolveInfo),
}

/// A QP backend for [`OcpQp`] problems.
///
/// Implementations allocate at construction only where they can; whether `solve`
/// is allocation-free is documented per backend (Clarabel 0.11's is not).
pub trait QpBackend {
    /// Human-readable name for reports ("riccati-ipm", "clarabel-sparse", ...).
    fn name(&self) -> &'static str;
    /// Solves `qp`, whose matrices must be those the backend was built with.
    fn solve(&mut self, qp: &OcpQp) -> SolveInfo;
    /// Starts a solve of `qp` that runs at most `max_iterations` iterations now;
    /// [`QpBackend::resume`] continues it. Splitting a solve this way changes nothing in
    /// its result: it lets a real-time loop spread one QP over several ticks (DESIGN §11's
    /// 1 kHz WBC around a 100 Hz MPC). The default solves completely at once (backends
    /// that cannot pause, such as Clarabel, return `Finished` here).
    fn start(&mut self, qp: &OcpQp, max_iterations: u32) -> SolveProgress {
        let _ = max_iterations;
        SolveProgress::Finished(self.solve(qp))
    }
    /// Continues the solve `start` began, for at most `max_iterations` more iterations.
    /// `qp` must be the same, unchanged. Without a solve in progress it returns the last
    /// solve's report (default: it solves `qp` completely).
    fn resume(&mut self, qp: &OcpQp, max_iterations: u32) -> SolveProgress {
        let _ = max_iterations;
        SolveProgress::Finished(self.solve(qp))
    }
    /// Forgets whatever the backend carries from one solve to the next (warm starts,
    /// the Riccati IPM's warm active set), so that the next solve starts as the first
    /// did. The default has nothing to forget.
    fn reset(&mut self) {}
    /// A tick passed without this backend (the controller's fast path took it): what it
    /// carries from its last solve ages by one step (the Riccati IPM's warm active set
    /// then moves one stage further on). The default has nothing to age.
    fn skip_tick(&mut self) {}
    /// Inputs of the last solve, nu × N (column k is u_k).
    fn inputs(&self) -> &DMatrix<f64>;
    /// States of the last solve, nx × (N + 1) (column 0 is x0).
    fn states(&self) -> &DMatrix<f64>;
}

/// Which QP backend (and so which QP form) the controller uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum BackendKind {
    /// Our Riccati-recursion interior-point method on the sparse (stage-wise) form:
    /// allocation-free, O(N) per iteration. The real-time default.
    #[default]
    Riccati,
    /// Clarabel on the sparse form (reference; allocates per solve).
    ClarabelSparse,
    /// Clarabel on the condensed form, the paper's QP (reference; allocates per solve).
    ClarabelCondensed,
    /// Our warm-started Goldfarb–Idnani dual active-set method on the condensed form:
    /// allocation-free, exact L1 soft rows, early infeasibility detection. Needs H
    /// numerically positive definite (not A/B at long horizons, DESIGN §4).
    DualActiveSet,
}

impl BackendKind {
    pub const ALL: [BackendKind; 4] = [
        BackendKind::Riccati,
        BackendKind::ClarabelSparse,
        BackendKind::ClarabelCondensed,
        BackendKind::DualActiveSet,
    ];

    pub fn label(self) -> &'static str {
        match self {
            BackendKind::Riccati => "riccati",
            BackendKind::ClarabelSparse => "clarabel-sparse",
            BackendKind::ClarabelCondensed => "clarabel-condensed",
            BackendKind::DualActiveSet => "dual-active-set",
        }
    }

    /// Builds this backend for `qp` (whose matrices it captures), with the tuned
    /// default settings of each solver.
    pub fn build(self, qp: &OcpQp) -> Result<Box<dyn QpBackend + Send>, BackendSetupError> {
        self.build_with(qp, &BackendSettings::default())
    }

    /// Builds this backend for `qp` with its own entry of `settings`. The one place a
    /// backend is chosen.
    pub fn build_with(
        self,
        qp: &OcpQp,
        settings: &BackendSettings,
    ) -> Result<Box<dyn QpBackend + Send>, BackendSetupError> {
        Ok(match self {
            BackendKind::Riccati => Box::new(RiccatiIpm::new(qp, settings.ipm)?),
            BackendKind::ClarabelSparse => Box::new(ClarabelSparse::new(qp, settings.clarabel)?),
            BackendKind::ClarabelCondensed => Box::new(ClarabelCondensed::new(qp, settings.clarabel)?),
            BackendKind::DualActiveSet => Box::new(DualActiveSet::new(qp, settings.dual_active_set)?),
        })
    }

    /// Whether the QP is posed condensed (variables U only).
    pub fn is_condensed(self) -> bool {
        matches!(self, BackendKind::ClarabelCondensed | BackendKind::DualActiveSet)
    }
}

poise_settings::settings! {
    /// The settings of every backend, so that a configuration carries them whichever
    /// [`BackendKind`] it picks; [`BackendKind::build_with`] hands the chosen backend its
    /// own.
    #[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
    pub struct BackendSettings => OcpSetupError {
        /// For [`BackendKind::Riccati`].
        pub ipm: IpmSettings = IpmSettings::default(),
        /// For [`BackendKind::DualActiveSet`].
        pub dual_active_set: DasSettings = DasSettings::default(),
        /// For [`BackendKind::ClarabelSparse`] and [`BackendKind::ClarabelCondensed`].
        pub clarabel: ClarabelSettings = ClarabelSettings::default(),
    }
}

impl BackendSettings {
    /// Checks each backend's settings.
    pub fn validate(&self) -> Result<(), OcpSetupError> {
        self.ipm.validate()?;
        self.dual_active_set.validate()?;
        self.clarabel.validate()
    }
}

/// A backend name that is none of [`BackendKind::label`]'s.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown backend `{0}` (riccati, clarabel-sparse, clarabel-condensed, dual-active-set)")]
pub struct UnknownBackend(pub String);

impl std::str::FromStr for BackendKind {
    type Err = UnknownBackend;
    /// The inverse of [`BackendKind::label`].
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        BackendKind::ALL
            .into_iter()
            .find(|b| b.label() == s)
            .ok_or_else(|| UnknownBackend(s.to_string()))
    }
}

/// Error building a backend.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BackendSetupError {
    #[error("invalid QP dimensions: {0}")]
    Dims(String),
    #[error("Clarabel setup failed: {0}")]
    Clarabel(String),
    /// The condensed Hessian H is not numerically positive definite: its Cholesky
    /// factorisation failed, or its smallest pivot L_ii² is only `ratio` × max H_ii
    /// (below the backend's `pd_tol`).
    #[error("condensed Hessian H is not numerically positive definite (pivot ratio {ratio:.2e})")]
    NotPositiveDefinite { ratio: f64 },
    #[error(transparent)]
    Ocp(#[from] OcpSetupError),
}
