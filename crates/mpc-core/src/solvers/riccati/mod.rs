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
//! and the IPM runs. Its slacks start at max(h(z), 0.1) and duals at 0.1 / t; soft rows
//! start dual-feasible (λ_l + λ_u + λ_v = ρ) with v = 0.1.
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

// Small dense kernels read best as index loops over the math's subscripts.
#![allow(clippy::needless_range_loop)]

use nalgebra::DMatrix;

use crate::problem::checks::{self as common, OcpSetupError};
use crate::problem::ocp_qp::{OcpDims, OcpQp};
use crate::solvers::backend::{QpBackend, QpStatus, SolveInfo, SolveProgress};

mod active_set;
mod dual_start;

// ---------------------------------------------------------------------------------------
// Settings
// ---------------------------------------------------------------------------------------

/// Settings of [`RiccatiIpm`]. Plain struct, defaults from [`Default`], by-value builders.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IpmSettings {
    /// Newton iterations before stopping with `MaxIterations` (default 50; the LIPM
    /// instances converge in 6–20).
    pub max_iter: u32,
    /// Primal tolerance: largest dynamics or inequality residual (∞-norm), relative to
    /// 1 + max(|x0|, |finite bounds|, |x|, |D x + E u|) (default 1e-10).
    pub tol_primal: f64,
    /// Dual tolerance: largest stationarity residual (∞-norm), relative to
    /// 1 + max(|q_lin|, |r_lin|, ρ, |∇J(z)|, |λ|, |π|) (default 1e-10).
    pub tol_dual: f64,
    /// Complementarity tolerance: the mean μ = Σ t_j λ_j / m must be at most
    /// `tol_comp` · (1 + primal scale) · (1 + dual scale), the scales being those of
    /// `tol_primal` and `tol_dual` taken from the data (default 1e-16, i.e. ~1e-15 for the
    /// LIPM at N = 250 and ~1e-11 for a 100 s plan whose positions reach 75 m).
    ///
    /// Much tighter than the residual tolerances on purpose. With R/Q = 1e-6 the objective
    /// is very flat along some input directions, and a weakly active constraint (the end
    /// of an active arc, λ and t both small) converges like √μ, so a duality gap m μ of
    /// 1e-10 still leaves ~1e-4 relative error in u. This default costs one or two more
    /// iterations than 1e-12 would and brings u within ~1e-8 of the exact active-set
    /// solution on the LIPM instances of the tests.
    pub tol_comp: f64,
    /// Smallest initial slack t_j (HPIPM's `thr0`), in the units of the rows (default 0.1:
    /// COP bounds are ~0.1 m from their reference).
    pub init_slack: f64,
    /// Initial duals λ_j = `init_mu` / t_j (HPIPM's `mu0`; default 0.1, which with the
    /// unconstrained start gave the fewest iterations on the LIPM instances: 1.0 costs
    /// about one more iteration, 0.01 is faster on average but slower in the worst case).
    pub init_mu: f64,
    /// Fraction of the step to the boundary that is taken, τ in (0, 1) (default 0.995).
    pub step_fraction: f64,
    /// Infeasibility tolerance (default 1e-8). The iterate is a certificate of primal
    /// infeasibility when, normalised by Λ = max(|λ|∞, |π|∞) ≥ `infeas_min_dual`, its
    /// multipliers annihilate the constraint matrix (|Gᵀλ − Mᵀπ|∞ / Λ ≤ `tol_infeas`) and
    /// separate the bounds (the Farkas value  πᵀ(dynamics residual) − Σ λ_j h_j(z), over Λ,
    /// exceeds `tol_infeas` · (1 + primal scale)). For a feasible problem that value is ≤ 0
    /// up to the homogeneous residual, so this only fires when the duals diverge along a
    /// ray that no feasible point can satisfy.
    pub tol_infeas: f64,
    /// Smallest Λ for the certificate test, relative to 1 + dual scale (default 1e6).
    pub infeas_min_dual: f64,
    /// When the iteration cannot continue (a failed factorisation or a vanishing step once
    /// the Riccati recursion runs out of precision at very small μ, no progress for 5
    /// iterations, or the iteration limit), the best iterate is returned; it counts as
    /// `Solved` if it meets every tolerance multiplied by this factor (default 1e3;
    /// Clarabel's `AlmostSolved` plays the same role). Set it to 1 for strict reports.
    pub reduced_tol_factor: f64,
    /// Start from the unconstrained optimum (the dynamics-only QP, one extra Riccati
    /// factorisation and solve) instead of zero (default true). When that optimum already
    /// satisfies every row it is the solution, and the solve returns `FastPath` after 0
    /// iterations. Ignored when a warm start applies.
    pub unconstrained_start: bool,
    /// Start from the previous solve's primal solution (states and inputs) when that solve
    /// ended Solved, FastPath or MaxIterations; slacks and duals are re-initialised from it
    /// as in a cold start (default false). Only useful when consecutive problems are close.
    pub warm_start: bool,
    /// Before iterating, try the last solved QP's active set shifted one stage on per
    /// tick since (module `active_set`; default true). Consecutive MPC ticks share most of their active
    /// set, so a constrained tick after a constrained tick is usually solved by one or
    /// two equality-constrained Riccati solves instead of ~10 IPM iterations.
    pub warm_active_set: bool,
    /// When the unconstrained optimum violates rows and no warm guess applies (or it
    /// failed), first try the dual active-set start (module `dual_start`; default true):
    /// with few active rows, as after a moderate push, it solves the QP in that many
    /// Riccati vector passes instead of ~10 IPM iterations. QPs with soft rows, or whose
    /// active set grows past 16 sides, go to the IPM.
    pub dual_start: bool,
}

impl Default for IpmSettings {
    fn default() -> Self {
        Self {
            max_iter: 50,
            tol_primal: 1e-10,
            tol_dual: 1e-10,
            tol_comp: 1e-16,
            init_slack: 0.1,
            init_mu: 0.1,
            step_fraction: 0.995,
            tol_infeas: 1e-8,
            infeas_min_dual: 1e6,
            reduced_tol_factor: 1e3,
            unconstrained_start: true,
            warm_start: false,
            warm_active_set: true,
            dual_start: true,
        }
    }
}

impl IpmSettings {
    pub fn max_iter(mut self, v: u32) -> Self {
        self.max_iter = v;
        self
    }
    pub fn tol_primal(mut self, v: f64) -> Self {
        self.tol_primal = v;
        self
    }
    pub fn tol_dual(mut self, v: f64) -> Self {
        self.tol_dual = v;
        self
    }
    pub fn tol_comp(mut self, v: f64) -> Self {
        self.tol_comp = v;
        self
    }
    /// Sets `tol_primal` and `tol_dual` at once (`tol_comp` is separate, see its docs).
    pub fn tolerance(self, v: f64) -> Self {
        self.tol_primal(v).tol_dual(v)
    }
    pub fn init_slack(mut self, v: f64) -> Self {
        self.init_slack = v;
        self
    }
    pub fn init_mu(mut self, v: f64) -> Self {
        self.init_mu = v;
        self
    }
    pub fn step_fraction(mut self, v: f64) -> Self {
        self.step_fraction = v;
        self
    }
    pub fn tol_infeas(mut self, v: f64) -> Self {
        self.tol_infeas = v;
        self
    }
    pub fn infeas_min_dual(mut self, v: f64) -> Self {
        self.infeas_min_dual = v;
        self
    }
    pub fn reduced_tol_factor(mut self, v: f64) -> Self {
        self.reduced_tol_factor = v;
        self
    }
    pub fn unconstrained_start(mut self, v: bool) -> Self {
        self.unconstrained_start = v;
        self
    }
    pub fn warm_start(mut self, v: bool) -> Self {
        self.warm_start = v;
        self
    }
    pub fn warm_active_set(mut self, v: bool) -> Self {
        self.warm_active_set = v;
        self
    }
    pub fn dual_start(mut self, v: bool) -> Self {
        self.dual_start = v;
        self
    }

    /// Checks ranges: tolerances, `init_slack`, `init_mu`, `infeas_min_dual` finite and > 0,
    /// `reduced_tol_factor` finite and ≥ 1, `step_fraction` in (0, 1), `max_iter` ≥ 1.
    pub fn validate(&self) -> Result<(), OcpSetupError> {
        let positive = [
            ("tol_primal", self.tol_primal),
            ("tol_dual", self.tol_dual),
            ("tol_comp", self.tol_comp),
            ("init_slack", self.init_slack),
            ("init_mu", self.init_mu),
            ("tol_infeas", self.tol_infeas),
            ("infeas_min_dual", self.infeas_min_dual),
            ("reduced_tol_factor", self.reduced_tol_factor),
        ];
        for (name, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(OcpSetupError::BadSetting {
                    name,
                    value,
                    reason: "must be finite and > 0",
                });
            }
        }
        if self.reduced_tol_factor < 1.0 {
            return Err(OcpSetupError::BadSetting {
                name: "reduced_tol_factor",
                value: self.reduced_tol_factor,
                reason: "must be >= 1",
            });
        }
        if !(self.step_fraction > 0.0 && self.step_fraction < 1.0) {
            return Err(OcpSetupError::BadSetting {
                name: "step_fraction",
                value: self.step_fraction,
                reason: "must lie in (0, 1)",
            });
        }
        if self.max_iter == 0 {
            return Err(OcpSetupError::BadSetting {
                name: "max_iter",
                value: 0.0,
                reason: "must be >= 1",
            });
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------
// Sizes: compile-time for the common cases, run-time otherwise
// ---------------------------------------------------------------------------------------

trait Sz: Copy {
    fn nx(self) -> usize;
    fn nu(self) -> usize;
}

#[derive(Clone, Copy)]
struct Fixed<const NX: usize, const NU: usize>;

impl<const NX: usize, const NU: usize> Sz for Fixed<NX, NU> {
    #[inline(always)]
    fn nx(self) -> usize {
        NX
    }
    #[inline(always)]
    fn nu(self) -> usize {
        NU
    }
}

#[derive(Clone, Copy)]
struct Dyn {
    nx: usize,
    nu: usize,
}

impl Sz for Dyn {
    #[inline(always)]
    fn nx(self) -> usize {
        self.nx
    }
    #[inline(always)]
    fn nu(self) -> usize {
        self.nu
    }
}

// ---------------------------------------------------------------------------------------
// Row flags
// ---------------------------------------------------------------------------------------

/// Iterations without a better iterate after which a nearly converged solve stops.
const STALL_ITERS: u32 = 5;

/// Primal-dual active-set corrections of the warm guess before the IPM takes over
/// (module `active_set`).
const WARM_CORRECTIONS: usize = 3;

/// Ticks of the controller's fast path after which the last active set is no longer
/// tried as a guess (`QpBackend::skip_tick`). A constrained tick after a quiet stretch is
/// a new push, whose active set the old one rarely is: on the strong-push replay the
/// guesses 11 and 15 ticks old were rejected after four solves (~170 µs) every time. The
/// humanoid's lateral QPs, which alternate with fast-path ticks, keep theirs (1–2 old).
const MAX_GUESS_AGE: usize = 4;

/// Small per-stage vectors up to this size are kept on the stack (see `solve_step`).
const LOC: usize = 8;

/// Lower side finite.
const LO: u8 = 1;
/// Upper side finite.
const UP: u8 = 2;
/// Soft row with at least one finite side: has a violation variable v.
const SOFT: u8 = 4;

// ---------------------------------------------------------------------------------------
// Constant data and workspace
// ---------------------------------------------------------------------------------------

/// The constant matrices, copied at `new` (column-major; constraint rows row-major).
#[derive(Debug, Clone)]
struct Model {
    nx: usize,
    nu: usize,
    n: usize,
    ng: usize,
    ngt: usize,
    a: Vec<f64>,
    b: Vec<f64>,
    q: Vec<f64>,
    s: Vec<f64>,
    r: Vec<f64>,
    qn: Vec<f64>,
    /// D row-major: row i at i·nx.
    drow: Vec<f64>,
    /// E row-major: row i at i·nu.
    erow: Vec<f64>,
    /// D_N row-major.
    dnrow: Vec<f64>,
    /// Whether stage row i has a nonzero E row (state-only rows skip the input terms).
    has_e: Vec<bool>,
    /// Soft weight of every row of the horizon (stage rows, then terminal rows).
    rho: Vec<f64>,
    rho_max: f64,
    /// 1 + the largest |entry| of Q, R and Q_N (the active-set solves' penalty scale).
    hessian_scale: f64,
    /// The factorisation with no row weights (see `restore_unconstrained`); None while
    /// `new` computes it.
    free: Option<Factors>,
}

/// A Riccati factorisation: P_k, K_k, the LDLᵀ factors of Q_uu and their 1 / D.
#[derive(Debug, Clone)]
struct Factors {
    pm: Vec<f64>,
    km: Vec<f64>,
    lm: Vec<f64>,
    dinv: Vec<f64>,
}

/// Every per-solve buffer.
#[derive(Debug, Clone)]
struct Work {
    // Iterate, and the best iterate so far.
    x: Vec<f64>,
    u: Vec<f64>,
    xb: Vec<f64>,
    ub: Vec<f64>,
    pi: Vec<f64>,
    // Gradient of J at the iterate, dynamics residual.
    gx: Vec<f64>,
    gu: Vec<f64>,
    bres: Vec<f64>,
    // Step.
    dx: Vec<f64>,
    du: Vec<f64>,
    dpi: Vec<f64>,
    // Riccati factorisation and vector pass.
    pm: Vec<f64>,
    km: Vec<f64>,
    lm: Vec<f64>,
    /// 1 / D of each stage's LDLᵀ of Q_uu.
    dinv: Vec<f64>,
    pv: Vec<f64>,
    kv: Vec<f64>,
    /// Stages from this one on hold `Model::free`'s factors (n + 1: none).
    free_from: usize,
    // Small temporaries.
    hxx: Vec<f64>,
    gub: Vec<f64>,
    pa: Vec<f64>,
    pb: Vec<f64>,
    quu: Vec<f64>,
    qux: Vec<f64>,
    qxx: Vec<f64>,
    y: Vec<f64>,
    qx: Vec<f64>,
    qu: Vec<f64>,
    // Rows (stage rows k·ng + i, then terminal rows N·ng + i).
    lo: Vec<f64>,
    up: Vec<f64>,
    flag: Vec<u8>,
    g: Vec<f64>,
    dg: Vec<f64>,
    tl: Vec<f64>,
    tu: Vec<f64>,
    ll: Vec<f64>,
    lu: Vec<f64>,
    v: Vec<f64>,
    lv: Vec<f64>,
    rpl: Vec<f64>,
    rpu: Vec<f64>,
    wl: Vec<f64>,
    wu: Vec<f64>,
    wv: Vec<f64>,
    /// 1 / t_l, 1 / t_u, 1 / v of the current iterate.
    itl: Vec<f64>,
    itu: Vec<f64>,
    iv: Vec<f64>,
    /// 1 / (W_l + W_u + W_v) of soft rows.
    sinv: Vec<f64>,
    wagg: Vec<f64>,
    cagg: Vec<f64>,
    delta: Vec<f64>,
    dtl: Vec<f64>,
    dtu: Vec<f64>,
    dll: Vec<f64>,
    dlu: Vec<f64>,
    dv: Vec<f64>,
    dlv: Vec<f64>,
    // The guessed active set (module `active_set`) and the rows' targets.
    act: Vec<u8>,
    /// The active set of the last solve that ended Solved (for the next one's guess).
    act_last: Vec<u8>,
    have_active_set: bool,
    /// Ticks skipped since `act_last`'s solve (`QpBackend::skip_tick`).
    skipped: usize,
    /// Whether `act` is the active set of the current point (an accepted guess).
    act_valid: bool,
    target: Vec<f64>,
    /// The dual start's buffers (module `dual_start`).
    dual: dual_start::DualWork,
    // Number of complementarity pairs of this solve.
    m: usize,
}

fn zeros(n: usize) -> Vec<f64> {
    vec![0.0; n]
}

impl Work {
    fn new(d: &OcpDims) -> Self {
        let OcpDims {
            nx,
            nu,
            n,
            ng,
            ng_terminal,
        } = *d;
        let nr = n * ng + ng_terminal;
        Self {
            x: zeros((n + 1) * nx),
            u: zeros(n * nu),
            xb: zeros((n + 1) * nx),
            ub: zeros(n * nu),
            pi: zeros((n + 1) * nx),
            gx: zeros((n + 1) * nx),
            gu: zeros(n * nu),
            bres: zeros(n * nx),
            dx: zeros((n + 1) * nx),
            du: zeros(n * nu),
            dpi: zeros((n + 1) * nx),
            pm: zeros((n + 1) * nx * nx),
            km: zeros(n * nu * nx),
            lm: zeros(n * nu * nu),
            dinv: zeros(n * nu),
            pv: zeros((n + 1) * nx),
            kv: zeros(n * nu),
            free_from: n + 1,
            hxx: zeros(nx * nx),
            gub: zeros(nu),
            pa: zeros(nx * nx),
            pb: zeros(nx * nu),
            quu: zeros(nu * nu),
            qux: zeros(nu * nx),
            qxx: zeros(nx * nx),
            y: zeros(nx),
            qx: zeros(nx),
            qu: zeros(nu),
            lo: zeros(nr),
            up: zeros(nr),
            flag: vec![0; nr],
            g: zeros(nr),
            dg: zeros(nr),
            tl: zeros(nr),
            tu: zeros(nr),
            ll: zeros(nr),
            lu: zeros(nr),
            v: zeros(nr),
            lv: zeros(nr),
            rpl: zeros(nr),
            rpu: zeros(nr),
            wl: zeros(nr),
            wu: zeros(nr),
            wv: zeros(nr),
            itl: zeros(nr),
            itu: zeros(nr),
            iv: zeros(nr),
            sinv: zeros(nr),
            wagg: zeros(nr),
            cagg: zeros(nr),
            delta: zeros(nr),
            dtl: zeros(nr),
            dtu: zeros(nr),
            dll: zeros(nr),
            dlu: zeros(nr),
            dv: zeros(nr),
            dlv: zeros(nr),
            act: vec![active_set::FREE; nr],
            act_last: vec![active_set::FREE; nr],
            have_active_set: false,
            skipped: 0,
            act_valid: false,
            target: zeros(nr),
            dual: dual_start::DualWork::new(nr),
            m: 0,
        }
    }
}

/// Residual norms of an iterate.
#[derive(Debug, Clone, Copy, Default)]
struct Residuals {
    primal: f64,
    dual: f64,
    mu: f64,
    /// Farkas value over Λ, and homogeneous residual over Λ, and Λ itself.
    farkas: f64,
    homog: f64,
    dual_norm: f64,
    /// Largest |x|, |g| and largest |∇J| of the iterate (for the relative tolerances).
    primal_norm: f64,
    grad_norm: f64,
}

// ---------------------------------------------------------------------------------------
// Small dense kernels (column-major)
// ---------------------------------------------------------------------------------------

#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut s = 0.0;
    for i in 0..a.len() {
        s += a[i] * b[i];
    }
    s
}

/// out = M x for M `rows × cols` column-major.
#[inline(always)]
fn gemv(m: &[f64], rows: usize, cols: usize, x: &[f64], out: &mut [f64]) {
    let out = &mut out[..rows];
    out.fill(0.0);
    for j in 0..cols {
        let c = &m[j * rows..(j + 1) * rows];
        let xj = x[j];
        for i in 0..rows {
            out[i] += c[i] * xj;
        }
    }
}

/// out += M x.
#[inline(always)]
fn gemv_add(m: &[f64], rows: usize, cols: usize, x: &[f64], out: &mut [f64]) {
    let out = &mut out[..rows];
    for j in 0..cols {
        let c = &m[j * rows..(j + 1) * rows];
        let xj = x[j];
        for i in 0..rows {
            out[i] += c[i] * xj;
        }
    }
}

/// out += Mᵀ x for M `rows × cols` column-major (out has `cols` entries).
#[inline(always)]
fn gemv_t_add(m: &[f64], rows: usize, cols: usize, x: &[f64], out: &mut [f64]) {
    let x = &x[..rows];
    for j in 0..cols {
        out[j] += dot(&m[j * rows..(j + 1) * rows], x);
    }
}

/// In-place LDLᵀ of an n × n column-major symmetric matrix: D on the diagonal, the unit
/// lower factor below it, 1/D into `dinv`. False unless every pivot is finite and > 0.
#[inline(always)]
fn ldl(a: &mut [f64], n: usize, dinv: &mut [f64]) -> bool {
    for j in 0..n {
        let mut d = a[j + j * n];
        for l in 0..j {
            d -= a[j + l * n] * a[j + l * n] * a[l + l * n];
        }
        // Also rejects NaN.
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        a[j + j * n] = d;
        let di = 1.0 / d;
        dinv[j] = di;
        for i in j + 1..n {
            let mut s = a[i + j * n];
            for l in 0..j {
                s -= a[i + l * n] * a[j + l * n] * a[l + l * n];
            }
            a[i + j * n] = s * di;
        }
    }
    true
}

/// x ← L⁻¹ x for the unit lower factor of [`ldl`].
#[inline(always)]
fn unit_lower_solve(l: &[f64], n: usize, x: &mut [f64]) {
    for i in 1..n {
        let mut s = x[i];
        for j in 0..i {
            s -= l[i + j * n] * x[j];
        }
        x[i] = s;
    }
}

/// x ← L⁻ᵀ x for the unit lower factor of [`ldl`].
#[inline(always)]
fn unit_upper_solve(l: &[f64], n: usize, x: &mut [f64]) {
    for i in (0..n.saturating_sub(1)).rev() {
        let mut s = x[i];
        for j in i + 1..n {
            s -= l[j + i * n] * x[j];
        }
        x[i] = s;
    }
}

/// k = −Q_uu⁻¹ q_u with stage k's LDLᵀ factors of Q_uu (`l`, and `dinv` = 1 / D): the
/// feed-forward term of the Riccati vector pass.
#[inline(always)]
fn feedforward(l: &[f64], dinv: &[f64], qu: &[f64], kv: &mut [f64]) {
    let nu = kv.len();
    for j in 0..nu {
        kv[j] = -qu[j];
    }
    unit_lower_solve(l, nu, kv);
    for j in 0..nu {
        kv[j] *= dinv[j];
    }
    unit_upper_solve(l, nu, kv);
}

/// x += Δx, u += Δu: the full primal step of the last `solve_step`.
fn add_primal_step(w: &mut Work) {
    for (x, d) in w.x.iter_mut().zip(&w.dx) {
        *x += d;
    }
    for (u, d) in w.u.iter_mut().zip(&w.du) {
        *u += d;
    }
}

/// max(acc, |v|) as one `maxsd` (NaN in v is skipped: callers keep a NaN sentinel).
#[inline(always)]
fn amax(acc: f64, v: f64) -> f64 {
    let a = v.abs();
    if a > acc {
        a
    } else {
        acc
    }
}

/// max(acc, v), NaN in v skipped.
#[inline(always)]
fn fmax(acc: f64, v: f64) -> f64 {
    if v > acc {
        v
    } else {
        acc
    }
}

/// Running minimum of the step to the boundary: α, or −t/Δt if t + α Δt < 0 (divides
/// only when the bound improves).
#[inline(always)]
fn ratio(alpha: f64, t: f64, dt: f64) -> f64 {
    if t + alpha * dt < 0.0 {
        -t / dt
    } else {
        alpha
    }
}

// ---------------------------------------------------------------------------------------
// The solver
// ---------------------------------------------------------------------------------------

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

/// The path of a solve that ended in `cold_start`.
fn cold_path(status: QpStatus) -> SolvePath {
    match status {
        QpStatus::FastPath => SolvePath::Unconstrained,
        QpStatus::Solved => SolvePath::DualStart,
        _ => SolvePath::NoStart,
    }
}

/// What the iteration carries from one Newton iteration to the next, besides `Work`.
#[derive(Debug, Clone, Copy)]
struct Run {
    pscale: f64,
    dscale: f64,
    comp_tol: f64,
    best: f64,
    since_best: u32,
    iterations: u32,
    /// The warm active set's attempt, before the IPM proper (None: the IPM runs).
    warm: Option<WarmAttempt>,
}

/// The warm active set's attempt in progress (module `active_set`): its tolerances and the
/// equality-constrained solves made so far. Each solve counts as one iteration of a
/// slice's budget.
#[derive(Debug, Clone, Copy)]
struct WarmAttempt {
    tol: active_set::Tolerances,
    solves: u32,
}

/// Runs `$body` with `$sz` bound to the monomorphised size of `$dims` (module docs, Speed).
macro_rules! with_size {
    ($dims:expr, $sz:ident => $body:expr) => {
        match ($dims.nx, $dims.nu) {
            (2, 1) => {
                let $sz = Fixed::<2, 1>;
                $body
            }
            (3, 1) => {
                let $sz = Fixed::<3, 1>;
                $body
            }
            (4, 1) => {
                let $sz = Fixed::<4, 1>;
                $body
            }
            (5, 1) => {
                let $sz = Fixed::<5, 1>;
                $body
            }
            (6, 1) => {
                let $sz = Fixed::<6, 1>;
                $body
            }
            (nx, nu) => {
                let $sz = Dyn { nx, nu };
                $body
            }
        }
    };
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

    /// Replaces the settings (all fields may change between solves).
    pub fn update_settings(&mut self, settings: IpmSettings) -> Result<(), OcpSetupError> {
        settings.validate()?;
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
        self.info = SolveInfo {
            status,
            iterations: 0,
            objective: f64::NAN,
            primal_residual: f64::NAN,
        };
        self.info
    }

    /// Everything before the first Newton iteration: loads the per-tick data, detects
    /// trivial infeasibility, takes the unconstrained start (and the fast path) and sets
    /// the rows' slacks and duals. `Some` when the solve already ended.
    fn begin_sized<S: Sz>(&mut self, sz: S, qp: &OcpQp) -> Option<SolveInfo> {
        self.run = None;
        self.work.act_valid = false;
        let st = self.settings;
        let m = &self.model;
        let w = &mut self.work;
        let warm = st.warm_start && self.have_solution;
        let (pscale, dscale) = load(m, w, qp);
        if trivially_infeasible(m, w, qp) {
            // Still return a finite point: the cold start.
            init_primal(m, w, qp, false);
            self.path = SolvePath::NoStart;
            return Some(self.finish_with(qp, QpStatus::PrimalInfeasible, 0));
        }
        init_primal(m, w, qp, warm);
        let mut attempt = None;
        if !warm && st.unconstrained_start {
            if st.warm_active_set
                && w.have_active_set
                && w.skipped < MAX_GUESS_AGE
                && active_set::guess_shifted(w, m.ng, m.n, 1 + w.skipped)
            {
                // The last solve's active set one stage on per tick since (module
                // `active_set`): after the
                // first tick of a constrained stretch it is usually right, or a
                // correction or two away, and then no IPM iteration runs. Tried from
                // the initial point (a Newton step of a QP is exact from anywhere), so a
                // success costs no unconstrained step either; its solves run in
                // `iterate_sized`, within the slices' budget.
                let res = start_terms(sz, m, w, qp);
                let (primal, dual) = tolerances(&st, pscale, dscale, &res);
                attempt = Some(WarmAttempt {
                    tol: active_set::Tolerances { primal, dual },
                    solves: 0,
                });
            } else if let Err((status, steps)) = cold_start(sz, m, w, qp, &st, (pscale, dscale)) {
                self.path = cold_path(status);
                return Some(self.finish_with(qp, status, steps));
            }
        } else {
            init_rows(sz, m, w, &st);
        }
        self.run = Some(Run {
            pscale,
            dscale,
            // Complementarity target in the problem's units (t ~ row magnitudes, λ ~ costs).
            comp_tol: st.tol_comp * pscale * dscale,
            best: f64::INFINITY,
            since_best: 0,
            iterations: 0,
            warm: attempt,
        });
        None
    }

    /// One whole solve with the kernels of `sz` (tests compare the kernels).
    #[cfg(test)]
    fn solve_sized<S: Sz>(&mut self, sz: S, qp: &OcpQp) -> SolveInfo {
        match self.begin_sized(sz, qp) {
            Some(info) => info,
            None => self.iterate_sized(sz, qp, u32::MAX).unwrap_or(self.info),
        }
    }

    /// At most `max_steps` Newton iterations of the solve in progress; `Some` when it
    /// ended. Stopping between iterations and calling again gives the same iterates as
    /// one uninterrupted loop: everything carried over lives in `Run` and `Work`.
    fn iterate_sized<S: Sz>(&mut self, sz: S, qp: &OcpQp, max_steps: u32) -> Option<SolveInfo> {
        let Some(mut run) = self.run else {
            return Some(self.info);
        };
        let st = self.settings;
        let m = &self.model;
        let w = &mut self.work;
        let comp_tol = run.comp_tol;

        // The best iterate so far (by `merit`, the largest residual over its tolerance) is
        // kept in xb/ub: when the iteration cannot continue (failed factorisation, no step,
        // non-finite values, stall, iteration limit) it is what is returned, as Solved if
        // it meets every tolerance times `reduced_tol_factor`.
        let mut status = QpStatus::MaxIterations;
        let mut stopped = false;
        let mut steps = 0u32;
        loop {
            if steps == max_steps {
                self.run = Some(run);
                return None;
            }
            if let Some(mut attempt) = run.warm {
                // One solve of the warm active set (module `active_set`).
                steps += 1;
                attempt.solves += 1;
                match active_set::active_set_step(sz, m, w, attempt.tol) {
                    active_set::Step::Accepted => {
                        w.act_valid = true;
                        self.run = None;
                        // Every guessed row corrected away: the unconstrained optimum.
                        let (status, iterations, path) = if w.act.iter().all(|&a| a == active_set::FREE) {
                            (QpStatus::FastPath, 0, SolvePath::Unconstrained)
                        } else {
                            (QpStatus::Solved, attempt.solves, SolvePath::WarmActiveSet)
                        };
                        self.path = path;
                        return Some(self.finish_with(qp, status, iterations));
                    }
                    active_set::Step::Corrected if attempt.solves as usize <= WARM_CORRECTIONS => {
                        run.warm = Some(attempt);
                    }
                    _ => {
                        // Rejected: the cold start, from the initial point again.
                        run.warm = None;
                        init_primal(m, w, qp, false);
                        if let Err((status, steps)) = cold_start(sz, m, w, qp, &st, (run.pscale, run.dscale)) {
                            self.run = None;
                            self.path = cold_path(status);
                            return Some(self.finish_with(qp, status, attempt.solves + steps));
                        }
                    }
                }
                continue;
            }
            let res = residuals(sz, m, w, qp);
            if !(res.primal.is_finite() && res.dual.is_finite() && res.mu.is_finite()) {
                stopped = true;
                break;
            }
            let (ptol, dtol) = tolerances(&st, run.pscale, run.dscale, &res);
            let merit = (res.primal / ptol).max(res.dual / dtol).max(res.mu / comp_tol);
            if merit <= 1.0 {
                status = QpStatus::Solved;
                run.best = merit;
                w.xb.copy_from_slice(&w.x);
                w.ub.copy_from_slice(&w.u);
                break;
            }
            if merit < run.best {
                run.best = merit;
                run.since_best = 0;
                w.xb.copy_from_slice(&w.x);
                w.ub.copy_from_slice(&w.u);
            } else {
                run.since_best += 1;
            }
            if res.primal > ptol
                && res.dual_norm >= st.infeas_min_dual * run.dscale
                && res.homog <= st.tol_infeas
                && res.farkas > st.tol_infeas * run.pscale
            {
                status = QpStatus::PrimalInfeasible;
                break;
            }
            if run.iterations >= st.max_iter {
                break;
            }
            if run.since_best >= STALL_ITERS && run.best <= st.reduced_tol_factor {
                stopped = true;
                break;
            }
            run.iterations += 1;
            steps += 1;
            // Factorise with the weights set by `residuals`.
            if !factor(sz, m, w) {
                stopped = true;
                break;
            }
            // Predictor (affine-scaling) direction; its row terms were set by `residuals`.
            // Without rows it is the step, π's included.
            solve_step(sz, m, w, w.m == 0);
            let mu = res.mu;
            let mut scan = row_deltas(w, None, 1.0);
            if w.m > 0 {
                // Centring σ = (μ_aff / μ)³ (Mehrotra), then the corrector with the
                // second-order term.
                let a = scan.alpha;
                let comp = mu * w.m as f64;
                let mu_aff = ((comp + a * scan.s1 + a * a * scan.s2) / w.m as f64).max(0.0);
                // Never aim below a tenth of the tolerance: beyond it W = λ/t only grows
                // and the Riccati step loses accuracy.
                let smu = if mu > 0.0 {
                    ((mu_aff / mu).powi(3).min(1.0) * mu).max(0.1 * comp_tol)
                } else {
                    0.0
                };
                row_rhs_corrector(m, w, smu);
                solve_step(sz, m, w, true);
                // Fraction to the boundary: τ = max(step_fraction, 1 − μ) (IPOPT's rule),
                // so the last iterations are not held to a 1/(1 − τ) reduction of μ.
                let tau = st.step_fraction.max(1.0 - mu);
                scan = row_deltas(w, Some(smu), 1.0 / tau);
                scan.alpha *= tau;
            }
            let alpha = scan.alpha.min(1.0);
            if alpha.is_nan() || alpha <= 0.0 {
                stopped = true;
                break;
            }
            take_step(w, alpha);
        }
        if status != QpStatus::PrimalInfeasible && run.best.is_finite() {
            // Return the best iterate (the current one when it converged).
            w.x.copy_from_slice(&w.xb);
            w.u.copy_from_slice(&w.ub);
            if status == QpStatus::MaxIterations || stopped {
                status = if run.best <= st.reduced_tol_factor {
                    QpStatus::Solved
                } else if stopped {
                    QpStatus::NumericalError
                } else {
                    QpStatus::MaxIterations
                };
            }
        } else if stopped && status != QpStatus::PrimalInfeasible {
            status = QpStatus::NumericalError;
        }
        self.run = None;
        self.path = SolvePath::InteriorPoint;
        Some(self.finish_with(qp, status, run.iterations))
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

// ---------------------------------------------------------------------------------------
// Algorithm pieces (free functions over Model and Work, to keep borrows simple)
// ---------------------------------------------------------------------------------------

/// Copies bounds and row flags from `qp`; returns the primal and dual scales
/// (1 + max(|x0|, |finite bounds|), 1 + max(|q_lin|, |r_lin|, ρ)).
fn load(m: &Model, w: &mut Work, qp: &OcpQp) -> (f64, f64) {
    let (n, ng, ngt) = (m.n, m.ng, m.ngt);
    let lo = qp.lower.as_slice();
    let up = qp.upper.as_slice();
    w.lo[..n * ng].copy_from_slice(lo);
    w.up[..n * ng].copy_from_slice(up);
    w.lo[n * ng..].copy_from_slice(qp.lower_terminal.as_slice());
    w.up[n * ng..].copy_from_slice(qp.upper_terminal.as_slice());
    let mut pscale = qp.x0.amax();
    let mut count = 0;
    for r in 0..n * ng + ngt {
        let mut f = 0;
        if w.lo[r].is_finite() {
            f |= LO;
            pscale = pscale.max(w.lo[r].abs());
            count += 1;
        }
        if w.up[r].is_finite() {
            f |= UP;
            pscale = pscale.max(w.up[r].abs());
            count += 1;
        }
        if f != 0 && m.rho[r] > 0.0 {
            f |= SOFT;
            count += 1;
        }
        w.flag[r] = f;
    }
    w.m = count;
    let dscale = qp.q_lin.amax().max(qp.r_lin.amax()).max(m.rho_max);
    (1.0 + pscale, 1.0 + dscale)
}

/// Hard rows that no point can satisfy: lower > upper, or a stage-0 row without input
/// coefficients whose constant D x0 lies outside its bounds.
fn trivially_infeasible(m: &Model, w: &Work, qp: &OcpQp) -> bool {
    let (nx, nu, ng) = (m.nx, m.nu, m.ng);
    for r in 0..w.flag.len() {
        if m.rho[r] == 0.0 && w.flag[r] & (LO | UP) == (LO | UP) && w.lo[r] > w.up[r] {
            return true;
        }
    }
    let x0 = qp.x0.as_slice();
    for i in 0..ng {
        if m.rho[i] > 0.0 || m.erow[i * nu..(i + 1) * nu].iter().any(|&e| e != 0.0) {
            continue;
        }
        let g = dot(&m.drow[i * nx..(i + 1) * nx], x0);
        if (w.flag[i] & LO != 0 && g < w.lo[i]) || (w.flag[i] & UP != 0 && g > w.up[i]) {
            return true;
        }
    }
    false
}

/// Initial primal point: the previous solution (warm) or zero inputs and states; x_0 = x0
/// either way; π = 0.
fn init_primal(m: &Model, w: &mut Work, qp: &OcpQp, warm: bool) {
    if !warm {
        w.x.fill(0.0);
        w.u.fill(0.0);
    }
    w.x[..m.nx].copy_from_slice(qp.x0.as_slice());
    w.pi.fill(0.0);
}

/// Replaces the primal iterate, the initial point of [`init_primal`], by the unconstrained
/// optimum (dynamics only): one Newton step with no rows, π's too when `duals` (the IPM
/// starts from it). The start point's terms, or None if the factorisation fails.
fn unconstrained_step<S: Sz>(sz: S, m: &Model, w: &mut Work, qp: &OcpQp, duals: bool) -> Option<Residuals> {
    let start = start_terms(sz, m, w, qp);
    w.wagg.fill(0.0);
    w.cagg.fill(0.0);
    if !factor(sz, m, w) {
        return None;
    }
    solve_step(sz, m, w, duals);
    add_primal_step(w);
    if duals {
        for (p, d) in w.pi.iter_mut().zip(&w.dpi) {
            *p += d;
        }
    }
    Some(start)
}

/// The IPM's absolute primal and dual tolerances at an iterate with residuals `res`.
fn tolerances(st: &IpmSettings, pscale: f64, dscale: f64, res: &Residuals) -> (f64, f64) {
    (
        st.tol_primal * pscale.max(1.0 + res.primal_norm),
        st.tol_dual * dscale.max(1.0 + res.grad_norm.max(res.dual_norm)),
    )
}

/// The IPM's own start from the current point: the unconstrained optimum, then the dual
/// start (module `dual_start`), then the rows' slacks and duals. `Err` with the status
/// and iterations the solve ends with right there: `FastPath` when that optimum
/// satisfies every row, `Solved` when the dual start found the solution,
/// `NumericalError` when the factorisation fails.
fn cold_start<S: Sz>(
    sz: S,
    m: &Model,
    w: &mut Work,
    qp: &OcpQp,
    st: &IpmSettings,
    scales: (f64, f64),
) -> Result<(), (QpStatus, u32)> {
    let Some(start) = unconstrained_step(sz, m, w, qp, true) else {
        return Err((QpStatus::NumericalError, 0));
    };
    if satisfies_rows(w) {
        // The unconstrained optimum is feasible, hence optimal (all λ = 0).
        return Err((QpStatus::FastPath, 0));
    }
    if st.dual_start {
        let (tol_primal, _) = tolerances(st, scales.0, scales.1, &start);
        if let Some(steps) = dual_start::solve(sz, m, w, qp, tol_primal) {
            return Err((QpStatus::Solved, steps));
        }
    }
    init_rows(sz, m, w, st);
    Ok(())
}

/// Whether the rows of the current iterate (g after `solve_step`: g + Δg) lie within
/// every finite bound, soft rows included.
fn satisfies_rows(w: &mut Work) -> bool {
    let mut ok = true;
    for r in 0..w.flag.len() {
        let g = w.g[r] + w.dg[r];
        w.g[r] = g;
        let f = w.flag[r];
        // NaN-safe: a NaN row value fails both tests.
        let below = g.is_nan() || g < w.lo[r];
        let above = g.is_nan() || g > w.up[r];
        if (f & LO != 0 && below) || (f & UP != 0 && above) {
            ok = false;
        }
    }
    ok
}

/// Row values g = D x + E u of the current iterate.
#[inline(always)]
fn row_values<S: Sz>(sz: S, m: &Model, x: &[f64], u: &[f64], g: &mut [f64]) {
    let (nx, nu, n, ng, ngt) = (sz.nx(), sz.nu(), m.n, m.ng, m.ngt);
    for k in 0..n {
        let xk = &x[k * nx..(k + 1) * nx];
        let uk = &u[k * nu..(k + 1) * nu];
        for i in 0..ng {
            g[k * ng + i] = dot(&m.drow[i * nx..(i + 1) * nx], xk) + dot(&m.erow[i * nu..(i + 1) * nu], uk);
        }
    }
    let xn = &x[n * nx..(n + 1) * nx];
    for i in 0..ngt {
        g[n * ng + i] = dot(&m.dnrow[i * nx..(i + 1) * nx], xn);
    }
}

/// Slacks t = max(h(z), thr0), violations v = max(violation, 0) + thr0, duals λ = μ0 / t.
fn init_rows<S: Sz>(sz: S, m: &Model, w: &mut Work, st: &IpmSettings) {
    row_values(sz, m, &w.x, &w.u, &mut w.g);
    let thr = st.init_slack;
    let mu0 = st.init_mu;
    for r in 0..w.flag.len() {
        let f = w.flag[r];
        let g = w.g[r];
        if f & LO != 0 {
            let h = g - w.lo[r];
            w.tl[r] = h.max(thr);
            w.ll[r] = mu0 / w.tl[r];
        } else {
            w.tl[r] = 1.0;
            w.ll[r] = 0.0;
        }
        if f & UP != 0 {
            let h = w.up[r] - g;
            w.tu[r] = h.max(thr);
            w.lu[r] = mu0 / w.tu[r];
        } else {
            w.tu[r] = 1.0;
            w.lu[r] = 0.0;
        }
        if f & SOFT != 0 {
            // Dual feasibility in v from the start: λ_l + λ_u + λ_v = ρ with λ_v ≥ ρ/2.
            // v = thr rather than the centred μ0 / λ_v (≈ 1e-4 for ρ = 1e3), whose
            // barrier makes v too stiff to grow where the row must end up violated
            // (50+ iterations instead of ~20 on pushed plans that are infeasible as hard).
            let rho = m.rho[r];
            let sum = w.ll[r] + w.lu[r];
            if sum > 0.5 * rho {
                let scale = 0.5 * rho / sum;
                w.ll[r] *= scale;
                w.lu[r] *= scale;
            }
            w.lv[r] = rho - w.ll[r] - w.lu[r];
            w.v[r] = (mu0 / w.lv[r]).max(thr);
        } else {
            w.lv[r] = 0.0;
            w.v[r] = 0.0;
        }
    }
}

/// Residuals of the current iterate; fills g, rpl, rpu, gx, gu, bres as by-products.
#[inline(never)]
fn residuals<S: Sz>(sz: S, m: &Model, w: &mut Work, qp: &OcpQp) -> Residuals {
    let (nx, nu, n, ng, ngt) = (sz.nx(), sz.nu(), m.n, m.ng, m.ngt);

    // Inequality residuals, complementarity, the λᵀh part of the Farkas value, |λ|; in
    // the same pass the weights of the next factorisation and the predictor's row terms
    // (ℓ_j = −W_j rp_j).
    let mut rp: f64 = 0.0;
    let mut rd: f64 = 0.0;
    let mut comp = 0.0;
    let mut lam_h = 0.0;
    let mut lam_max: f64 = 0.0;
    let mut homog: f64 = 0.0;
    let ql = qp.q_lin.as_slice();
    let rl = qp.r_lin.as_slice();
    let mut pi_max: f64 = 0.0;
    let mut pib = 0.0;
    let mut primal_norm: f64 = 0.0;
    let mut grad_norm: f64 = 0.0;
    // Stage vectors on the stack when they fit (see `solve_step`).
    let (mut b0, mut b1, mut b2, mut b3) = ([0.0; LOC], [0.0; LOC], [0.0; LOC], [0.0; LOC]);
    let fits = nx <= LOC && nu <= LOC;
    let (hx, hu, gxl, gul) = if fits {
        (&mut b0[..nx], &mut b1[..nu], &mut b2[..nx], &mut b3[..nu])
    } else {
        (&mut w.y[..nx], &mut w.qu[..nu], &mut w.qx[..nx], &mut w.gub[..nu])
    };
    for k in 0..n {
        let xk = &w.x[k * nx..(k + 1) * nx];
        let xk1 = &w.x[(k + 1) * nx..(k + 2) * nx];
        let uk = &w.u[k * nu..(k + 1) * nu];
        let pik1 = &w.pi[(k + 1) * nx..(k + 2) * nx];
        for j in 0..nx {
            primal_norm = amax(primal_norm, xk[j]);
        }
        // Row values g = D x + E u.
        for i in 0..ng {
            let g = dot(&m.drow[i * nx..(i + 1) * nx], xk) + dot(&m.erow[i * nu..(i + 1) * nu], uk);
            w.g[k * ng + i] = g;
            primal_norm = amax(primal_norm, g);
        }
        // Dynamics residual b_k = A x_k + B u_k − x_{k+1} (in hx for now).
        for j in 0..nx {
            hx[j] = -xk1[j];
        }
        gemv_add(&m.a, nx, nx, xk, hx);
        gemv_add(&m.b, nx, nu, uk, hx);
        for j in 0..nx {
            rp = amax(rp, hx[j]);
            pi_max = amax(pi_max, pik1[j]);
        }
        pib += dot(pik1, hx);
        w.bres[k * nx..(k + 1) * nx].copy_from_slice(hx);
        // ∇_u J = R u + S x + r.
        gul.copy_from_slice(&rl[k * nu..(k + 1) * nu]);
        gemv_add(&m.r, nu, nu, uk, gul);
        gemv_add(&m.s, nu, nx, xk, gul);
        w.gu[k * nu..(k + 1) * nu].copy_from_slice(gul);
        // Homogeneous stationarity in u: Bᵀ π_{k+1} − Σ e (λ_l − λ_u).
        hu.fill(0.0);
        gemv_t_add(&m.b, nx, nu, pik1, hu);
        for i in 0..ng {
            if m.has_e[i] {
                let r = k * ng + i;
                let net = w.ll[r] - w.lu[r];
                let e = &m.erow[i * nu..(i + 1) * nu];
                for j in 0..nu {
                    hu[j] -= e[j] * net;
                }
            }
        }
        for j in 0..nu {
            grad_norm = amax(grad_norm, gul[j]);
            homog = amax(homog, hu[j]);
            rd = amax(rd, gul[j] + hu[j]);
        }
        if k >= 1 {
            // ∇_x J = Q x + Sᵀ u + q and Aᵀ π_{k+1} − π_k − Σ d (λ_l − λ_u).
            gxl.copy_from_slice(&ql[k * nx..(k + 1) * nx]);
            gemv_add(&m.q, nx, nx, xk, gxl);
            gemv_t_add(&m.s, nu, nx, uk, gxl);
            w.gx[k * nx..(k + 1) * nx].copy_from_slice(gxl);
            let pik = &w.pi[k * nx..(k + 1) * nx];
            for j in 0..nx {
                hx[j] = -pik[j];
            }
            gemv_t_add(&m.a, nx, nx, pik1, hx);
            for i in 0..ng {
                let r = k * ng + i;
                let net = w.ll[r] - w.lu[r];
                let d = &m.drow[i * nx..(i + 1) * nx];
                for j in 0..nx {
                    hx[j] -= d[j] * net;
                }
            }
            for j in 0..nx {
                grad_norm = amax(grad_norm, gxl[j]);
                homog = amax(homog, hx[j]);
                rd = amax(rd, gxl[j] + hx[j]);
            }
        }
    }
    // Terminal stage: ∇_x J = Q_N x_N + q_N; homogeneous −π_N − D_Nᵀλ.
    {
        let xn = &w.x[n * nx..(n + 1) * nx];
        for i in 0..ngt {
            let g = dot(&m.dnrow[i * nx..(i + 1) * nx], xn);
            w.g[n * ng + i] = g;
            primal_norm = amax(primal_norm, g);
        }
        gxl.copy_from_slice(&ql[n * nx..(n + 1) * nx]);
        gemv_add(&m.qn, nx, nx, xn, gxl);
        w.gx[n * nx..(n + 1) * nx].copy_from_slice(gxl);
        let pin = &w.pi[n * nx..(n + 1) * nx];
        for j in 0..nx {
            primal_norm = amax(primal_norm, xn[j]);
            hx[j] = -pin[j];
        }
        for i in 0..ngt {
            let r = n * ng + i;
            let net = w.ll[r] - w.lu[r];
            let d = &m.dnrow[i * nx..(i + 1) * nx];
            for j in 0..nx {
                hx[j] -= d[j] * net;
            }
        }
        for j in 0..nx {
            grad_norm = amax(grad_norm, gxl[j]);
            homog = amax(homog, hx[j]);
            rd = amax(rd, gxl[j] + hx[j]);
        }
    }
    for r in 0..w.flag.len() {
        let f = w.flag[r];
        let v = w.v[r];
        let (mut wl, mut wu, mut el, mut eu) = (0.0, 0.0, 0.0, 0.0);
        if f & LO != 0 {
            let (t, l) = (w.tl[r], w.ll[r]);
            let h = w.g[r] - w.lo[r] + v;
            let rpl = h - t;
            w.rpl[r] = rpl;
            rp = amax(rp, rpl);
            comp += t * l;
            lam_h += l * h;
            lam_max = fmax(lam_max, l);
            let it = 1.0 / t;
            w.itl[r] = it;
            wl = l * it;
            el = -wl * rpl;
        }
        if f & UP != 0 {
            let (t, l) = (w.tu[r], w.lu[r]);
            let h = w.up[r] - w.g[r] + v;
            let rpu = h - t;
            w.rpu[r] = rpu;
            rp = amax(rp, rpu);
            comp += t * l;
            lam_h += l * h;
            lam_max = fmax(lam_max, l);
            let it = 1.0 / t;
            w.itu[r] = it;
            wu = l * it;
            eu = -wu * rpu;
        }
        w.wl[r] = wl;
        w.wu[r] = wu;
        if f & SOFT != 0 {
            let lv = w.lv[r];
            comp += v * lv;
            lam_h += lv * v;
            lam_max = fmax(lam_max, lv);
            // Stationarity in v: ρ − λ_l − λ_u − λ_v (homogeneous part without ρ).
            let sum = w.ll[r] + w.lu[r] + lv;
            rd = amax(rd, m.rho[r] - sum);
            homog = fmax(homog, sum);
            let iv = 1.0 / v;
            w.iv[r] = iv;
            let wv = lv * iv;
            let sinv = 1.0 / (wl + wu + wv);
            w.wv[r] = wv;
            w.sinv[r] = sinv;
            w.wagg[r] = (4.0 * wl * wu + wv * (wl + wu)) * sinv;
            let delta = el + eu - m.rho[r];
            w.delta[r] = delta;
            w.cagg[r] = -el + eu + (wl - wu) * delta * sinv;
        } else {
            w.wagg[r] = wl + wu;
            w.cagg[r] = -el + eu;
        }
    }

    let dual_norm = fmax(lam_max, pi_max);
    // The max reductions skip NaN; these sums do not (x, u, π, t, λ all enter them).
    let sentinel = comp + lam_h + pib;
    let (farkas, homog) = if dual_norm > 0.0 {
        ((pib - lam_h) / dual_norm, homog / dual_norm)
    } else {
        (0.0, f64::INFINITY)
    };
    Residuals {
        primal: if sentinel.is_finite() { rp } else { f64::NAN },
        dual: rd,
        mu: if w.m > 0 { comp / w.m as f64 } else { 0.0 },
        farkas,
        homog,
        dual_norm,
        primal_norm,
        grad_norm,
    }
}

/// What [`residuals`] gives at the initial point of [`init_primal`] (x = (x0, 0, …, 0),
/// u = 0, π = 0) with neutral rows, for what its callers read there (the unconstrained
/// start and the warm active set): the gradients, the dynamics residuals and the row
/// values in `Work`, and the scales [`tolerances`] takes. Most terms vanish at that
/// point, so this costs a stage-0 product and copies instead of a pass over the horizon.
fn start_terms<S: Sz>(sz: S, m: &Model, w: &mut Work, qp: &OcpQp) -> Residuals {
    let (nx, nu, n, ng) = (sz.nx(), sz.nu(), m.n, m.ng);
    debug_assert!(w.x[nx..].iter().chain(&w.u).chain(&w.pi).all(|&v| v == 0.0));
    let x0 = &w.x[..nx];
    let ql = qp.q_lin.as_slice();
    let rl = qp.r_lin.as_slice();
    // b_0 = A x0 (x_1 = 0, u_0 = 0); every other b_k = 0.
    w.bres.fill(0.0);
    gemv_add(&m.a, nx, nx, x0, &mut w.bres[..nx]);
    let mut primal_norm: f64 = 0.0;
    for &v in x0 {
        primal_norm = amax(primal_norm, v);
    }
    w.g.fill(0.0);
    for i in 0..ng {
        let g = dot(&m.drow[i * nx..(i + 1) * nx], x0);
        w.g[i] = g;
        primal_norm = amax(primal_norm, g);
    }
    // ∇_u J = r + S x (x = 0 after stage 0), ∇_x J = q.
    w.gu.copy_from_slice(rl);
    gemv_add(&m.s, nu, nx, x0, &mut w.gu[..nu]);
    w.gx[nx..].copy_from_slice(&ql[nx..(n + 1) * nx]);
    let mut grad_norm: f64 = 0.0;
    for &v in w.gu.iter().chain(&w.gx[nx..]) {
        grad_norm = amax(grad_norm, v);
    }
    Residuals {
        primal_norm,
        grad_norm,
        ..Residuals::default()
    }
}

/// Row terms c (and δ of soft rows) of the corrector, with target σμ and the
/// second-order terms Δt_aff Δλ_aff of the predictor deltas still stored:
/// ℓ_j = (σμ − Δt_aff Δλ_aff) / t − W rp.
fn row_rhs_corrector(m: &Model, w: &mut Work, smu: f64) {
    for r in 0..w.flag.len() {
        let f = w.flag[r];
        let el = if f & LO != 0 {
            (smu - w.dtl[r] * w.dll[r]) * w.itl[r] - w.wl[r] * w.rpl[r]
        } else {
            0.0
        };
        let eu = if f & UP != 0 {
            (smu - w.dtu[r] * w.dlu[r]) * w.itu[r] - w.wu[r] * w.rpu[r]
        } else {
            0.0
        };
        if f & SOFT != 0 {
            let ev = (smu - w.dv[r] * w.dlv[r]) * w.iv[r];
            let delta = el + eu + ev - m.rho[r];
            w.delta[r] = delta;
            w.cagg[r] = -el + eu + (w.wl[r] - w.wu[r]) * delta * w.sinv[r];
        } else {
            w.cagg[r] = -el + eu;
        }
    }
}

/// What a pass of [`row_deltas`] found.
struct StepScan {
    /// Largest step in (0, cap] keeping slacks and multipliers ≥ 0.
    alpha: f64,
    /// Σ (t Δλ + λ Δt) and Σ Δt Δλ, so that the complementarity after a step α is
    /// Σ t λ + α s1 + α² s2 (used for the predictor's μ_aff).
    s1: f64,
    s2: f64,
}

/// Δv, Δt, Δλ of every row from Δg (after `solve_step`), the largest feasible step and
/// the μ expansion. `smu` None: predictor; Some(σμ): corrector (reads the predictor's
/// deltas for the second-order term before overwriting them).
fn row_deltas(w: &mut Work, smu: Option<f64>, cap: f64) -> StepScan {
    let corr = smu.is_some();
    let s = smu.unwrap_or(0.0);
    let (mut a, mut s1, mut s2) = (cap, 0.0, 0.0);
    for r in 0..w.flag.len() {
        let f = w.flag[r];
        let dg = w.dg[r];
        let dv = if f & SOFT != 0 {
            (w.delta[r] - (w.wl[r] - w.wu[r]) * dg) * w.sinv[r]
        } else {
            0.0
        };
        if f & LO != 0 {
            let (t, l) = (w.tl[r], w.ll[r]);
            let dt = dg + dv + w.rpl[r];
            let target = if corr {
                (s - w.dtl[r] * w.dll[r]) * w.itl[r]
            } else {
                0.0
            };
            let dl = target - l - w.wl[r] * dt;
            w.dtl[r] = dt;
            w.dll[r] = dl;
            a = ratio(ratio(a, t, dt), l, dl);
            s1 += t * dl + l * dt;
            s2 += dt * dl;
        }
        if f & UP != 0 {
            let (t, l) = (w.tu[r], w.lu[r]);
            let dt = -dg + dv + w.rpu[r];
            let target = if corr {
                (s - w.dtu[r] * w.dlu[r]) * w.itu[r]
            } else {
                0.0
            };
            let dl = target - l - w.wu[r] * dt;
            w.dtu[r] = dt;
            w.dlu[r] = dl;
            a = ratio(ratio(a, t, dt), l, dl);
            s1 += t * dl + l * dt;
            s2 += dt * dl;
        }
        if f & SOFT != 0 {
            let (v, l) = (w.v[r], w.lv[r]);
            let target = if corr { (s - w.dv[r] * w.dlv[r]) * w.iv[r] } else { 0.0 };
            let dl = target - l - w.wv[r] * dv;
            w.dv[r] = dv;
            w.dlv[r] = dl;
            a = ratio(ratio(a, v, dv), l, dl);
            s1 += v * dl + l * dv;
            s2 += dv * dl;
        }
    }
    StepScan { alpha: a, s1, s2 }
}

fn take_step(w: &mut Work, a: f64) {
    for (x, d) in w.x.iter_mut().zip(&w.dx) {
        *x += a * d;
    }
    for (u, d) in w.u.iter_mut().zip(&w.du) {
        *u += a * d;
    }
    for (p, d) in w.pi.iter_mut().zip(&w.dpi) {
        *p += a * d;
    }
    for r in 0..w.flag.len() {
        let f = w.flag[r];
        if f & LO != 0 {
            w.tl[r] += a * w.dtl[r];
            w.ll[r] += a * w.dll[r];
        }
        if f & UP != 0 {
            w.tu[r] += a * w.dtu[r];
            w.lu[r] += a * w.dlu[r];
        }
        if f & SOFT != 0 {
            w.v[r] += a * w.dv[r];
            w.lv[r] += a * w.dlv[r];
        }
    }
}

/// The factors of the stages that carry no row weight, from the first such stage `top`
/// after the last weighted one (n + 1 if a terminal row is weighted): those are the
/// unconstrained problem's, computed once in `RiccatiIpm::new` (`Model::free`) and copied
/// into place here unless they already are (`Work::free_from`). A warm active-set solve
/// whose active rows sit in the first stages (a push's) then factorises those stages
/// only, and the unconstrained start none. Returns `top`; everything below it is
/// `factor`'s to compute. The stage factors are bit for bit those `factor` would compute
/// (the same code ran them with zero weights, which it skips).
fn restore_unconstrained(m: &Model, w: &mut Work) -> usize {
    let (n, ng) = (m.n, m.ng);
    let Some(free) = &m.free else {
        return n + 1;
    };
    // NaN weights count as weights (the factorisation then fails, as it should).
    let weighted = |r: &[f64]| r.iter().any(|&v| v != 0.0);
    let top = if weighted(&w.wagg[n * ng..]) {
        n + 1
    } else {
        (0..n)
            .rev()
            .find(|&k| weighted(&w.wagg[k * ng..(k + 1) * ng]))
            .map_or(0, |k| k + 1)
    };
    if top < w.free_from {
        let (nx, nu) = (m.nx, m.nu);
        let (lo, hi) = (top, w.free_from.min(n + 1));
        let (nxx, nux, nuu) = (nx * nx, nu * nx, nu * nu);
        w.pm[lo * nxx..hi * nxx].copy_from_slice(&free.pm[lo * nxx..hi * nxx]);
        let hi = hi.min(n);
        if lo < hi {
            w.km[lo * nux..hi * nux].copy_from_slice(&free.km[lo * nux..hi * nux]);
            w.lm[lo * nuu..hi * nuu].copy_from_slice(&free.lm[lo * nuu..hi * nuu]);
            w.dinv[lo * nu..hi * nu].copy_from_slice(&free.dinv[lo * nu..hi * nu]);
        }
    }
    w.free_from = top;
    top
}

/// Backward Riccati factorisation with the current row weights. False when a Q_uu is
/// not positive definite (or not finite).
#[inline(never)]
fn factor<S: Sz>(sz: S, m: &Model, w: &mut Work) -> bool {
    let (nx, nu, n, ng, ngt) = (sz.nx(), sz.nu(), m.n, m.ng, m.ngt);
    let (nxx, nux, nuu) = (nx * nx, nu * nx, nu * nu);
    // Stages from `top` on carry no row weight: theirs are the unconstrained factors.
    let top = restore_unconstrained(m, w);
    let a = &m.a[..nxx];
    let b = &m.b[..nx * nu];
    // Temporaries on the stack when they fit (see `solve_step`); P_{k+1} is carried from
    // stage to stage in `pn`.
    const LM: usize = LOC * LOC;
    let (mut b0, mut b1, mut b2, mut b3, mut b4, mut b5) =
        ([0.0; LM], [0.0; LM], [0.0; LM], [0.0; LM], [0.0; LM], [0.0; LM]);
    let fits = nx <= LOC && nu <= LOC;
    let (pn, pk, pa, pbm, quu, qux) = if fits {
        (
            &mut b0[..nxx],
            &mut b1[..nxx],
            &mut b2[..nxx],
            &mut b3[..nx * nu],
            &mut b4[..nuu],
            &mut b5[..nux],
        )
    } else {
        (
            &mut w.qxx[..nxx],
            &mut w.hxx[..nxx],
            &mut w.pa[..nxx],
            &mut w.pb[..nx * nu],
            &mut w.quu[..nuu],
            &mut w.qux[..nux],
        )
    };
    if top <= n {
        pn.copy_from_slice(&w.pm[top * nxx..(top + 1) * nxx]);
    } else {
        // Terminal: P_N = Q_N + Σ w d dᵀ.
        pn.copy_from_slice(&m.qn[..nxx]);
        for i in 0..ngt {
            let wi = w.wagg[n * ng + i];
            if wi != 0.0 {
                let d = &m.dnrow[i * nx..(i + 1) * nx];
                for c in 0..nx {
                    let wdc = wi * d[c];
                    for rr in 0..nx {
                        pn[rr + c * nx] += wdc * d[rr];
                    }
                }
            }
        }
        w.pm[n * nxx..(n + 1) * nxx].copy_from_slice(pn);
    }
    for k in (0..top.min(n)).rev() {
        // Stage Hessian with the row weights: Quu = R + Σ w e eᵀ, Qux = S + Σ w e dᵀ,
        // P_k starts as Q + Σ w d dᵀ.
        quu.copy_from_slice(&m.r[..nuu]);
        for i in 0..ng {
            let wi = w.wagg[k * ng + i];
            if wi != 0.0 && m.has_e[i] {
                let e = &m.erow[i * nu..(i + 1) * nu];
                for c in 0..nu {
                    let wec = wi * e[c];
                    for rr in 0..nu {
                        quu[rr + c * nu] += wec * e[rr];
                    }
                }
            }
        }
        // PB = P B; Quu += Bᵀ P B.
        for c in 0..nu {
            gemv(pn, nx, nx, &b[c * nx..(c + 1) * nx], &mut pbm[c * nx..(c + 1) * nx]);
        }
        for c in 0..nu {
            for rr in 0..nu {
                quu[rr + c * nu] += dot(&b[rr * nx..(rr + 1) * nx], &pbm[c * nx..(c + 1) * nx]);
            }
        }
        if !ldl(quu, nu, &mut w.dinv[k * nu..(k + 1) * nu]) {
            return false;
        }
        w.lm[k * nuu..(k + 1) * nuu].copy_from_slice(quu);
        if k == 0 {
            break;
        }
        qux.copy_from_slice(&m.s[..nux]);
        pk.copy_from_slice(&m.q[..nxx]);
        for i in 0..ng {
            let wi = w.wagg[k * ng + i];
            if wi != 0.0 {
                let d = &m.drow[i * nx..(i + 1) * nx];
                let e = &m.erow[i * nu..(i + 1) * nu];
                for c in 0..nx {
                    let wdc = wi * d[c];
                    if m.has_e[i] {
                        for rr in 0..nu {
                            qux[rr + c * nu] += wdc * e[rr];
                        }
                    }
                    for rr in 0..=c {
                        pk[rr + c * nx] += wdc * d[rr];
                    }
                }
            }
        }
        // PA = P A; Qux += Bᵀ P A; P_k += Aᵀ P A (upper half).
        for c in 0..nx {
            gemv(pn, nx, nx, &a[c * nx..(c + 1) * nx], &mut pa[c * nx..(c + 1) * nx]);
        }
        for c in 0..nx {
            let pac = &pa[c * nx..(c + 1) * nx];
            for rr in 0..nu {
                qux[rr + c * nu] += dot(&b[rr * nx..(rr + 1) * nx], pac);
            }
            for rr in 0..=c {
                pk[rr + c * nx] += dot(&a[rr * nx..(rr + 1) * nx], pac);
            }
        }
        // Z = L⁻¹ Qux (in place); K = −D⁻¹ Z (then L⁻ᵀ); P_k −= Zᵀ D⁻¹ Z (upper half,
        // mirrored after, so P stays exactly symmetric).
        let dinv = &w.dinv[k * nu..(k + 1) * nu];
        let km = &mut w.km[k * nux..(k + 1) * nux];
        for c in 0..nx {
            let zc = &mut qux[c * nu..(c + 1) * nu];
            unit_lower_solve(quu, nu, zc);
            for rr in 0..nu {
                km[rr + c * nu] = -zc[rr] * dinv[rr];
            }
        }
        for c in 0..nx {
            let kc = &km[c * nu..(c + 1) * nu];
            for rr in 0..=c {
                pk[rr + c * nx] += dot(&qux[rr * nu..(rr + 1) * nu], kc);
            }
        }
        for c in 0..nx {
            for rr in c + 1..nx {
                pk[rr + c * nx] = pk[c + rr * nx];
            }
        }
        if nu > 1 {
            for c in 0..nx {
                unit_upper_solve(quu, nu, &mut km[c * nu..(c + 1) * nu]);
            }
        }
        w.pm[k * nxx..(k + 1) * nxx].copy_from_slice(pk);
        pn.copy_from_slice(pk);
    }
    true
}

/// Backward vector pass and forward rollout for the current row terms c; fills dx, du
/// and dg, and dpi when `duals` (only the IPM's iterate carries π: the predictor, the
/// active-set solves and the dual start's point skip it, one P_{k+1} product a stage).
#[inline(never)]
fn solve_step<S: Sz>(sz: S, m: &Model, w: &mut Work, duals: bool) {
    let (nx, nu, n, ng, ngt) = (sz.nx(), sz.nu(), m.n, m.ng, m.ngt);
    let nxx = nx * nx;
    // Small vectors live on the stack when they fit (always, for the fixed sizes), so
    // that they stay in registers across the recursion.
    let (mut yb, mut pb, mut qb) = ([0.0; LOC], [0.0; LOC], [0.0; LOC]);
    let fits = nx <= LOC && nu <= LOC;
    let (y, pnext, qu) = if fits {
        (&mut yb[..nx], &mut pb[..nx], &mut qb[..nu])
    } else {
        (&mut w.y[..nx], &mut w.qx[..nx], &mut w.qu[..nu])
    };
    // p_N = ∇_x J_N + Σ c d_N.
    pnext.copy_from_slice(&w.gx[n * nx..(n + 1) * nx]);
    for i in 0..ngt {
        let c = w.cagg[n * ng + i];
        if c != 0.0 {
            let d = &m.dnrow[i * nx..(i + 1) * nx];
            for j in 0..nx {
                pnext[j] += c * d[j];
            }
        }
    }
    w.pv[n * nx..(n + 1) * nx].copy_from_slice(pnext);
    for k in (0..n).rev() {
        let pn = &w.pm[(k + 1) * nxx..(k + 2) * nxx];
        // y = P_{k+1} b_k + p_{k+1} (b_k = 0 at most stages of the active-set solves and
        // after full steps: the product is skipped).
        y.copy_from_slice(pnext);
        let bk = &w.bres[k * nx..(k + 1) * nx];
        if bk.iter().any(|&v| v != 0.0) {
            gemv_add(pn, nx, nx, bk, y);
        }
        // q_u = ∇_u J + Σ c e + Bᵀ y.
        qu.copy_from_slice(&w.gu[k * nu..(k + 1) * nu]);
        gemv_t_add(&m.b, nx, nu, y, qu);
        for i in 0..ng {
            let c = w.cagg[k * ng + i];
            if c != 0.0 {
                let e = &m.erow[i * nu..(i + 1) * nu];
                for j in 0..nu {
                    qu[j] += c * e[j];
                }
            }
        }
        // k_k = −Q_uu⁻¹ q_u.
        feedforward(
            &w.lm[k * nu * nu..(k + 1) * nu * nu],
            &w.dinv[k * nu..(k + 1) * nu],
            qu,
            &mut w.kv[k * nu..(k + 1) * nu],
        );
        if k == 0 {
            break;
        }
        // p_k = ∇_x J + Σ c d + Aᵀ y + K_kᵀ q_u.
        pnext.copy_from_slice(&w.gx[k * nx..(k + 1) * nx]);
        gemv_t_add(&m.a, nx, nx, y, pnext);
        gemv_t_add(&w.km[k * nu * nx..(k + 1) * nu * nx], nu, nx, qu, pnext);
        for i in 0..ng {
            let c = w.cagg[k * ng + i];
            if c != 0.0 {
                let d = &m.drow[i * nx..(i + 1) * nx];
                for j in 0..nx {
                    pnext[j] += c * d[j];
                }
            }
        }
        w.pv[k * nx..(k + 1) * nx].copy_from_slice(pnext);
    }
    // Forward rollout with the feedback gains; Δx_k carried in `dx`.
    let (mut xb, mut xnb, mut ub) = ([0.0; LOC], [0.0; LOC], [0.0; LOC]);
    let (dx, dxn, du) = if fits {
        (&mut xb[..nx], &mut xnb[..nx], &mut ub[..nu])
    } else {
        (&mut w.y[..nx], &mut w.qx[..nx], &mut w.qu[..nu])
    };
    dx.fill(0.0);
    w.dx[..nx].fill(0.0);
    for k in 0..n {
        du.copy_from_slice(&w.kv[k * nu..(k + 1) * nu]);
        if k > 0 {
            gemv_add(&w.km[k * nu * nx..(k + 1) * nu * nx], nu, nx, dx, du);
        }
        w.du[k * nu..(k + 1) * nu].copy_from_slice(du);
        for i in 0..ng {
            w.dg[k * ng + i] = dot(&m.drow[i * nx..(i + 1) * nx], dx) + dot(&m.erow[i * nu..(i + 1) * nu], du);
        }
        dxn.copy_from_slice(&w.bres[k * nx..(k + 1) * nx]);
        gemv_add(&m.a, nx, nx, dx, dxn);
        gemv_add(&m.b, nx, nu, du, dxn);
        w.dx[(k + 1) * nx..(k + 2) * nx].copy_from_slice(dxn);
        if duals {
            // π⁺_{k+1} = P_{k+1} Δx_{k+1} + p_{k+1}; store Δπ = π⁺ − π.
            let dpi = &mut w.dpi[(k + 1) * nx..(k + 2) * nx];
            let pvn = &w.pv[(k + 1) * nx..(k + 2) * nx];
            let pi = &w.pi[(k + 1) * nx..(k + 2) * nx];
            for j in 0..nx {
                dpi[j] = pvn[j] - pi[j];
            }
            gemv_add(&w.pm[(k + 1) * nxx..(k + 2) * nxx], nx, nx, dxn, dpi);
        }
        dx.copy_from_slice(dxn);
    }
    for i in 0..ngt {
        w.dg[n * ng + i] = dot(&m.dnrow[i * nx..(i + 1) * nx], dx);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;

    #[test]
    fn ldl_and_unit_solves_invert_an_spd_matrix() {
        let m = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, -0.5, 1.0, 3.0, 0.2, -0.5, 0.2, 2.0]);
        let mut a = m.as_slice().to_vec();
        let mut dinv = [0.0; 3];
        assert!(ldl(&mut a, 3, &mut dinv));
        let rhs = [1.0, -2.0, 0.5];
        let mut x = rhs;
        unit_lower_solve(&a, 3, &mut x);
        for (xi, di) in x.iter_mut().zip(&dinv) {
            *xi *= di;
        }
        unit_upper_solve(&a, 3, &mut x);
        let want = m.clone().lu().solve(&DVector::from_row_slice(&rhs)).unwrap();
        for i in 0..3 {
            assert!((x[i] - want[i]).abs() < 1e-14, "{x:?} vs {want}");
        }
        let mut indefinite = vec![1.0, 2.0, 2.0, 1.0];
        assert!(!ldl(&mut indefinite, 2, &mut dinv));
        let mut nan = vec![f64::NAN];
        assert!(!ldl(&mut nan, 1, &mut dinv));
    }

    /// A small LIPM-like problem: a chain of integrators with a state bound and an input
    /// bound, some soft, one side infinite.
    fn small_qp(n: usize) -> OcpQp {
        let dims = OcpDims {
            nx: 4,
            nu: 1,
            n,
            ng: 2,
            ng_terminal: 1,
        };
        let mut qp = OcpQp::zeros(dims);
        let t = 0.05;
        qp.a = DMatrix::from_row_slice(
            4,
            4,
            &[
                1.0,
                t,
                0.0,
                0.0, //
                0.0,
                1.0,
                t,
                0.0, //
                0.0,
                0.0,
                1.0,
                t, //
                0.1 * t,
                0.0,
                0.0,
                1.0,
            ],
        );
        qp.b = DMatrix::from_column_slice(4, 1, &[0.0, 0.0, 0.0, t]);
        qp.q = DMatrix::from_diagonal(&DVector::from_row_slice(&[1.0, 0.1, 0.0, 0.0]));
        qp.q_terminal = &qp.q * 10.0;
        qp.r = DMatrix::from_element(1, 1, 1e-3);
        qp.s = DMatrix::from_row_slice(1, 4, &[0.001, 0.0, 0.0, 0.0]);
        qp.d = DMatrix::from_row_slice(2, 4, &[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.5]);
        qp.e = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        for k in 0..n {
            qp.q_lin[(0, k)] = -((k as f64) * 0.3).sin();
            qp.lower[(0, k)] = -0.4;
            qp.upper[(0, k)] = if k % 7 == 3 { f64::INFINITY } else { 0.4 };
            qp.lower[(1, k)] = -1.0;
            qp.upper[(1, k)] = 1.0;
        }
        qp.soft_weight[1] = 20.0;
        qp.d_terminal = DMatrix::from_row_slice(1, 4, &[1.0, 0.0, 0.0, 0.0]);
        qp.lower_terminal[0] = -0.1;
        qp.upper_terminal[0] = 0.1;
        qp.x0 = DVector::from_row_slice(&[0.3, -0.5, 0.2, 0.0]);
        qp
    }

    #[test]
    fn compile_time_and_run_time_kernels_agree() {
        let qp = small_qp(40);
        let mut fixed = RiccatiIpm::new(&qp, IpmSettings::default()).unwrap();
        let mut dynamic = RiccatiIpm::new(&qp, IpmSettings::default()).unwrap();
        let a = fixed.solve_sized(Fixed::<4, 1>, &qp);
        let b = dynamic.solve_sized(Dyn { nx: 4, nu: 1 }, &qp);
        assert!(a.status.is_optimal(), "{a:?}");
        assert_eq!((a.status, a.iterations), (b.status, b.iterations));
        let d = (fixed.inputs() - dynamic.inputs()).amax();
        assert!(d <= 1e-12 * fixed.inputs().amax(), "{d:e}");
        // The public entry point picks the compile-time kernels for (4, 1).
        let mut public = RiccatiIpm::new(&qp, IpmSettings::default()).unwrap();
        public.solve(&qp);
        assert_eq!(public.inputs(), fixed.inputs());
    }

    #[test]
    fn factors_reused_from_the_unconstrained_ones_equal_a_full_factorisation() {
        let qp = small_qp(40);
        let s = RiccatiIpm::new(&qp, IpmSettings::default()).unwrap();
        let mut full_model = s.model.clone();
        full_model.free = None;
        let (mut reused, mut full) = (s.work.clone(), s.work.clone());
        let sz = Fixed::<4, 1>;
        let ng = qp.dims.ng;
        let factors = |w: &Work| (w.pm[4 * 4..].to_vec(), w.km.clone(), w.lm.clone(), w.dinv.clone());
        // Weights everywhere (an IPM iteration), then on the first stages only (a warm
        // active set after a push: the tail is copied back in), then on none (the
        // unconstrained start), then on the first stages again.
        for last_weighted in [usize::MAX, 7, 0, 3] {
            for (r, wagg) in reused.wagg.iter_mut().enumerate() {
                let stage = r / ng;
                *wagg = if last_weighted == usize::MAX || (last_weighted > 0 && stage < last_weighted) {
                    1.0 + 0.1 * r as f64
                } else {
                    0.0
                };
            }
            full.wagg.copy_from_slice(&reused.wagg);
            assert!(factor(sz, &s.model, &mut reused));
            assert!(factor(sz, &full_model, &mut full));
            assert!(
                factors(&reused) == factors(&full),
                "stages weighted up to {last_weighted}"
            );
        }
    }

    #[test]
    fn start_terms_equal_the_residual_pass_at_the_initial_point() {
        let qp = small_qp(30);
        let s = RiccatiIpm::new(&qp, IpmSettings::default()).unwrap();
        let sz = Fixed::<4, 1>;
        let (mut closed, mut pass) = (s.work.clone(), s.work.clone());
        load(&s.model, &mut pass, &qp);
        init_primal(&s.model, &mut pass, &qp, false);
        closed.clone_from(&pass);
        // Neutral rows (t = 1, λ = 0), as the unconstrained start and the warm guess have.
        for v in [&mut pass.tl, &mut pass.tu, &mut pass.v] {
            v.fill(1.0);
        }
        for v in [&mut pass.ll, &mut pass.lu, &mut pass.lv] {
            v.fill(0.0);
        }
        let want = residuals(sz, &s.model, &mut pass, &qp);
        let got = start_terms(sz, &s.model, &mut closed, &qp);
        let nx = qp.dims.nx;
        assert_eq!(closed.bres, pass.bres);
        assert_eq!(closed.gu, pass.gu);
        assert_eq!(closed.gx[nx..], pass.gx[nx..]);
        assert_eq!(closed.g, pass.g);
        assert_eq!((got.primal_norm, got.grad_norm), (want.primal_norm, want.grad_norm));
        assert_eq!(want.dual_norm, 0.0);
    }

    #[test]
    fn skipped_ticks_move_the_warm_guess_further_on() {
        let qp = small_qp(40);
        let (n, ng) = (qp.dims.n, qp.dims.ng);
        let mut s = RiccatiIpm::new(&qp, IpmSettings::default()).unwrap();
        assert_eq!(s.solve(&qp).status, QpStatus::Solved);
        let last = s.work.act_last.clone();
        assert!(last[..n * ng].iter().any(|&a| a != active_set::FREE));
        for skipped in [0, 2] {
            for _ in 0..skipped {
                s.skip_tick();
            }
            // A start with no iteration budget builds the guess and stops.
            assert!(matches!(s.start(&qp, 0), SolveProgress::Running { .. }));
            let shift = 1 + skipped;
            for k in 0..n {
                let from = (k + shift).min(n - 1);
                assert_eq!(
                    &s.work.act[k * ng..(k + 1) * ng],
                    &last[from * ng..(from + 1) * ng],
                    "stage {k}"
                );
            }
            s.reset();
            assert_eq!(s.solve(&qp).status, QpStatus::Solved);
            assert_eq!(s.work.act_last, last);
        }
        // A guess `MAX_GUESS_AGE` ticks old is no guess (nor, a fortiori, one a horizon old).
        for _ in 0..MAX_GUESS_AGE {
            s.skip_tick();
        }
        assert!(matches!(s.start(&qp, 0), SolveProgress::Running { .. }));
        assert!(
            s.run.is_some_and(|r| r.warm.is_none()),
            "the IPM starts without a guess"
        );
    }

    #[test]
    fn a_solve_in_slices_returns_the_iterates_of_one_solve() {
        let qp = small_qp(60);
        let mut whole = RiccatiIpm::new(&qp, IpmSettings::default()).unwrap();
        let reference = whole.solve(&qp);
        assert_eq!(reference.status, QpStatus::Solved, "{reference:?}");
        assert!(reference.iterations > 3, "{reference:?}");
        for slice in [0, 1, 2, 5] {
            let mut sliced = RiccatiIpm::new(&qp, IpmSettings::default()).unwrap();
            // A start with 0 iterations only prepares the solve.
            let mut progress = sliced.start(&qp, slice);
            let mut allowed = slice;
            while let SolveProgress::Running { iterations } = progress {
                assert!(iterations <= allowed, "{iterations} iterations, {allowed} allowed");
                progress = sliced.resume(&qp, slice.max(1));
                allowed += slice.max(1);
            }
            assert_eq!(progress, SolveProgress::Finished(reference), "slices of {slice}");
            assert_eq!(sliced.inputs(), whole.inputs(), "slices of {slice}");
            assert_eq!(sliced.states(), whole.states(), "slices of {slice}");
            // Nothing in progress any more: resume reports the finished solve again.
            assert_eq!(sliced.resume(&qp, 1), SolveProgress::Finished(reference));
        }
        // A new start abandons a solve in progress; the solver stays usable.
        let mut restarted = RiccatiIpm::new(&qp, IpmSettings::default()).unwrap();
        assert!(matches!(
            restarted.start(&qp, 2),
            SolveProgress::Running { iterations: 2 }
        ));
        assert_eq!(restarted.start(&qp, u32::MAX), SolveProgress::Finished(reference));
        assert_eq!(restarted.inputs(), whole.inputs());
    }

    #[test]
    fn solution_satisfies_the_kkt_conditions() {
        let qp = small_qp(60);
        let mut s = RiccatiIpm::new(&qp, IpmSettings::default()).unwrap();
        let info = s.solve(&qp);
        assert_eq!(info.status, QpStatus::Solved, "{info:?}");
        // Stationarity, feasibility and complementarity of the final iterate, as computed
        // by the solver's own residuals (primal ≤ tol, multipliers ≥ 0).
        let w = &s.work;
        assert!(w.ll.iter().chain(&w.lu).chain(&w.lv).all(|&l| l >= 0.0));
        assert!(w.tl.iter().chain(&w.tu).chain(&w.v).all(|&t| t >= 0.0));
        assert!(info.primal_residual < 1e-9, "{info:?}");
        let j = qp.objective(s.states(), s.inputs());
        assert!((j - info.objective).abs() < 1e-12 * (1.0 + j.abs()));
    }

    #[test]
    fn default_settings_are_valid() {
        assert!(IpmSettings::default().validate().is_ok());
        let st = IpmSettings::default().tolerance(1e-9).tol_comp(1e-14).max_iter(20);
        assert_eq!(
            (st.tol_primal, st.tol_dual, st.tol_comp, st.max_iter),
            (1e-9, 1e-9, 1e-14, 20)
        );
    }
}
