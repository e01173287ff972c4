//! The fixed-rate MPC of DESIGN §3 and §9: built once, then `step` every tick
//! without allocating.
//!
//! One `Mpc` controls one horizontal axis. The x and y axes of a biped are
//! independent in the LIPM (DESIGN §2), so a robot runs two `Mpc`s with the same
//! config; nothing couples them and each can be stepped on its own thread
//! ([`crate::TwoAxisMpc`] does that, allocation-free).
//!
//! Per tick: validate the measurement and the preview (typed errors, nothing
//! changed), write the QP's vectors, try the exact fast path (the unconstrained
//! optimum, if it satisfies every constraint, is the optimum), otherwise solve with
//! the configured backend. If that QP has no solution, a defined fallback command
//! is returned together with the failed status (see [`CommandSource`]).
//!
//! A loop that runs faster than the MPC can split a tick: [`Mpc::begin`] does all of
//! `step` but lets the solver run only a few iterations, and [`Mpc::advance`] continues
//! it on later calls, until [`Mpc::command`] has the very command `step` would have
//! returned (the solver's iterates are the same; only the time is spread).
//!
//! ```
//! use poise_mpc_core::{FootstepPlan, Measurement, Mpc, MpcConfig, Preview};
//!
//! let config = MpcConfig::default().horizon(100); // D, COP tracking, Riccati IPM
//! let mut mpc = Mpc::new(config)?;
//! let p = config.params;
//! let plan = FootstepPlan::walk_10s().sample(p.dt, 1200, p.omega());
//! let k = 0; // tick index; the preview covers steps k+1..k+N
//! let preview = Preview {
//!     reference: &plan.pref[k + 1..k + 101],
//!     pmin: &plan.pmin[k + 1..k + 101],
//!     pmax: &plan.pmax[k + 1..k + 101],
//! };
//! let cmd = mpc.step(&Measurement::default(), &preview)?;
//! assert!(cmd.status.is_optimal());
//! let _pd = cmd.cop_rate; // send to the COP actuator / whole-body controller
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::time::{Duration, Instant};

use nalgebra::{DMatrix, DVector};

use crate::condense::CondensedOcp;
use crate::error::ModelError;
use crate::problem::model::{Formulation, Output};
use crate::problem::mpc_qp::{ConstraintSet, MpcStructure};
use crate::problem::params::Params;
use crate::problem::{OcpDims, OcpQp};
use crate::solvers::backend::{BackendKind, BackendSettings, BackendSetupError, QpBackend, QpStatus, SolveProgress};
use crate::solvers::{ClarabelSettings, DasSettings, IpmSettings, RiccatiIpm};

poise_settings::settings! {
    /// Everything an [`Mpc`] is built from. Defaults are DESIGN's values with the
    /// proposed formulation D tracking the COP. The fields marked setup shape the QP's
    /// matrices or size the controller's buffers at [`Mpc::new`].
    #[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
    pub struct MpcConfig => MpcSetupError {
        [setup] pub formulation: Formulation = Formulation::D,
        /// Tracking objective: `Output::Cop` or `Output::Cp`.
        [setup] pub objective: Output = Output::Cop,
        /// zc, g, T, N, Q, R.
        [setup] pub params: Params = Params::default(),
        /// COP-rate limit, m/s (DESIGN default 2).
        [setup] pub pd_max: f64 = 2.0,
        [setup] pub constraints: ConstraintSet = ConstraintSet::ZmpAndRate,
        [setup] pub backend: BackendKind = BackendKind::Riccati,
        /// Try the exact unconstrained fast path before the solver.
        [setup] pub fast_path: bool = true,
        /// With hard ZMP constraints, re-solve an infeasible QP with soft ZMP rows of
        /// this L1 weight (the fallback); `None` falls back to the shifted plan directly.
        [setup] pub fallback_soft_weight: Option<f64> = Some(ConstraintSet::DEFAULT_SOFT_WEIGHT),
        /// The backends' own settings; `backend` picks the one in use (and the soft
        /// fallback's).
        #[serde(default)]
        pub backend_settings: BackendSettings = BackendSettings::default(),
    }
}

impl MpcConfig {
    /// Sets the horizon N (`params.n`).
    pub fn horizon(mut self, n: usize) -> Self {
        self.params.n = n;
        self
    }

    /// Sets the Riccati IPM's settings (`backend_settings.ipm`).
    pub fn ipm(mut self, settings: IpmSettings) -> Self {
        self.backend_settings.ipm = settings;
        self
    }

    /// Sets the dual active-set method's settings (`backend_settings.dual_active_set`).
    pub fn dual_active_set(mut self, settings: DasSettings) -> Self {
        self.backend_settings.dual_active_set = settings;
        self
    }

    /// Sets the Clarabel backends' settings (`backend_settings.clarabel`).
    pub fn clarabel(mut self, settings: ClarabelSettings) -> Self {
        self.backend_settings.clarabel = settings;
        self
    }

    /// Checks what [`Mpc::new`] needs before it builds anything: a COP or CP objective,
    /// a finite positive `pd_max` and soft weights, valid parameters and backend settings.
    pub fn validate(&self) -> Result<(), MpcSetupError> {
        if !matches!(self.objective, Output::Cop | Output::Cp) {
            return Err(MpcSetupError::BadObjective(self.objective));
        }
        if !(self.pd_max.is_finite() && self.pd_max > 0.0) {
            return Err(MpcSetupError::BadPdMax(self.pd_max));
        }
        let soft_weight = match self.constraints {
            ConstraintSet::SoftZmp { weight } => Some(weight),
            _ => None,
        };
        for w in soft_weight.into_iter().chain(self.fallback_soft_weight) {
            if !(w.is_finite() && w > 0.0) {
                return Err(MpcSetupError::BadSoftWeight(w));
            }
        }
        self.params.validate().map_err(ModelError::from)?;
        let max = if self.backend.is_condensed() {
            Self::MAX_CONDENSED_HORIZON
        } else {
            Self::MAX_HORIZON
        };
        if self.params.n > max {
            return Err(MpcSetupError::HorizonTooLong {
                n: self.params.n,
                max,
                backend: self.backend,
            });
        }
        self.backend_settings.validate().map_err(BackendSetupError::from)?;
        Ok(())
    }

    /// The longest horizon an [`Mpc`] is built for on a stage-wise backend: 100 s
    /// at T = 10 ms (its workspace grows as N; the long plans of DESIGN §6 go
    /// through `plan`, not a real-time `Mpc`).
    pub const MAX_HORIZON: usize = 10_000;
    /// On a condensed backend, whose Hessian is N × N: the planner's limit too.
    pub const MAX_CONDENSED_HORIZON: usize = crate::plan::MAX_CONDENSED_STEPS;
}

/// Errors building an [`Mpc`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MpcSetupError {
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error("objective must be the COP or the CP, got {0}")]
    BadObjective(Output),
    #[error("pd_max must be finite and > 0, got {0}")]
    BadPdMax(f64),
    #[error("soft ZMP weight must be finite and > 0, got {0}")]
    BadSoftWeight(f64),
    #[error("footstep weight must be finite and > 0, got {0}")]
    BadStepWeight(f64),
    /// A horizon longer than the backend's limit ([`MpcConfig::MAX_HORIZON`]).
    #[error("horizon N = {n} is longer than the {max} steps an MPC on {backend:?} is built for")]
    HorizonTooLong { n: usize, max: usize, backend: BackendKind },
    #[error(transparent)]
    Backend(#[from] BackendSetupError),
    /// An update changed a field fixed at [`Mpc::new`] (`MpcConfig::validate_as_update`).
    #[error(transparent)]
    SetupFieldChanged(#[from] poise_settings::SetupFieldChanged),
}

/// Per-tick input errors. The controller is unchanged by them and the next valid
/// tick works normally.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum StepError {
    #[error("measurement `{0}` is not finite")]
    NonFiniteMeasurement(&'static str),
    /// Finite but beyond any robot's ([`Measurement::MAX_MAGNITUDE`]): a sensor or
    /// unit error, whose command would be as absurd.
    #[error("measurement `{name}` = {value:e} is beyond ±{max:e} (a sensor or unit error?)")]
    MeasurementOutOfRange { name: &'static str, value: f64, max: f64 },
    #[error("preview `{name}` has length {got}, expected the horizon {expected}")]
    PreviewLength {
        name: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("preview `{name}` is not finite at step {index}")]
    NonFinitePreview { name: &'static str, index: usize },
    #[error("preview bounds inverted at step {index}: pmin {pmin} > pmax {pmax}")]
    InvertedBounds { index: usize, pmin: f64, pmax: f64 },
    /// A support side owned by a footstep the preview has no reach box for.
    #[error("preview support owner at step {index} names a footstep without a reach box")]
    BadOwner { index: usize },
    /// A footstep's reach box is not finite or inverted, or the second step has one
    /// and the first not.
    #[error("reach box of adapted step {step} is invalid: [{lo}, {up}]")]
    BadReach { step: usize, lo: f64, up: f64 },
}

/// The measured state of one axis (DESIGN §5: the real acceleration, push included,
/// and the real COP). Each formulation reads what its state holds.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Measurement {
    /// COM position, m.
    pub x: f64,
    /// COM velocity, m/s.
    pub xd: f64,
    /// COM acceleration, m/s² (w² (x − p) plus anything the COP does not explain).
    pub xdd: f64,
    /// COP, m.
    pub p: f64,
}

/// The first input of a Hold command: the one whose COP-rate command is 0, so that
/// the COP stays where it is and the command never exceeds pd_max. The command is the
/// formulation's rule, affine in u: for E (DESIGN §5) the rate to the COP predicted
/// for t_{k+1} from `qp`'s x0 (row `cop_row`, measured COP `p`), otherwise `rate_row(u)`.
/// D: u = ẋ g / z_c; A, B: the previous COP; C, D': 0. 0 when the rule does not depend
/// on u or the state is not finite.
pub(crate) fn hold_input(
    formulation: Formulation,
    dt: f64,
    qp: &OcpQp,
    cop_row: &nalgebra::RowDVector<f64>,
    rate_row: impl Fn(f64) -> f64,
    p: f64,
) -> f64 {
    let rate = |u: f64| match formulation {
        Formulation::E => (next_output(qp, cop_row, u) - p) / dt,
        _ => rate_row(u),
    };
    let at_zero = rate(0.0);
    let slope = rate(1.0) - at_zero;
    let u = -at_zero / slope;
    if slope != 0.0 && u.is_finite() {
        u
    } else {
        0.0
    }
}

/// `row` · x₁ for x₁ = A x₀ + B_0 [u, 0, …]: a stage-1 output of `qp` as a function of
/// its first input alone (E's predicted COP for t_{k+1}).
fn next_output(qp: &OcpQp, row: &nalgebra::RowDVector<f64>, u: f64) -> f64 {
    let b = qp.b_at(0);
    (0..qp.dims.nx)
        .map(|i| {
            let ax: f64 = (0..qp.dims.nx).map(|j| qp.a[(i, j)] * qp.x0[j]).sum();
            row[i] * (ax + b[(i, 0)] * u)
        })
        .sum()
}

impl Measurement {
    /// `formulation`'s state, in the first `formulation.state_dim()` entries (the rest
    /// 0): [x, ẋ, p] for A, B (p the previous input) and C, [x, ẋ, ẍ, p] for D', D,
    /// [x, ẋ, ẍ] for E.
    pub fn state_of(&self, formulation: Formulation) -> [f64; 4] {
        let m = self;
        match formulation {
            Formulation::A | Formulation::B | Formulation::C => [m.x, m.xd, m.p, 0.0],
            Formulation::DPrime | Formulation::D => [m.x, m.xd, m.xdd, m.p],
            Formulation::E => [m.x, m.xd, m.xdd, 0.0],
        }
    }

    /// The largest |x|, |p| (m), |ẋ| (m/s) and |ẍ| (m/s²) a controller takes: far
    /// beyond any walking robot, well inside where the QP's numbers stay meaningful.
    pub const MAX_MAGNITUDE: [f64; 4] = [1e6, 1e3, 1e4, 1e6];

    /// `NonFiniteMeasurement` naming the first of x, xd, xdd, p that is NaN or
    /// infinite, `MeasurementOutOfRange` the first beyond [`Self::MAX_MAGNITUDE`].
    pub fn check(&self) -> Result<(), StepError> {
        let values = [("x", self.x), ("xd", self.xd), ("xdd", self.xdd), ("p", self.p)];
        for ((name, value), max) in values.into_iter().zip(Self::MAX_MAGNITUDE) {
            if !value.is_finite() {
                return Err(StepError::NonFiniteMeasurement(name));
            }
            if value.abs() > max {
                return Err(StepError::MeasurementOutOfRange { name, value, max });
            }
        }
        Ok(())
    }
}

/// The reference and support-polygon bounds over the next N steps (i = 1..N), in
/// caller-owned buffers of length N.
#[derive(Debug, Clone, Copy)]
pub struct Preview<'a> {
    /// Reference of the tracked output (COP or CP), m.
    pub reference: &'a [f64],
    /// Lower SP bound of the COP, m.
    pub pmin: &'a [f64],
    /// Upper SP bound of the COP, m.
    pub pmax: &'a [f64],
}

impl Preview<'_> {
    /// Each buffer of length `n` and finite, and pmin ≤ pmax at every stage.
    pub fn check(&self, n: usize) -> Result<(), StepError> {
        for (name, buf) in [("reference", self.reference), ("pmin", self.pmin), ("pmax", self.pmax)] {
            if buf.len() != n {
                return Err(StepError::PreviewLength {
                    name,
                    expected: n,
                    got: buf.len(),
                });
            }
            if let Some(index) = buf.iter().position(|v| !v.is_finite()) {
                return Err(StepError::NonFinitePreview { name, index });
            }
        }
        for (index, (&pmin, &pmax)) in self.pmin.iter().zip(self.pmax).enumerate() {
            if pmin > pmax {
                return Err(StepError::InvertedBounds { index, pmin, pmax });
            }
        }
        Ok(())
    }
}

/// Where a command came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CommandSource {
    /// The unconstrained optimum satisfied every constraint (exact).
    FastPath,
    /// The backend solved the QP.
    Solver,
    /// The QP had no solution; this is the optimum of the same QP with the ZMP
    /// constraints softened (exact L1 penalty): it violates the SP as little as the
    /// penalty allows and keeps the rate limits.
    SoftFallback,
    /// No QP could be solved; the previous plan shifted by one step (last input
    /// repeated), re-predicted from the current measurement.
    ShiftedPlan,
    /// No QP could be solved and there is no previous plan: the first input keeps
    /// the COP where it is (a zero COP-rate command: D's jerk ẋ g/z_c, A's and B's
    /// previous COP, 0 for C and D'), the others are zero.
    #[default]
    Hold,
}

impl CommandSource {
    /// The snake_case name used in logs and JSON: "fast_path", "solver", ...
    pub fn label(self) -> &'static str {
        match self {
            CommandSource::FastPath => "fast_path",
            CommandSource::Solver => "solver",
            CommandSource::SoftFallback => "soft_fallback",
            CommandSource::ShiftedPlan => "shifted_plan",
            CommandSource::Hold => "hold",
        }
    }
}

/// The result of one tick. Trajectories borrow the controller's buffers.
#[derive(Debug, Clone, Copy)]
pub struct Command<'a> {
    /// First input u_0 (COP for A/B, COP rate for C/D', jerk for D/E).
    pub u0: f64,
    /// COP-rate command pd_cmd of DESIGN §5 for this formulation.
    pub cop_rate: f64,
    /// Predicted COP at t_{k+1}.
    pub next_cop: f64,
    /// Predicted COP at t_{k+1..k+N}.
    pub predicted_cop: &'a [f64],
    /// Predicted COM position at t_{k+1..k+N}.
    pub predicted_com: &'a [f64],
    /// The whole input plan u_0..u_{N−1} (nu = 1).
    pub inputs: &'a [f64],
    /// Status of this tick's QP (not of the fallback).
    pub status: QpStatus,
    pub source: CommandSource,
    /// Iterations of the backend (0 on the fast path).
    pub iterations: u32,
    /// Wall time of the solve (fast path, backend and fallback).
    pub solve_time: Duration,
    /// Largest violation of the hard constraints by the returned plan.
    pub primal_residual: f64,
}

/// The exact unconstrained optimum: one Riccati pass over the stage-wise QP with the
/// factorisation computed at construction ([`RiccatiIpm::unconstrained_optimum`]), O(N)
/// whatever the backend, in its own buffers so that a rejected candidate never
/// overwrites the last plan. It is not the dense U* = K_r zref − K_x x0 of the condensed
/// QP: that costs O(N²) and needs a Cholesky factorisation of H, which the
/// ill-conditioned formulations (A and B at long horizons) do not have.
struct FastPath {
    lqr: RiccatiIpm,
}

impl FastPath {
    /// None when the stage-wise QP has no Riccati factorisation (then the solver always
    /// runs).
    fn new(qp: &OcpQp) -> Option<Self> {
        RiccatiIpm::new(qp, IpmSettings::default()).ok().map(|lqr| Self { lqr })
    }
}

/// A soft-relaxed twin of the QP, solved when the hard one is infeasible.
struct SoftFallback {
    structure: MpcStructure,
    qp: OcpQp,
    backend: Box<dyn QpBackend + Send>,
}

/// The real-time MPC of one axis. See the module documentation.
pub struct Mpc {
    config: MpcConfig,
    structure: MpcStructure,
    qp: OcpQp,
    backend: Box<dyn QpBackend + Send>,
    soft: Option<SoftFallback>,
    fast: Option<FastPath>,
    x0: DVector<f64>,
    /// Plan buffers: inputs (1 × N) and states (nx × (N+1)) of the returned command.
    inputs: DMatrix<f64>,
    states: DMatrix<f64>,
    have_plan: bool,
    cop: Vec<f64>,
    com: Vec<f64>,
    /// The tick between [`Mpc::begin`] and the [`Mpc::advance`] that finishes it.
    pending: Option<PendingTick>,
    /// The scalars of the last finished tick's command (its trajectories are `cop`,
    /// `com` and `inputs`).
    last: Option<CommandScalars>,
}

/// Where a tick split into slices stands ([`Mpc::begin`], [`Mpc::advance`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TickProgress {
    /// The QP is still being solved: call [`Mpc::advance`] again.
    Running,
    /// The command is ready: [`Mpc::command`].
    Ready,
}

/// Which QP a pending tick is solving.
#[derive(Debug, Clone, Copy)]
enum PendingStage {
    Hard,
    /// The soft fallback, after the hard QP ended with `hard` in `hard_iterations`.
    Soft {
        hard: QpStatus,
        hard_iterations: u32,
    },
}

#[derive(Debug, Clone, Copy)]
struct PendingTick {
    measurement: Measurement,
    stage: PendingStage,
    /// Iterations of the current stage's solve so far.
    stage_iterations: u32,
    /// Time spent in this tick's slices so far.
    spent: Duration,
}

#[derive(Debug, Clone, Copy)]
struct CommandScalars {
    u0: f64,
    cop_rate: f64,
    next_cop: f64,
    status: QpStatus,
    source: CommandSource,
    iterations: u32,
    solve_time: Duration,
    primal_residual: f64,
}

impl Mpc {
    /// Validates the config and builds everything: model, At/Bt-equivalent
    /// structure, backends, fast-path gains and all per-tick buffers.
    pub fn new(config: MpcConfig) -> Result<Self, MpcSetupError> {
        config.validate()?;
        let p = &config.params;
        let structure = MpcStructure::new(
            config.formulation,
            config.objective,
            p,
            config.pd_max,
            config.constraints,
        )?;
        let qp = structure.template.clone();
        let backend = config.backend.build_with(&qp, &config.backend_settings)?;
        let soft = match (config.constraints.has_hard_zmp(), config.fallback_soft_weight) {
            (true, Some(weight)) => {
                let s = MpcStructure::new(
                    config.formulation,
                    config.objective,
                    p,
                    config.pd_max,
                    ConstraintSet::SoftZmp { weight },
                )?;
                let sqp = s.template.clone();
                let backend = config.backend.build_with(&sqp, &config.backend_settings)?;
                Some(SoftFallback {
                    structure: s,
                    qp: sqp,
                    backend,
                })
            }
            _ => None,
        };
        let fast = if config.fast_path { FastPath::new(&qp) } else { None };
        let OcpDims { nx, n, .. } = qp.dims;
        Ok(Self {
            config,
            x0: DVector::zeros(nx),
            inputs: DMatrix::zeros(1, n),
            states: DMatrix::zeros(nx, n + 1),
            have_plan: false,
            cop: vec![0.0; n],
            com: vec![0.0; n],
            pending: None,
            last: None,
            structure,
            qp,
            backend,
            soft,
            fast,
        })
    }

    pub fn config(&self) -> &MpcConfig {
        &self.config
    }

    /// Horizon N.
    pub fn horizon(&self) -> usize {
        self.config.params.n
    }

    /// The stage-wise QP of the last tick (for export and comparison).
    pub fn last_qp(&self) -> &OcpQp {
        &self.qp
    }

    /// Whether the exact fast path is available (the stage-wise QP has a Riccati
    /// factorisation, which every valid config has, and `fast_path` is on).
    pub fn has_fast_path(&self) -> bool {
        self.fast.is_some()
    }

    /// The COP predicted at t_{k+1..k+N} by the last tick (the same buffer the last
    /// [`Command`] borrowed), for callers that step several axes before logging.
    pub fn predicted_cop(&self) -> &[f64] {
        &self.cop
    }

    /// The COM position predicted at t_{k+1..k+N} by the last tick (see
    /// [`Mpc::predicted_cop`]).
    pub fn predicted_com(&self) -> &[f64] {
        &self.com
    }

    /// Forgets the previous plan (the shifted-plan fallback then holds), abandons a tick
    /// in progress and resets the backends (`QpBackend::reset`: the next QP is solved
    /// as if it were the first).
    pub fn reset(&mut self) {
        self.have_plan = false;
        self.pending = None;
        self.backend.reset();
        if let Some(soft) = &mut self.soft {
            soft.backend.reset();
        }
    }

    /// One control tick. Allocation-free.
    pub fn step(&mut self, m: &Measurement, preview: &Preview<'_>) -> Result<Command<'_>, StepError> {
        let mut progress = self.begin(m, preview, u32::MAX)?;
        while progress == TickProgress::Running {
            progress = self.advance(u32::MAX);
        }
        Ok(self.ready_command())
    }

    /// Starts a tick that may be finished later, in slices: everything [`Mpc::step`]
    /// does, but the QP solver runs at most `max_iterations` iterations now, and
    /// [`Mpc::advance`] continues it. The result is the one `step` gives; only the time
    /// is spread. A real-time loop that runs faster than the MPC (DESIGN §11's 1 kHz
    /// WBC around a 100 Hz MPC) uses this to keep every one of its ticks short. The fast
    /// path and the preview are dealt with here, so the caller's buffers need not
    /// outlive this call. Backends that cannot pause (Clarabel) finish here.
    ///
    /// A tick still in progress is abandoned. Errors are those of `step`, and leave
    /// the controller as `step`'s do (no tick in progress).
    pub fn begin(
        &mut self,
        m: &Measurement,
        preview: &Preview<'_>,
        max_iterations: u32,
    ) -> Result<TickProgress, StepError> {
        self.pending = None;
        self.validate(m, preview)?;
        let started = Instant::now();
        self.write_state(m);
        self.structure
            .fill(&mut self.qp, &self.x0, preview.reference, preview.pmin, preview.pmax);
        if self.try_fast_path() {
            // The backends' warm state (the Riccati IPM's active set) ages by this tick:
            // the next QP's guess is the last solve's active set moved on by the ticks
            // since, which is what it predicted for them.
            self.backend.skip_tick();
            if let Some(soft) = &mut self.soft {
                soft.backend.skip_tick();
            }
            self.finish_tick(
                m,
                QpStatus::FastPath,
                CommandSource::FastPath,
                0,
                started.elapsed(),
                0.0,
            );
            return Ok(TickProgress::Ready);
        }
        // The fallback's QP is filled now: the preview is not kept.
        if let Some(soft) = &mut self.soft {
            soft.structure
                .fill(&mut soft.qp, &self.x0, preview.reference, preview.pmin, preview.pmax);
        }
        self.pending = Some(PendingTick {
            measurement: *m,
            stage: PendingStage::Hard,
            stage_iterations: 0,
            spent: Duration::ZERO,
        });
        let progress = self.backend.start(&self.qp, max_iterations);
        Ok(self.after_slice(progress, max_iterations, started))
    }

    /// Continues the tick [`Mpc::begin`] started, for at most `max_iterations` more
    /// solver iterations (the hard QP's and, if it fails, the fallback's together).
    /// Without a tick in progress it returns `Ready` and changes nothing.
    pub fn advance(&mut self, max_iterations: u32) -> TickProgress {
        let Some(pending) = self.pending else {
            return TickProgress::Ready;
        };
        let started = Instant::now();
        let progress = match (pending.stage, &mut self.soft) {
            (PendingStage::Soft { .. }, Some(soft)) => soft.backend.resume(&soft.qp, max_iterations),
            _ => self.backend.resume(&self.qp, max_iterations),
        };
        self.after_slice(progress, max_iterations, started)
    }

    /// Whether a tick is in progress (begun, not finished).
    pub fn in_progress(&self) -> bool {
        self.pending.is_some()
    }

    /// The command of the last finished tick (`None` before the first, and while a
    /// tick is in progress).
    pub fn command(&self) -> Option<Command<'_>> {
        match (self.pending, self.last) {
            (None, Some(_)) => Some(self.ready_command()),
            _ => None,
        }
    }

    /// Books one slice's outcome: moves from the hard QP to the fallback (in the same
    /// slice, with what is left of its iterations) and finishes the tick when the last
    /// solve ends. The order of decisions is DESIGN §9's: solver, soft fallback,
    /// shifted plan.
    fn after_slice(&mut self, mut progress: SolveProgress, budget: u32, started: Instant) -> TickProgress {
        let Some(mut pending) = self.pending else {
            return TickProgress::Ready;
        };
        let mut used = 0u32;
        loop {
            let info = match progress {
                SolveProgress::Running { iterations } => {
                    pending.stage_iterations = iterations;
                    pending.spent += started.elapsed();
                    self.pending = Some(pending);
                    return TickProgress::Running;
                }
                SolveProgress::Finished(info) => info,
            };
            used += info.iterations.saturating_sub(pending.stage_iterations);
            // What the tick reports, and whose solution becomes the plan (the hard QP's
            // backend, the fallback's, or none: the shifted plan).
            let (status, iterations, solved_by) = match (pending.stage, &mut self.soft) {
                (PendingStage::Hard, _) if info.status.is_optimal() => {
                    (info.status, info.iterations, Some(CommandSource::Solver))
                }
                (PendingStage::Hard, Some(soft)) => {
                    pending.stage = PendingStage::Soft {
                        hard: info.status,
                        hard_iterations: info.iterations,
                    };
                    pending.stage_iterations = 0;
                    progress = soft.backend.start(&soft.qp, budget.saturating_sub(used));
                    continue;
                }
                (PendingStage::Hard, None) => (info.status, info.iterations, None),
                (PendingStage::Soft { hard, hard_iterations }, _) => (
                    hard,
                    hard_iterations + info.iterations,
                    info.status.is_optimal().then_some(CommandSource::SoftFallback),
                ),
            };
            let (source, residual) = match solved_by {
                Some(source) => {
                    let backend = match (&self.soft, source) {
                        (Some(soft), CommandSource::SoftFallback) => &soft.backend,
                        _ => &self.backend,
                    };
                    self.inputs.copy_from(backend.inputs());
                    self.states.copy_from(backend.states());
                    self.have_plan = true;
                    (source, info.primal_residual)
                }
                None => (self.shift_plan(pending.measurement.p), f64::NAN),
            };
            let elapsed = pending.spent + started.elapsed();
            self.finish_tick(&pending.measurement, status, source, iterations, elapsed, residual);
            self.pending = None;
            return TickProgress::Ready;
        }
    }

    fn validate(&self, m: &Measurement, preview: &Preview<'_>) -> Result<(), StepError> {
        m.check()?;
        preview.check(self.horizon())
    }

    /// The stage state x0 from the measurement (A/B: [x, xd, p] with p the previous input).
    fn write_state(&mut self, m: &Measurement) {
        let n = self.x0.len();
        self.x0.copy_from_slice(&m.state_of(self.config.formulation)[..n]);
    }

    /// Unconstrained optimum and the exactness check; on success it is the plan.
    fn try_fast_path(&mut self) -> bool {
        let Some(fast) = &mut self.fast else { return false };
        if !fast.lqr.unconstrained_optimum(&self.qp)
            || !satisfies_constraints(&self.qp, fast.lqr.states(), fast.lqr.inputs(), FAST_PATH_TOL)
        {
            return false;
        }
        self.inputs.copy_from(fast.lqr.inputs());
        self.states.copy_from(fast.lqr.states());
        self.have_plan = true;
        true
    }

    /// Previous inputs shifted by one step, last repeated, re-predicted from x0; with
    /// no previous plan, the Hold command for the measured COP `p`.
    fn shift_plan(&mut self, p: f64) -> CommandSource {
        let n = self.horizon();
        if !self.have_plan {
            self.inputs.fill(0.0);
            let (qp, structure, x0) = (&self.qp, &self.structure, self.x0.as_slice());
            let rate_row = |u| structure.cop_rate(x0, u);
            let (formulation, dt) = (self.config.formulation, self.config.params.dt);
            self.inputs[0] = hold_input(formulation, dt, qp, &structure.cop_row, rate_row, p);
            CondensedOcp::rollout(&self.qp, &self.inputs, &mut self.states);
            return CommandSource::Hold;
        }
        let u = self.inputs.as_mut_slice();
        u.copy_within(1..n, 0);
        CondensedOcp::rollout(&self.qp, &self.inputs, &mut self.states);
        CommandSource::ShiftedPlan
    }

    /// Predicted trajectories from the plan and the command's scalars.
    fn finish_tick(
        &mut self,
        m: &Measurement,
        status: QpStatus,
        source: CommandSource,
        iterations: u32,
        solve_time: Duration,
        primal_residual: f64,
    ) {
        let n = self.horizon();
        let nx = self.x0.len();
        for i in 1..=n {
            let x = self.states.column(i);
            self.cop[i - 1] = self.structure.cop_row.iter().zip(x.iter()).map(|(c, v)| c * v).sum();
            self.com[i - 1] = x[0];
        }
        let u0 = self.inputs[0];
        let next_cop = self.cop[0];
        let dt = self.config.params.dt;
        let cop_rate = match self.config.formulation {
            // DESIGN §5: E commands the COP the CTM predicts for t_{k+1}.
            Formulation::E => (next_cop - m.p) / dt,
            _ => self.structure.cop_rate(&self.x0.as_slice()[..nx], u0),
        };
        self.last = Some(CommandScalars {
            u0,
            cop_rate,
            next_cop,
            status,
            source,
            iterations,
            solve_time,
            primal_residual,
        });
    }

    /// The last finished tick's command (the default one before any tick).
    /// The last finished tick's command (a Hold one before the first).
    pub(crate) fn ready_command(&self) -> Command<'_> {
        let c = self.last.unwrap_or(CommandScalars {
            u0: 0.0,
            cop_rate: 0.0,
            next_cop: 0.0,
            status: QpStatus::NotSolved,
            source: CommandSource::Hold,
            iterations: 0,
            solve_time: Duration::ZERO,
            primal_residual: f64::NAN,
        });
        Command {
            u0: c.u0,
            cop_rate: c.cop_rate,
            next_cop: c.next_cop,
            predicted_cop: &self.cop,
            predicted_com: &self.com,
            inputs: self.inputs.as_slice(),
            status: c.status,
            source: c.source,
            iterations: c.iterations,
            solve_time: c.solve_time,
            primal_residual: c.primal_residual,
        }
    }
}

/// Tolerance of the fast path's feasibility check, m and m/s. The unconstrained
/// optimum within this of every bound is accepted as the constrained optimum.
pub const FAST_PATH_TOL: f64 = 1e-9;

/// Whether a plan satisfies every hard side and leaves every soft side unviolated.
fn satisfies_constraints(qp: &OcpQp, states: &DMatrix<f64>, inputs: &DMatrix<f64>, tol: f64) -> bool {
    let OcpDims {
        nx,
        nu,
        n,
        ng,
        ng_terminal,
    } = qp.dims;
    for k in 0..n {
        for i in 0..ng {
            let mut g = 0.0;
            for j in 0..nx {
                g += qp.d[(i, j)] * states[(j, k)];
            }
            for j in 0..nu {
                g += qp.e[(i, j)] * inputs[(j, k)];
            }
            if g < qp.lower[(i, k)] - tol || g > qp.upper[(i, k)] + tol {
                return false;
            }
        }
    }
    for i in 0..ng_terminal {
        let mut g = 0.0;
        for j in 0..nx {
            g += qp.d_terminal[(i, j)] * states[(j, n)];
        }
        if g < qp.lower_terminal[i] - tol || g > qp.upper_terminal[i] + tol {
            return false;
        }
    }
    true
}
