//! The constant data copied at construction ([`Model`]), a Riccati factorisation
//! ([`Factors`]) and every per-solve buffer ([`Work`]).

use crate::problem::OcpDims;

use super::{active_set, dual_start};

/// Small per-stage vectors up to this size are kept on the stack (see `solve_step`).
pub(super) const LOC: usize = 8;

/// Lower side finite.
pub(super) const LO: u8 = 1;
/// Upper side finite.
pub(super) const UP: u8 = 2;
/// The flag of each side, indexed as the `[_; 2]` side arrays of [`Work`]: 0 lower, 1 upper.
pub(super) const SIDE: [u8; 2] = [LO, UP];
/// The sign that turns a side into h ≥ 0: h = SIGN (g − bound) (+ v), so g − lower for
/// the lower side and upper − g for the upper one (exact: multiplying by ±1 rounds nothing).
pub(super) const SIGN: [f64; 2] = [1.0, -1.0];
/// Soft row with at least one finite side: has a violation variable v.
pub(super) const SOFT: u8 = 4;

/// The constant matrices, copied at `new` (column-major; constraint rows row-major).
#[derive(Debug, Clone)]
pub(super) struct Model {
    pub(super) nx: usize,
    pub(super) nu: usize,
    pub(super) n: usize,
    pub(super) ng: usize,
    pub(super) ngt: usize,
    pub(super) a: Vec<f64>,
    pub(super) b: Vec<f64>,
    /// B_0 (`OcpQp::b_initial`, else B).
    pub(super) b0: Vec<f64>,
    pub(super) q: Vec<f64>,
    pub(super) s: Vec<f64>,
    pub(super) r: Vec<f64>,
    pub(super) qn: Vec<f64>,
    /// D row-major: row i at i·nx.
    pub(super) drow: Vec<f64>,
    /// E row-major: row i at i·nu.
    pub(super) erow: Vec<f64>,
    /// D_N row-major.
    pub(super) dnrow: Vec<f64>,
    /// Whether stage row i has a nonzero E row (state-only rows skip the input terms).
    pub(super) has_e: Vec<bool>,
    /// Soft weight of every row of the horizon (stage rows, then terminal rows).
    pub(super) rho: Vec<f64>,
    pub(super) rho_max: f64,
    /// 1 + the largest |entry| of Q, R and Q_N (the active-set solves' penalty scale).
    pub(super) hessian_scale: f64,
    /// The factorisation with no row weights (see `restore_unconstrained`); None while
    /// `new` computes it.
    pub(super) free: Option<Factors>,
}

impl Model {
    /// B_k, column-major.
    #[inline(always)]
    pub(super) fn b_at(&self, k: usize) -> &[f64] {
        if k == 0 {
            &self.b0
        } else {
            &self.b
        }
    }
}

/// A Riccati factorisation: P_k, K_k, the LDLᵀ factors of Q_uu and their 1 / D.
#[derive(Debug, Clone)]
pub(super) struct Factors {
    pub(super) pm: Vec<f64>,
    pub(super) km: Vec<f64>,
    pub(super) lm: Vec<f64>,
    pub(super) dinv: Vec<f64>,
}

/// Every per-solve buffer.
#[derive(Debug, Clone)]
pub(super) struct Work {
    // Iterate, and the best iterate so far.
    pub(super) x: Vec<f64>,
    pub(super) u: Vec<f64>,
    pub(super) xb: Vec<f64>,
    pub(super) ub: Vec<f64>,
    pub(super) pi: Vec<f64>,
    // Gradient of J at the iterate, dynamics residual.
    pub(super) gx: Vec<f64>,
    pub(super) gu: Vec<f64>,
    pub(super) bres: Vec<f64>,
    // Step.
    pub(super) dx: Vec<f64>,
    pub(super) du: Vec<f64>,
    pub(super) dpi: Vec<f64>,
    // Riccati factorisation and vector pass.
    pub(super) pm: Vec<f64>,
    pub(super) km: Vec<f64>,
    pub(super) lm: Vec<f64>,
    /// 1 / D of each stage's LDLᵀ of Q_uu.
    pub(super) dinv: Vec<f64>,
    pub(super) pv: Vec<f64>,
    pub(super) kv: Vec<f64>,
    /// Stages from this one on hold `Model::free`'s factors (n + 1: none).
    pub(super) free_from: usize,
    // Small temporaries.
    pub(super) hxx: Vec<f64>,
    pub(super) gub: Vec<f64>,
    pub(super) pa: Vec<f64>,
    pub(super) pb: Vec<f64>,
    pub(super) quu: Vec<f64>,
    pub(super) qux: Vec<f64>,
    pub(super) qxx: Vec<f64>,
    pub(super) y: Vec<f64>,
    pub(super) qx: Vec<f64>,
    pub(super) qu: Vec<f64>,
    // Rows (stage rows k·ng + i, then terminal rows N·ng + i).
    pub(super) bound: [Vec<f64>; 2],
    pub(super) flag: Vec<u8>,
    pub(super) g: Vec<f64>,
    pub(super) dg: Vec<f64>,
    pub(super) t: [Vec<f64>; 2],
    pub(super) lam: [Vec<f64>; 2],
    pub(super) v: Vec<f64>,
    pub(super) lv: Vec<f64>,
    pub(super) rp: [Vec<f64>; 2],
    pub(super) weight: [Vec<f64>; 2],
    pub(super) wv: Vec<f64>,
    /// 1 / t of each side and 1 / v of the current iterate.
    pub(super) it: [Vec<f64>; 2],
    pub(super) iv: Vec<f64>,
    /// 1 / (W_l + W_u + W_v) of soft rows.
    pub(super) sinv: Vec<f64>,
    pub(super) wagg: Vec<f64>,
    pub(super) cagg: Vec<f64>,
    pub(super) delta: Vec<f64>,
    pub(super) dt: [Vec<f64>; 2],
    pub(super) dlam: [Vec<f64>; 2],
    pub(super) dv: Vec<f64>,
    pub(super) dlv: Vec<f64>,
    // The guessed active set (module `active_set`) and the rows' targets.
    pub(super) act: Vec<u8>,
    /// The active set of the last solve that ended Solved (for the next one's guess).
    pub(super) act_last: Vec<u8>,
    pub(super) have_active_set: bool,
    /// Ticks skipped since `act_last`'s solve (`QpBackend::skip_tick`).
    pub(super) skipped: usize,
    /// Whether `act` is the active set of the current point (an accepted guess).
    pub(super) act_valid: bool,
    pub(super) target: Vec<f64>,
    /// The dual start's buffers (module `dual_start`).
    pub(super) dual: dual_start::DualWork,
    // Number of complementarity pairs of this solve.
    pub(super) m: usize,
    /// Whether this solve has a soft row with a finite side (set by `load`).
    pub(super) has_soft: bool,
}

pub(super) fn zeros(n: usize) -> Vec<f64> {
    vec![0.0; n]
}

impl Work {
    pub(super) fn new(d: &OcpDims) -> Self {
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
            bound: [zeros(nr), zeros(nr)],
            flag: vec![0; nr],
            g: zeros(nr),
            dg: zeros(nr),
            t: [zeros(nr), zeros(nr)],
            lam: [zeros(nr), zeros(nr)],
            v: zeros(nr),
            lv: zeros(nr),
            rp: [zeros(nr), zeros(nr)],
            weight: [zeros(nr), zeros(nr)],
            wv: zeros(nr),
            it: [zeros(nr), zeros(nr)],
            iv: zeros(nr),
            sinv: zeros(nr),
            wagg: zeros(nr),
            cagg: zeros(nr),
            delta: zeros(nr),
            dt: [zeros(nr), zeros(nr)],
            dlam: [zeros(nr), zeros(nr)],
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
            has_soft: false,
        }
    }
}

/// Residual norms of an iterate.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Residuals {
    pub(super) primal: f64,
    pub(super) dual: f64,
    pub(super) mu: f64,
    /// Farkas value over Λ, and homogeneous residual over Λ, and Λ itself.
    pub(super) farkas: f64,
    pub(super) homog: f64,
    pub(super) dual_norm: f64,
    /// Largest |x|, |g| and largest |∇J| of the iterate (for the relative tolerances).
    pub(super) primal_norm: f64,
    pub(super) grad_norm: f64,
}
