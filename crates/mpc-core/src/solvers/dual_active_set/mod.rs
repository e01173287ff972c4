//! `DualActiveSet`: a warm-started dual active-set solver for the condensed MPC QP of
//! DESIGN §3, min ½ Uᵀ H U + fᵀ U s.t. G U ≤ b, allocation-free per solve (DESIGN §9).
//!
//! H and G are the same every tick (only f and b change), so everything expensive is
//! done once in [`DualActiveSet::new`]: condensing, H = L Lᵀ, and the transformed
//! constraint normals m_s = L⁻¹ g_sᵀ ([`data`]). A solve is then Goldfarb–Idnani's dual
//! method ([`iterate`]) on a thin QR of the active normals ([`factor`]): start from the
//! unconstrained optimum (or the previous tick's active set, [`WarmStart`]), add the
//! most violated side, drop sides whose multiplier reaches zero. Each added side costs
//! O(nv q) for the QR update plus a triangular solve and a rollout (O(nv²/2 + N nx²)) to
//! evaluate every side, q being the active count.
//!
//! Soft rows (exact L1 penalty, `ConstraintSet::SoftZmp`) are solved exactly: the
//! penalty w·max(0, g U − b) is the box 0 ≤ λ ≤ w on the side's multiplier, and a side at
//! its cap is *saturated* (a fixed w g in the gradient, free to be violated).
//!
//! `PrimalInfeasible` is reported as soon as GI proves it: a violated hard side whose
//! normal depends on the active ones with no multiplier able to limit the dual step.
//! That typically takes a few iterations, not an IPM's iteration limit.

mod data;
mod factor;
mod iterate;
mod settings;

pub use settings::{DasSettings, WarmStart};

use nalgebra::DMatrix;

use crate::condense::CondensedOcp;
use crate::problem::OcpSetupError;
use crate::problem::{max_violation, objective, per_tick_data_ok, validate_setup, OcpDims, OcpQp};
use crate::solvers::backend::{BackendSetupError, QpBackend, QpStatus, SolveInfo};

use data::{Sides, Tick};
use iterate::{Iterate, Outcome, SideState};

/// The dual active-set backend. See the module documentation.
pub struct DualActiveSet {
    settings: DasSettings,
    cond: CondensedOcp,
    sides: Sides,
    tick: Tick,
    it: Iterate,
    /// The last optimal working set (side, direction) and saturated sides: the warm start.
    prev_active: Vec<(usize, f64)>,
    prev_saturated: Vec<usize>,
    /// The iterate still holds the last optimum's working set and factorisation.
    holds_prev: bool,
    /// Consecutive warm starts that reused the factorisation; it is rebuilt every
    /// [`Self::REBUILD_EVERY`] so incremental rounding cannot accumulate.
    reuses: u32,
    inputs: DMatrix<f64>,
    states: DMatrix<f64>,
    scratch: Vec<f64>,
    info: SolveInfo,
}

impl DualActiveSet {
    /// Condenses `qp`, factors H and precomputes L⁻¹ Gᵀ; allocates every buffer. Fails
    /// with [`BackendSetupError::NotPositiveDefinite`] when H is not numerically
    /// positive definite (formulations A and B at long horizons, DESIGN §4).
    pub fn new(qp: &OcpQp, settings: DasSettings) -> Result<Self, BackendSetupError> {
        validate_setup(qp)?;
        settings.validate()?;
        if qp.b_initial.is_some() {
            return Err(OcpSetupError::Unsupported("a stage-0 input matrix (b_initial)").into());
        }
        let cond = CondensedOcp::new(qp);
        let sides = Sides::new(&cond, qp, settings.pd_tol)?;
        let OcpDims { nx, nu, n, .. } = qp.dims;
        let (nv, ns) = (sides.nv, sides.len());
        Ok(Self {
            settings,
            tick: Tick::new(nv, ns),
            it: Iterate::new(&sides),
            prev_active: Vec::with_capacity(nv),
            prev_saturated: Vec::with_capacity(ns),
            holds_prev: false,
            reuses: 0,
            inputs: DMatrix::zeros(nu, n),
            states: DMatrix::zeros(nx, n + 1),
            scratch: vec![0.0; nx],
            info: SolveInfo::default(),
            cond,
            sides,
        })
    }

    pub fn settings(&self) -> &DasSettings {
        &self.settings
    }

    /// Info of the last solve.
    pub fn info(&self) -> SolveInfo {
        self.info
    }

    /// Sides in the final working set of the last solve.
    pub fn active_count(&self) -> usize {
        self.it.act.len()
    }

    /// Warm starts between rebuilds of the active-set factorisation.
    pub const REBUILD_EVERY: u32 = 64;

    /// Forgets the warm start (the next solve is cold).
    pub fn reset(&mut self) {
        self.prev_active.clear();
        self.prev_saturated.clear();
        self.holds_prev = false;
    }

    fn fail(&mut self, status: QpStatus) -> SolveInfo {
        self.holds_prev = false;
        self.inputs.fill(f64::NAN);
        self.states.fill(f64::NAN);
        self.info = SolveInfo {
            status,
            ..SolveInfo::default()
        };
        self.info
    }

    /// Seeds the iterate: cold, or from the last optimal working set.
    fn start(&mut self) {
        let warm = self.settings.warm_start != WarmStart::Off
            && !(self.prev_active.is_empty() && self.prev_saturated.is_empty());
        if !warm {
            self.it.reset_cold(&self.tick);
            return;
        }
        let shift = self.settings.warm_start == WarmStart::Shifted;
        let reuse = !shift && std::mem::take(&mut self.holds_prev) && self.reuses < Self::REBUILD_EVERY;
        if reuse {
            self.reuses += 1;
            self.it.rewarm(&self.sides, &self.tick);
            return;
        }
        self.reuses = 0;
        let sides = &self.sides;
        let map = |s: usize| if shift { sides.shifted[s] } else { Some(s) };
        let active = self.prev_active.iter().filter_map(|&(s, dir)| map(s).map(|t| (t, dir)));
        let saturated = self.prev_saturated.iter().filter_map(|&s| map(s));
        self.it
            .reset_warm(&self.sides, &self.tick, &self.settings, active, saturated);
    }

    fn remember(&mut self) {
        self.holds_prev = true;
        self.prev_active.clear();
        self.prev_saturated.clear();
        for (&s, &dir) in self.it.act.iter().zip(&self.it.dir) {
            self.prev_active.push((s, dir));
        }
        for (s, st) in self.it.state.iter().enumerate() {
            if *st == SideState::Saturated {
                self.prev_saturated.push(s);
            }
        }
    }
}

impl QpBackend for DualActiveSet {
    fn name(&self) -> &'static str {
        "dual-active-set"
    }

    fn reset(&mut self) {
        DualActiveSet::reset(self);
    }

    fn solve(&mut self, qp: &OcpQp) -> SolveInfo {
        if !per_tick_data_ok(qp, &self.sides.dims) {
            return self.fail(QpStatus::NumericalError);
        }
        if !self.tick.fill(&self.cond, &self.sides, qp) {
            return self.fail(QpStatus::NumericalError);
        }
        self.start();
        self.holds_prev = false;
        let outcome = self.it.run(qp, &self.sides, &self.tick, &self.settings);
        let status = match outcome {
            Outcome::Optimal => {
                // Exact solve on the final working set (removes incremental drift).
                self.it.equality_solve(&self.sides, &self.tick);
                self.it.primal(qp, &self.sides, &self.tick);
                // The unconstrained optimum, feasible as it is (also when a warm start
                // was tried and fully dropped): the same status as the fast path.
                let untouched =
                    self.it.iterations == 0 && self.it.act.is_empty() && !self.it.state.contains(&SideState::Saturated);
                if untouched {
                    QpStatus::FastPath
                } else {
                    QpStatus::Solved
                }
            }
            Outcome::Infeasible => QpStatus::PrimalInfeasible,
            Outcome::MaxIterations => QpStatus::MaxIterations,
        };
        self.inputs.copy_from(&self.it.inputs);
        self.states.copy_from(&self.it.states);
        if self.inputs.iter().any(|v| !v.is_finite()) || self.states.iter().any(|v| !v.is_finite()) {
            self.reset();
            return self.fail(QpStatus::NumericalError);
        }
        if status.is_optimal() {
            self.remember();
        }
        self.info = SolveInfo {
            status,
            iterations: self.it.iterations,
            objective: objective(qp, self.states.as_slice(), self.inputs.as_slice()),
            primal_residual: max_violation(qp, self.states.as_slice(), self.inputs.as_slice(), &mut self.scratch),
        };
        self.info
    }

    fn inputs(&self) -> &DMatrix<f64> {
        &self.inputs
    }

    fn states(&self) -> &DMatrix<f64> {
        &self.states
    }
}
