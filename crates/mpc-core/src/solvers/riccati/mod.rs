//! `RiccatiIpm`: a primal-dual interior-point method for [`OcpQp`] whose Newton step is
//! a Riccati recursion (HPIPM's approach, Frison & Diehl 2020): O(N (nx + nu)³) per
//! iteration, the big KKT matrix is never formed, and `solve` performs no heap allocation.
//!
//! # Formulation
//!
//! Every finite side of every constraint row is one inequality h_j(z) ≥ 0 with its own
//! slack t_j > 0 and multiplier λ_j > 0:
//!
//! * lower side  h = g − lower (+ v),   upper side  h = upper − g (+ v),   g = D x_k + E u_k,
//! * a soft row (weight ρ > 0) has one violation variable v ≥ 0, cost ρ v, shared by both
//!   sides — so its penalty is ρ max(lower − g, g − upper, 0), exactly the term of
//!   `OcpQp::objective` (also when lower > upper). v is its own slack (multiplier λ_v).
//!
//! Infinite sides have no slack or multiplier: per-row flags, set at the start of every
//! solve from the bounds, remove them from every sum, so bounds may switch between finite
//! and infinite from one solve to the next. A soft row with both sides infinite has no v.
//! At stage 0, x_0 is data: D x_0 is a constant and the rows constrain u_0 only.
//!
//! # Newton step
//!
//! With W_j = λ_j / t_j, eliminating Δt and Δλ leaves an equality-constrained QP in
//! (Δx, Δu, Δv); Δv is eliminated row by row (its Hessian is the scalar W_l + W_u + W_v),
//! so each row only adds a scalar weight w and a scalar gradient term c on g:
//!
//! * hard: w = W_l + W_u,
//! * soft: w = (4 W_l W_u + W_v (W_l + W_u)) / (W_l + W_u + W_v).
//!
//! That QP is solved by the Riccati recursion with x_0 fixed: a backward factorisation
//! (P_k, an LDLᵀ of the nu × nu Q_uu and the gain K_k), a backward vector pass, and a
//! forward rollout Δu_k = K_k Δx_k + k_k, Δx_{k+1} = A Δx_k + B Δu_k + (dynamics residual).
//! The rollout uses the feedback gains, never an open-loop simulation, so unstable modes
//! (the LIPM's e^{ωT} ≈ 1.03 per step) stay harmless at N = 10,000. The multipliers of the
//! dynamics come out as π_{k+1} = P_{k+1} Δx_{k+1} + p_{k+1}.
//!
//! Each iteration factorises once and solves twice (Mehrotra predictor-corrector, centring
//! σ = (μ_aff / μ)³), with one step length for all variables and a fraction to the
//! boundary τ = max(0.995, 1 − μ).
//!
//! # Start
//!
//! By default the iteration starts from the unconstrained optimum (one Newton step with no
//! rows). If that point satisfies every row it is the solution: the solve returns
//! `FastPath` after 0 iterations. Otherwise, if the last solve ended `Solved`, its active
//! set shifted one stage on per tick since (one, plus the ticks a controller's fast path
//! took: [`QpBackend::skip_tick`]) is tried first (`warm_active_set`, module
//! `active_set`): the
//! equality-constrained QP it defines is solved by the same Riccati recursion and the
//! point accepted only if it meets the KKT conditions, with up to three primal-dual
//! active-set corrections; `iterations` then counts those solves (1–4). Without a guess,
//! or when it failed, a QP with hard rows only tries the dual active-set start
//! (`dual_start`, module `dual_start`): constraints join one at a time, each costing a
//! Riccati vector pass with the unconstrained factors, until none is violated;
//! `iterations` then counts its steps. It gives up past 16 active sides (a strong push)
//! and the IPM runs. Its slacks start at max(h(z), 0.1) and duals at 0.1 / t. A QP with
//! soft rows starts instead from the cost's minimiser with every two-sided row pulled to
//! the middle of its bounds (`centred_step`; the unconstrained optimum of a strongly
//! disturbed fresh start violates the rate rows by hundreds of m/s), its soft rows
//! dual-feasible (λ_l + λ_u + λ_v = ρ) with v covering the start's violation, and its
//! hard sides' duals raised to the mean complementarity (`init_rows`).
//!
//! # Termination
//!
//! `Solved` when the primal, dual and complementarity measures meet
//! [`IpmSettings`]' tolerances (the complementarity one is very tight on purpose, see
//! [`IpmSettings::tol_comp`]). Near such tolerances the Riccati recursion runs out of
//! precision (W = λ/t ~ 1e15 makes P_k lose accuracy); when the iteration cannot continue
//! the best iterate is returned, as `Solved` if it meets the tolerances within
//! [`IpmSettings::reduced_tol_factor`]. `PrimalInfeasible`: a hard row with lower > upper or
//! a hard stage-0 state-only row that x0 violates (found before iterating), or an iterate
//! whose multipliers form an approximate Farkas certificate ([`IpmSettings::tol_infeas`]).
//! `NumericalError`: non-finite data (x0, costs, NaN bounds: typed early return with NaN
//! outputs) or a breakdown far from the solution. Every solve starts afresh (unless
//! `warm_start`; the warm active set only picks the starting guess, and a failed or
//! unsolved QP clears it), so a failed solve leaves the solver usable.
//!
//! # Slices
//!
//! [`QpBackend::start`] and [`QpBackend::resume`] run the same iteration a few Newton
//! iterations at a time: the loop state lives in `Run` and `Work` between the calls, so
//! a solve in slices returns the very iterates of one uninterrupted `solve` (a test checks
//! it bit for bit). The humanoid stack uses this to spread a hard MPC QP over several
//! 1 kHz WBC ticks.
//!
//! # Speed
//!
//! All buffers are flat column-major `Vec<f64>` sized in `new`; small per-stage vectors and
//! matrices live on the stack. The kernels are written once for any (nx, nu) and
//! monomorphised for nu = 1, nx = 2..=6 (loop bounds become constants, so the small
//! products unroll); other sizes run the same code with run-time sizes.
//!
//! The factorisation with no row weights is computed once in `new`. Stages after the
//! last weighted row take their factors from it instead of recomputing them
//! (`restore_unconstrained`), bit for bit the same: the unconstrained start then costs
//! no factorisation, and a warm active set whose rows sit in the first stages (a push's)
//! factorises only those stages.
//!
//! # Layout
//!
//! `settings` ([`IpmSettings`]), `size` (the compile-time and run-time sizes and
//! `with_size!`), `work` (the constant data, the factors and every buffer; the two bound
//! sides of a row as `[_; 2]` arrays), `ipm` (start and iteration), `residuals`, `steps`
//! (slacks and duals, the vector pass and rollout, the step), `factor`, `active_set`
//! (the warm guess), `dual_start` and `tests`; the small dense kernels are the crate's
//! `linalg`.

// Small dense kernels read best as index loops over the math's subscripts.
#![allow(clippy::needless_range_loop)]

use nalgebra::DMatrix;

use crate::problem::checks::{self as common, OcpSetupError};
use crate::problem::ocp_qp::{OcpDims, OcpQp};
use crate::solvers::backend::{QpBackend, QpStatus, SolveInfo, SolveProgress};

#[macro_use]
mod size;
mod active_set;
mod dual_start;
mod factor;
mod ipm;
mod residuals;
mod settings;
mod steps;
#[cfg(test)]
mod tests;
mod work;

pub use settings::IpmSettings;

use factor::factor;
use ipm::{init_primal, unconstrained_step, Run};
use size::{Dyn, Fixed};
use work::{Factors, Model, Work};

/// Primal-dual interior-point solver with a Riccati Newton step for [`OcpQp`].
///
/// Built once with [`RiccatiIpm::new`], which copies the constant matrices and allocates
/// every buffer; [`QpBackend::solve`] then reads only the per-tick vectors of its argument
/// (x0, q_lin, r_lin and the bounds) and performs no heap allocation. The soft weights are
/// taken at construction as well.
#[derive(Debug, Clone)]
pub struct RiccatiIpm {
    settings: IpmSettings,
    path: SolvePath,
    dims: OcpDims,
    model: Model,
    work: Work,
    states: DMatrix<f64>,
    inputs: DMatrix<f64>,
    info: SolveInfo,
    /// Whether `work.x`/`work.u` hold a usable previous solution (for warm starts).
    have_solution: bool,
    /// The loop state of a solve in progress, between `start`/`resume` slices.
    run: Option<Run>,
}

/// Which part of [`RiccatiIpm`] produced the last solve's point (diagnostics, tests).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SolvePath {
    /// No solve yet, or none of the below ran (bad data, bounds no point satisfies, a
    /// failed factorisation of the unconstrained QP).
    #[default]
    NoStart,
    /// The unconstrained optimum satisfied every row (`FastPath`).
    Unconstrained,
    /// The last solve's active set, shifted and possibly corrected (module `active_set`).
    WarmActiveSet,
    /// The dual active-set start (module `dual_start`).
    DualStart,
    /// The interior-point iteration.
    InteriorPoint,
}

impl RiccatiIpm {
    /// Validates `qp` (sizes, finite constant matrices, symmetric Hessians, R ≻ 0, convex
    /// stage cost, non-negative soft weights) and `settings`, copies the constant data and
    /// allocates all workspace.
    pub fn new(qp: &OcpQp, settings: IpmSettings) -> Result<Self, OcpSetupError> {
        settings.validate()?;
        common::validate_setup(qp)?;
        let dims = qp.dims;
        let OcpDims {
            nx,
            nu,
            n,
            ng,
            ng_terminal: ngt,
        } = dims;
        let row_major = |m: &DMatrix<f64>| -> Vec<f64> { m.transpose().as_slice().to_vec() };
        let mut rho = Vec::with_capacity(n * ng + ngt);
        for _ in 0..n {
            rho.extend(qp.soft_weight.iter().copied());
        }
        rho.extend(qp.soft_weight_terminal.iter().copied());
        let rho_max = rho.iter().copied().fold(0.0, f64::max);
        let mut model = Model {
            nx,
            nu,
            n,
            ng,
            ngt,
            a: qp.a.as_slice().to_vec(),
            b: qp.b.as_slice().to_vec(),
            b0: qp.b_at(0).as_slice().to_vec(),
            q: qp.q.as_slice().to_vec(),
            s: qp.s.as_slice().to_vec(),
            r: qp.r.as_slice().to_vec(),
            qn: qp.q_terminal.as_slice().to_vec(),
            drow: row_major(&qp.d),
            erow: row_major(&qp.e),
            dnrow: row_major(&qp.d_terminal),
            has_e: (0..ng).map(|i| qp.e.row(i).iter().any(|&v| v != 0.0)).collect(),
            rho,
            rho_max,
            hessian_scale: 1.0 + qp.q.amax().max(qp.r.amax()).max(qp.q_terminal.amax()),
            free: None,
        };
        let mut work = Work::new(&dims);
        work.wagg.fill(0.0);
        if with_size!(dims, sz => factor(sz, &model, &mut work)) {
            model.free = Some(Factors {
                pm: work.pm.clone(),
                km: work.km.clone(),
                lm: work.lm.clone(),
                dinv: work.dinv.clone(),
            });
            work.free_from = 0;
        }
        Ok(Self {
            settings,
            path: SolvePath::NoStart,
            dims,
            model,
            work,
            states: DMatrix::zeros(nx, n + 1),
            inputs: DMatrix::zeros(nu, n),
            info: SolveInfo::default(),
            have_solution: false,
            run: None,
        })
    }

    /// The settings in use.
    pub fn settings(&self) -> &IpmSettings {
        &self.settings
    }

    /// Replaces the settings (no field of [`IpmSettings`] is fixed at setup, so any may
    /// change between solves; `validate_as_update` checks them).
    pub fn update_settings(&mut self, settings: IpmSettings) -> Result<(), OcpSetupError> {
        settings.validate_as_update(&self.settings)?;
        self.settings = settings;
        Ok(())
    }

    /// Sizes of the problem the solver was built for.
    pub fn dims(&self) -> OcpDims {
        self.dims
    }

    /// Report of the last solve.
    pub fn info(&self) -> SolveInfo {
        self.info
    }

    /// Which part of the solver produced the last solve's point.
    pub fn path(&self) -> SolvePath {
        self.path
    }

    /// The unconstrained optimum of `qp` (the dynamics only, every row ignored) into
    /// [`QpBackend::states`] and [`QpBackend::inputs`]: one Riccati vector pass with the
    /// factorisation computed in `new`, O(N (nx + nu)²) and allocation-free. It is the
    /// point the IPM's unconstrained start computes, bit for bit, and the controller's
    /// exact fast path. False (outputs untouched) when the per-tick data are not finite.
    /// Abandons a solve in progress; the warm active set is kept.
    pub fn unconstrained_optimum(&mut self, qp: &OcpQp) -> bool {
        self.run = None;
        // Its x and u are no solve's solution (for `warm_start`).
        self.have_solution = false;
        if self.model.free.is_none() || !common::per_tick_data_ok(qp, &self.dims) {
            return false;
        }
        let (m, w) = (&self.model, &mut self.work);
        init_primal(m, w, qp, false);
        if with_size!(self.dims, sz => unconstrained_step(sz, m, w, qp, false)).is_none() {
            return false;
        }
        self.states.as_mut_slice().copy_from_slice(&w.x);
        self.inputs.as_mut_slice().copy_from_slice(&w.u);
        true
    }

    fn fail_early(&mut self, status: QpStatus) -> SolveInfo {
        self.run = None;
        self.path = SolvePath::NoStart;
        self.states.fill(f64::NAN);
        self.inputs.fill(f64::NAN);
        self.have_solution = false;
        self.info = SolveInfo::unsolved(status);
        self.info
    }

    /// Copies the iterate out and fills `info` (objective and violation recomputed with
    /// allocation-free loops).
    fn finish_with(&mut self, qp: &OcpQp, status: QpStatus, iterations: u32) -> SolveInfo {
        let w = &mut self.work;
        self.states.as_mut_slice().copy_from_slice(&w.x);
        self.inputs.as_mut_slice().copy_from_slice(&w.u);
        self.info = finish(qp, &self.states, &self.inputs, &mut w.y, status, iterations);
        // The active set of a solved QP, for the next solve's warm guess: the accepted
        // guess when it produced the point, else what the converged iterate shows.
        w.have_active_set = self.info.status == QpStatus::Solved;
        w.skipped = 0;
        if w.have_active_set {
            if w.act_valid {
                w.act_last.copy_from_slice(&w.act);
            } else {
                let mut last = std::mem::take(&mut w.act_last);
                active_set::classify(w, &mut last);
                w.act_last = last;
            }
        }
        self.have_solution = matches!(
            self.info.status,
            QpStatus::Solved | QpStatus::FastPath | QpStatus::MaxIterations
        );
        self.info
    }
}

fn finish(
    qp: &OcpQp,
    states: &DMatrix<f64>,
    inputs: &DMatrix<f64>,
    scratch: &mut [f64],
    status: QpStatus,
    iterations: u32,
) -> SolveInfo {
    let objective = common::objective(qp, states.as_slice(), inputs.as_slice());
    let primal_residual = common::max_violation(qp, states.as_slice(), inputs.as_slice(), scratch);
    let status = if status.is_optimal() && !(objective.is_finite() && primal_residual.is_finite()) {
        QpStatus::NumericalError
    } else {
        status
    };
    SolveInfo {
        status,
        iterations,
        objective,
        primal_residual,
    }
}

impl QpBackend for RiccatiIpm {
    fn name(&self) -> &'static str {
        "riccati-ipm"
    }

    /// Solves `qp` without allocating. Bad per-tick data (wrong sizes, NaN in x0, costs or
    /// bounds) returns `NumericalError` at iteration 0 with NaN states and inputs; the
    /// solver stays usable, as every solve restarts from its own initial point.
    fn solve(&mut self, qp: &OcpQp) -> SolveInfo {
        match self.start(qp, u32::MAX) {
            SolveProgress::Finished(info) => info,
            // Unreachable: `max_iter` bounds the loop long before u32::MAX steps.
            SolveProgress::Running { .. } => self.fail_early(QpStatus::NumericalError),
        }
    }

    /// Same checks as `solve`; a new start abandons a solve in progress.
    fn start(&mut self, qp: &OcpQp, max_iterations: u32) -> SolveProgress {
        if !common::per_tick_data_ok(qp, &self.dims) {
            self.run = None;
            return SolveProgress::Finished(self.fail_early(QpStatus::NumericalError));
        }
        if let Some(info) = with_size!(self.dims, sz => self.begin_sized(sz, qp)) {
            return SolveProgress::Finished(info);
        }
        self.resume(qp, max_iterations)
    }

    /// Without a solve in progress: the last report.
    fn resume(&mut self, qp: &OcpQp, max_iterations: u32) -> SolveProgress {
        match with_size!(self.dims, sz => self.iterate_sized(sz, qp, max_iterations)) {
            Some(info) => SolveProgress::Finished(info),
            None => SolveProgress::Running {
                iterations: self.run.map_or(0, |r| r.iterations),
            },
        }
    }

    /// The warm active set ages: the next guess moves one stage further on.
    fn skip_tick(&mut self) {
        self.work.skipped += 1;
    }

    fn reset(&mut self) {
        self.have_solution = false;
        self.work.have_active_set = false;
        self.run = None;
    }

    fn inputs(&self) -> &DMatrix<f64> {
        &self.inputs
    }

    fn states(&self) -> &DMatrix<f64> {
        &self.states
    }
}
