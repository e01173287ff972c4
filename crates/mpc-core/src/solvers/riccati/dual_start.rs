//! The Riccati IPM's cold start when the unconstrained optimum violates a few rows: a
//! dual active-set method (Goldfarb & Idnani 1983) whose linear algebra is the
//! unconstrained Riccati factorisation computed once in `RiccatiIpm::new`. It solves the
//! MPC QP of DESIGN §3 (ZMP and COP-rate rows) within the real-time rules of §9: every
//! buffer is sized at construction and every loop is bounded.
//!
//! # Why
//!
//! The first constrained tick after a push has no previous active set to guess from, so
//! without this it runs the IPM: 7–12 iterations, each a factorisation. On a 0.5 m/s²
//! push only 1–9 rows end up active, and a dual method that adds them one at a time
//! needs about that many steps, each a Riccati vector pass (no factorisation) plus
//! O(|A| · rows) bookkeeping. DAQP does the same on the condensed form with dense
//! algebra; here the Hessian inverse is applied by the recursion, O(N) per row.
//!
//! # Method
//!
//! Write each active side j as s_j g_{r_j}(z) ≤ b_j (s = +1 and b = upper for an upper
//! side, s = −1 and b = −lower for a lower one). With the dynamics as the only
//! constraints, adding a multiplier λ_j moves the optimum along w_j, the response of the
//! unconstrained QP to a unit linear term on row r_j (a Riccati vector pass with the
//! unconstrained factors, [`row_response`]), so every row value is
//!
//!   g(λ) = g_free + Σ_j λ_j a_j,   a_j = s_j G w_j,
//!
//! and M_ij = −s_i a_j[r_i] = s_i s_j c_iᵀ K c_j is the (positive semidefinite) dual
//! Hessian on the active set. Each step picks the most violated side p, solves
//! M_AA y = M_Ap with the active set's Cholesky factor, and moves λ_p up by t and λ_A down
//! by t y: the active rows stay on their bounds, and p's violation falls by t σ,
//! σ = M_pp − M_pA y. The step is the smaller of the full one (violation / σ: p joins
//! the set) and the largest that keeps λ_A ≥ 0 (the blocking side leaves and p is kept).
//! For a strictly convex QP this ends, in exact arithmetic, at the solution.
//!
//! # Safeguards
//!
//! * Only hard rows (a soft row's multiplier is also bounded above, which this method
//!   does not handle): with any soft row the IPM runs.
//! * At most [`MAX_ACTIVE`] active sides and [`MAX_STEPS`] steps. The attempt stops as
//!   soon as the active sides plus the rows still violated exceed the cap, or the
//!   violated rows alone exceed half of it: a strong push (70–90 active rows at the
//!   solution, though its unconstrained optimum violates only 3–25) gets there within
//!   0–2 steps and goes to the IPM.
//! * No step direction (σ ≈ 0 and no multiplier to decrease) means the rows are
//!   infeasible: the IPM runs and reports it.
//! * The final point is recomputed from scratch by one more Riccati pass with the found
//!   multipliers and accepted only if every row is within its bounds and every active row
//!   on its bound, within the IPM's primal tolerance. Stationarity and the dynamics hold
//!   by construction, and λ ≥ 0 is kept by every step, so an accepted point is the QP's
//!   solution (the KKT conditions of a convex QP with R ≻ 0). A rejected one restores
//!   the unconstrained optimum and the IPM runs.

use super::active_set::{AT_LO, AT_UP, FREE};
use super::ipm::{init_primal, satisfies_rows, unconstrained_step};
use super::residuals::start_terms;
use super::size::Sz;
use super::steps::{add_primal_step, feedforward, solve_step};
use super::work::{Model, Work, LO, LOC, SOFT, UP};
use crate::linalg::{dot, gemv_add, gemv_t_add};
use crate::problem::ocp_qp::OcpQp;

/// Largest active set the dual start builds before it gives the QP to the IPM. A step
/// costs a Riccati vector pass plus |A| row passes, so 16 steps stay well under the ~10
/// IPM iterations they replace, and an attempt that fails wastes at most that. A larger
/// cap lets a push whose solution has more active sides (formulation E's first
/// constrained tick after the 0.5 m/s² push builds 24–28) spend longer in the attempt
/// than the IPM would take for the whole tick (BENCHMARKS.md).
pub(super) const MAX_ACTIVE: usize = 16;

/// Steps (adds and drops) before it gives up: bounds the attempt's cost (each step a
/// vector pass and the active set's bookkeeping) in a tick that may be sliced
/// (`QpBackend::start` with a budget).
const MAX_STEPS: usize = MAX_ACTIVE + 16;

/// σ below this fraction of M_pp: p's row is (numerically) a combination of the active
/// ones, and only a drop can make progress.
const DEPENDENT: f64 = 1e-12;

/// A side is picked only when it is violated by more than this fraction of the primal
/// tolerance (the verification allows the whole tolerance).
const PICK_FRACTION: f64 = 0.1;

/// The dual start's buffers, sized at construction.
#[derive(Debug, Clone)]
pub(super) struct DualWork {
    rows: usize,
    /// a_j of slot j at j · rows (slots 0..na active, slot na the side being added).
    cols: Vec<f64>,
    row: Vec<usize>,
    side: Vec<f64>,
    lambda: Vec<f64>,
    /// Lower Cholesky factor of M_AA, row-major with stride `MAX_ACTIVE`.
    chol: Vec<f64>,
    /// M_Ap, then L⁻¹ M_Ap.
    l: Vec<f64>,
    y: Vec<f64>,
    /// Row values of the current dual iterate, and their change per unit step.
    g: Vec<f64>,
    dg: Vec<f64>,
    /// Whether a row has an active side.
    member: Vec<bool>,
}

impl DualWork {
    pub(super) fn new(rows: usize) -> Self {
        let slots = MAX_ACTIVE + 1;
        Self {
            rows,
            cols: vec![0.0; slots * rows],
            row: vec![0; slots],
            side: vec![0.0; slots],
            lambda: vec![0.0; slots],
            chol: vec![0.0; MAX_ACTIVE * MAX_ACTIVE],
            l: vec![0.0; MAX_ACTIVE],
            y: vec![0.0; MAX_ACTIVE],
            g: vec![0.0; rows],
            dg: vec![0.0; rows],
            member: vec![false; rows],
        }
    }
}

/// The dual start from the unconstrained optimum. On entry `w.x`, `w.u` hold that
/// optimum, `w.g` its row values, the factors in `w` are the unconstrained ones and the
/// row terms are zero. `Some(steps)`: the solution is in `w.x`, `w.u`, `w.xb`, `w.ub`, its
/// active set in `w.act` (`act_valid`). `None`: the unconstrained optimum and its row
/// values are back in place for the IPM's start.
pub(super) fn solve<S: Sz>(sz: S, m: &Model, w: &mut Work, qp: &OcpQp, tol_primal: f64) -> Option<u32> {
    if sz.nx() > LOC || sz.nu() > LOC || w.flag.iter().any(|&f| f & SOFT != 0) {
        return None;
    }
    let (na, steps) = find_active_set(sz, m, w, tol_primal)?;
    if final_point(sz, m, w, qp, na, tol_primal) {
        return Some(steps);
    }
    // Rejected (roundoff): the IPM starts from the unconstrained optimum as usual.
    init_primal(m, w, qp, false);
    unconstrained_step(sz, m, w, qp, true);
    // Its row values, as `cold_start` had them (it already knows they are violated).
    let _ = satisfies_rows(w);
    None
}

/// The dual iteration: `Some((na, steps))` with the active sides and their multipliers
/// in `w.dual`'s slots 0..na. Leaves `w.x`, `w.u` and `w.g` untouched.
fn find_active_set<S: Sz>(sz: S, m: &Model, w: &mut Work, tol_primal: f64) -> Option<(usize, u32)> {
    let nr = w.dual.rows;
    w.dual.g.copy_from_slice(&w.g);
    w.dual.member.fill(false);
    let pick = PICK_FRACTION * tol_primal;
    let mut na = 0usize;
    let mut pending = false;
    for step in 0..MAX_STEPS {
        if !pending {
            let (violated, worst) = violations(w, pick);
            let Some((r, s)) = worst else {
                return Some((na, step as u32));
            };
            // Every violated row may still have to join: past the cap, or with half the
            // cap violated at once, the IPM is the faster way (a strong push's long
            // saturated arc shows up this way within a few steps, long before the set
            // itself is that large).
            if na + violated > MAX_ACTIVE || violated > MAX_ACTIVE / 2 {
                return None;
            }
            // The response to a unit linear term on row r, as the change of every row.
            row_response(sz, m, w, r);
            let d = &mut w.dual;
            for (a, &dg) in d.cols[na * nr..(na + 1) * nr].iter_mut().zip(&w.dg) {
                *a = s * dg;
            }
            d.row[na] = r;
            d.side[na] = s;
            d.lambda[na] = 0.0;
            pending = true;
        }
        let d = &mut w.dual;
        let (rp, sp) = (d.row[na], d.side[na]);
        let col_p = na * nr;
        // M_Ap, then l = L⁻¹ M_Ap and y = L⁻ᵀ l.
        for i in 0..na {
            d.l[i] = -d.side[i] * d.cols[col_p + d.row[i]];
        }
        for i in 0..na {
            let mut v = d.l[i];
            for j in 0..i {
                v -= d.chol[i * MAX_ACTIVE + j] * d.l[j];
            }
            d.l[i] = v / d.chol[i * MAX_ACTIVE + i];
        }
        for i in (0..na).rev() {
            let mut v = d.l[i];
            for j in i + 1..na {
                v -= d.chol[j * MAX_ACTIVE + i] * d.y[j];
            }
            d.y[i] = v / d.chol[i * MAX_ACTIVE + i];
        }
        let m_pp = -sp * d.cols[col_p + rp];
        let sigma = m_pp - d.l[..na].iter().map(|v| v * v).sum::<f64>();
        // Change of every row per unit step: a_p − Σ y_j a_j.
        d.dg.copy_from_slice(&d.cols[col_p..col_p + nr]);
        for j in 0..na {
            let yj = d.y[j];
            if yj != 0.0 {
                for (v, &a) in d.dg.iter_mut().zip(&d.cols[j * nr..(j + 1) * nr]) {
                    *v -= yj * a;
                }
            }
        }
        // s g ≤ b with b = upper (s = +1) or −lower (s = −1).
        let bound = if sp > 0.0 { w.bound[1][rp] } else { -w.bound[0][rp] };
        let violation = sp * d.g[rp] - bound;
        let t_full = if sigma > DEPENDENT * m_pp.abs() && sigma.is_finite() {
            violation.max(0.0) / sigma
        } else {
            f64::INFINITY
        };
        let mut t_drop = f64::INFINITY;
        let mut blocking = usize::MAX;
        for j in 0..na {
            if d.y[j] > 0.0 {
                let t = d.lambda[j] / d.y[j];
                if t < t_drop {
                    t_drop = t;
                    blocking = j;
                }
            }
        }
        if !(t_full.is_finite() || t_drop.is_finite()) {
            // No direction: the hard rows have no common point (the IPM will say so).
            return None;
        }
        let t = t_full.min(t_drop);
        for (g, &v) in d.g.iter_mut().zip(&d.dg) {
            *g += t * v;
        }
        for j in 0..na {
            d.lambda[j] -= t * d.y[j];
        }
        d.lambda[na] += t;
        if t_full <= t_drop {
            // p joins: L gains the row (lᵀ, √σ).
            for j in 0..na {
                d.chol[na * MAX_ACTIVE + j] = d.l[j];
            }
            d.chol[na * MAX_ACTIVE + na] = sigma.sqrt();
            d.member[rp] = true;
            na += 1;
            pending = false;
        } else {
            // The blocking side leaves (λ exactly 0); the slots after it, p's included,
            // move down one, and M_AA is factorised again.
            d.member[d.row[blocking]] = false;
            for j in blocking..na {
                d.cols.copy_within((j + 1) * nr..(j + 2) * nr, j * nr);
                d.row[j] = d.row[j + 1];
                d.side[j] = d.side[j + 1];
                d.lambda[j] = d.lambda[j + 1];
            }
            na -= 1;
            if !refactor(d, na) {
                return None;
            }
        }
    }
    None
}

/// How many rows without an active side are violated by more than `pick`, and the most
/// violated side among them: (row, s).
fn violations(w: &Work, pick: f64) -> (usize, Option<(usize, f64)>) {
    let d = &w.dual;
    let mut best: Option<(usize, f64)> = None;
    let mut worst = pick;
    let mut count = 0;
    for r in 0..d.rows {
        if d.member[r] {
            continue;
        }
        let f = w.flag[r];
        let g = d.g[r];
        let below = if f & LO != 0 {
            w.bound[0][r] - g
        } else {
            f64::NEG_INFINITY
        };
        let above = if f & UP != 0 {
            g - w.bound[1][r]
        } else {
            f64::NEG_INFINITY
        };
        if below > pick || above > pick {
            count += 1;
        }
        if below > worst {
            worst = below;
            best = Some((r, -1.0));
        }
        if above > worst {
            worst = above;
            best = Some((r, 1.0));
        }
    }
    (count, best)
}

/// `w.dg` = G w_r: the change of every row value when the unconstrained QP (the dynamics
/// only, x_0 fixed) gets a unit linear term on row r. The Riccati vector pass of
/// `solve_step` specialised to that right-hand side: the backward pass starts at r's
/// stage (every later vector is zero), and the multipliers of the dynamics are not
/// formed.
fn row_response<S: Sz>(sz: S, m: &Model, w: &mut Work, r: usize) {
    let (nx, nu, n, ng, ngt) = (sz.nx(), sz.nu(), m.n, m.ng, m.ngt);
    let (mut yb, mut pb, mut qb) = ([0.0; LOC], [0.0; LOC], [0.0; LOC]);
    let (y, p, qu) = (&mut yb[..nx], &mut pb[..nx], &mut qb[..nu]);
    // Backward: p_{k+1} and the stage the term enters at.
    let (stage, row) = (r / ng, r % ng);
    let top = if stage >= n {
        // Terminal row: p_N = d_N.
        p.copy_from_slice(&m.dnrow[(r - n * ng) * nx..(r - n * ng + 1) * nx]);
        n
    } else {
        p.fill(0.0);
        stage + 1
    };
    w.kv[top.min(n) * nu..].fill(0.0);
    for k in (0..top).rev() {
        y.copy_from_slice(p);
        qu.fill(0.0);
        gemv_t_add(m.b_at(k), nx, nu, y, qu);
        let here = k == stage && stage < n;
        if here {
            for (q, &e) in qu.iter_mut().zip(&m.erow[row * nu..(row + 1) * nu]) {
                *q += e;
            }
        }
        feedforward(
            &w.lm[k * nu * nu..(k + 1) * nu * nu],
            &w.dinv[k * nu..(k + 1) * nu],
            qu,
            &mut w.kv[k * nu..(k + 1) * nu],
        );
        if k == 0 {
            break;
        }
        p.fill(0.0);
        gemv_t_add(&m.a, nx, nx, y, p);
        gemv_t_add(&w.km[k * nu * nx..(k + 1) * nu * nx], nu, nx, qu, p);
        if here {
            for (v, &d) in p.iter_mut().zip(&m.drow[row * nx..(row + 1) * nx]) {
                *v += d;
            }
        }
    }
    // Forward rollout from Δx_0 = 0.
    let (mut xb, mut xnb, mut ub) = ([0.0; LOC], [0.0; LOC], [0.0; LOC]);
    let (dx, dxn, du) = (&mut xb[..nx], &mut xnb[..nx], &mut ub[..nu]);
    for k in 0..n {
        du.copy_from_slice(&w.kv[k * nu..(k + 1) * nu]);
        if k > 0 {
            gemv_add(&w.km[k * nu * nx..(k + 1) * nu * nx], nu, nx, dx, du);
        }
        for i in 0..ng {
            w.dg[k * ng + i] = dot(&m.drow[i * nx..(i + 1) * nx], dx) + dot(&m.erow[i * nu..(i + 1) * nu], du);
        }
        dxn.fill(0.0);
        gemv_add(&m.a, nx, nx, dx, dxn);
        gemv_add(m.b_at(k), nx, nu, du, dxn);
        dx.copy_from_slice(dxn);
    }
    for i in 0..ngt {
        w.dg[n * ng + i] = dot(&m.dnrow[i * nx..(i + 1) * nx], dx);
    }
}

/// Cholesky factor of M_AA from the stored columns (after a side left). False if M_AA
/// is not numerically positive definite.
fn refactor(d: &mut DualWork, na: usize) -> bool {
    let nr = d.rows;
    for i in 0..na {
        for j in 0..=i {
            // M_ij = −s_i a_j[r_i], symmetrised.
            let mij = -0.5 * (d.side[i] * d.cols[j * nr + d.row[i]] + d.side[j] * d.cols[i * nr + d.row[j]]);
            let mut v = mij;
            for k in 0..j {
                v -= d.chol[i * MAX_ACTIVE + k] * d.chol[j * MAX_ACTIVE + k];
            }
            if i == j {
                if v.is_nan() || v <= 0.0 {
                    return false;
                }
                d.chol[i * MAX_ACTIVE + i] = v.sqrt();
            } else {
                d.chol[i * MAX_ACTIVE + j] = v / d.chol[j * MAX_ACTIVE + j];
            }
        }
    }
    true
}

/// The solution for the active sides in slots 0..na, computed afresh: from the initial
/// point, one Riccati pass with the unconstrained factors and the multipliers as linear
/// row terms. Checked against every bound; on success the point is in `w.x`, `w.u`,
/// `w.xb`, `w.ub` and its active set in `w.act`.
fn final_point<S: Sz>(sz: S, m: &Model, w: &mut Work, qp: &OcpQp, na: usize, tol_primal: f64) -> bool {
    init_primal(m, w, qp, false);
    let _ = start_terms(sz, m, w, qp);
    for j in 0..na {
        let d = &w.dual;
        w.cagg[d.row[j]] = d.side[j] * d.lambda[j];
    }
    solve_step(sz, m, w, false);
    for j in 0..na {
        w.cagg[w.dual.row[j]] = 0.0;
    }
    add_primal_step(w);
    for (g, d) in w.g.iter_mut().zip(&w.dg) {
        *g += d;
    }
    w.act.fill(FREE);
    for j in 0..na {
        let d = &w.dual;
        if d.lambda[j].is_nan() || d.lambda[j] < 0.0 {
            return false;
        }
        w.act[d.row[j]] = if d.side[j] > 0.0 { AT_UP } else { AT_LO };
    }
    for r in 0..w.flag.len() {
        let f = w.flag[r];
        let g = w.g[r];
        let ok = match w.act[r] {
            AT_LO => (g - w.bound[0][r]).abs() <= tol_primal,
            AT_UP => (g - w.bound[1][r]).abs() <= tol_primal,
            // NaN-safe: a NaN row value fails both tests.
            _ => {
                let below = f & LO != 0 && (g.is_nan() || g < w.bound[0][r] - tol_primal);
                let above = f & UP != 0 && (g.is_nan() || g > w.bound[1][r] + tol_primal);
                !(below || above)
            }
        };
        if !ok {
            return false;
        }
    }
    w.act_valid = true;
    w.xb.copy_from_slice(&w.x);
    w.ub.copy_from_slice(&w.u);
    true
}
