//! The Riccati IPM's warm active set: solve the QP a guessed active set defines, and keep
//! the point only if it is the solution.
//!
//! The guess (`IpmSettings::warm_active_set`, on by default) is the last solved QP's
//! active set one stage on per tick since (ticks the controller's fast path took count:
//! what that solve planned for stage k + s is this tick's stage k, s ticks later), up to
//! `MAX_GUESS_AGE` fast-path ticks old: an older one belongs to an earlier push. The
//! guess ages rather than being dropped on fast-path ticks because the humanoid stack's
//! lateral QPs alternate with fast-path ticks and would otherwise never have one.
//! Consecutive MPC ticks share most of their active sets, so inside a constrained
//! stretch one to three solves replace ~10 IPM iterations. The guess is not read from an
//! IPM iterate (λ > t) to polish the IPM's last iterations: before convergence weakly
//! active rows are misread, so such guesses are rejected where they would save most;
//! [`classify`] is that reading, used at convergence only.
//!
//! The equality-constrained QP of the guess is solved directly: one Riccati
//! factorisation in which each guessed-active row carries a quadratic penalty ρ (g − τ)²
//! (the same scalar row weight the IPM's barrier uses), and up to [`AL_UPDATES`] re-solves
//! with the same factors in which the targets τ move by the remaining violation (the
//! method of multipliers), until the rows sit on their bounds. The point is accepted only
//! if it satisfies the KKT conditions of the original QP within the IPM's own tolerances:
//!
//! * every hard row within its bounds, every guessed-active row on its bound,
//! * the multiplier of every active row of the right sign (λ = ρ (τ − g) for a lower
//!   side, ρ (g − τ) for an upper one), at most ρ_soft for a soft row,
//! * a soft row guessed violated still violated on the same side (its L1 term is then a
//!   linear one, ±ρ_soft g),
//!
//! stationarity and the dynamics holding exactly by construction (a Newton step of a
//! QP). For a convex QP with R ≻ 0 such a KKT point is the solution, so an accepted guess
//! gives the IPM's answer without its iterations. A rejected guess is corrected as a
//! primal-dual active-set method does (violated rows in, wrong-sign multipliers out) a
//! bounded number of times; after that the IPM runs as if nothing had been tried. OSQP's
//! solution polishing is the same idea on an ADMM iterate.

use super::factor::factor;
use super::size::Sz;
use super::steps::{add_primal_step, solve_step};
use super::work::{Model, Work, LO, SOFT, UP};

/// Row states of a guessed active set.
pub(super) const FREE: u8 = 0;
pub(super) const AT_LO: u8 = 1;
pub(super) const AT_UP: u8 = 2;
/// A soft row violated below its lower bound (its L1 penalty is linear there).
const OVER_LO: u8 = 3;
const OVER_UP: u8 = 4;

/// Multiplier updates after the first solve (each one a vector pass, no factorisation).
const AL_UPDATES: usize = 5;

/// Penalty weight of an active row relative to the cost's Hessian scale. Each multiplier
/// update shrinks a row's distance to its bound by roughly this factor, and the Riccati
/// factors lose about as many digits. On the LIPM's pushed ticks (N = 250): 1e4 needs
/// 3–4 updates and matches the cold IPM to 5e-9 in u; 1e5 needs 2 and matches to 2e-8;
/// 1e6 to 2e-7 and 1e8 to 4e-5 (roundoff).
const PENALTY: f64 = 1e5;

/// The multiplier-sign checks use this fraction of the dual tolerance: that tolerance is
/// scaled by the largest cost term (ρ_soft = 1e4 in the MPC), so taken whole it would
/// accept a wrong-sign multiplier of up to 1e-6. The multipliers ρ (τ − g) themselves are
/// exact to roundoff, so the tighter check costs nothing.
const DUAL_SIGN_FRACTION: f64 = 1e-3;

/// The IPM's tolerances for the current iterate (absolute: primal in row units, dual in
/// cost units).
#[derive(Debug, Clone, Copy)]
pub(super) struct Tolerances {
    pub primal: f64,
    pub dual: f64,
}

/// The active set an IPM iterate suggests, row by row into `out`: a side is active when
/// its multiplier exceeds its slack; a soft row is violated when its violation exceeds
/// its multiplier. At convergence this is the solution's active set.
pub(super) fn classify(w: &Work, out: &mut [u8]) {
    for (r, state) in out.iter_mut().enumerate() {
        let f = w.flag[r];
        let g = w.g[r];
        *state = if f & SOFT != 0 && w.v[r] > w.lv[r] {
            if f & LO != 0 && g < w.bound[0][r] {
                OVER_LO
            } else if f & UP != 0 && g > w.bound[1][r] {
                OVER_UP
            } else {
                FREE
            }
        } else if f & LO != 0 && w.lam[0][r] > w.t[0][r] {
            AT_LO
        } else if f & UP != 0 && w.lam[1][r] > w.t[1][r] {
            AT_UP
        } else {
            FREE
        };
    }
}

/// The last solve's active set moved on by `shift` stages, the ticks since that solve
/// (stage k takes stage k + shift's rows, the last stages the last one's, the terminal
/// rows theirs), as the guess for this tick's QP, whose preview has moved `shift` steps
/// since. False when it has no active row, or when the solve is a horizon old.
pub(super) fn guess_shifted(w: &mut Work, ng: usize, n: usize, shift: usize) -> bool {
    if shift >= n {
        return false;
    }
    for k in 0..n {
        let from = (k + shift).min(n - 1);
        w.act[k * ng..(k + 1) * ng].copy_from_slice(&w.act_last[from * ng..(from + 1) * ng]);
    }
    w.act[n * ng..].copy_from_slice(&w.act_last[n * ng..]);
    // A side that no longer exists (bounds may change between ticks) is not active.
    for r in 0..w.act.len() {
        let f = w.flag[r];
        let ok = match w.act[r] {
            AT_LO => f & LO != 0,
            AT_UP => f & UP != 0,
            OVER_LO => f & SOFT != 0 && f & LO != 0,
            OVER_UP => f & SOFT != 0 && f & UP != 0,
            _ => true,
        };
        if !ok {
            w.act[r] = FREE;
        }
    }
    w.act.iter().any(|&a| a != FREE)
}

/// What one equality-constrained solve of the guess did ([`active_set_step`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Step {
    /// The point met the KKT conditions: it is the solution, now in `x`, `u`, `xb`, `ub`.
    Accepted,
    /// Rejected, and the guess was corrected: another step may succeed.
    Corrected,
    /// Rejected with nothing left to correct (or a failed factorisation).
    Rejected,
}

/// One equality-constrained solve of the guess `w.act` from the current point (whose
/// gradients, dynamics residuals and row values `residuals` has just computed): accepted
/// if it passes the checks of the module docs, otherwise the guess is corrected as a
/// primal-dual active-set method does (violated free rows in, active rows with a
/// wrong-sign multiplier out). Overwrites the row terms `wagg`/`cagg`.
pub(super) fn active_set_step<S: Sz>(sz: S, m: &Model, w: &mut Work, tol: Tolerances) -> Step {
    let rho = PENALTY * m.hessian_scale;
    set_row_terms(m, w, rho);
    if !(factor(sz, m, w) && solve_with_updates(sz, m, w, rho, tol)) {
        return Step::Rejected;
    }
    if kkt_holds(m, w, rho, tol) {
        add_primal_step(w);
        // π is not formed: only the IPM's iterate needs it, and the solve ends here.
        w.xb.copy_from_slice(&w.x);
        w.ub.copy_from_slice(&w.u);
        return Step::Accepted;
    }
    if correct_guess(m, w, rho, tol) {
        Step::Corrected
    } else {
        Step::Rejected
    }
}

/// The row weights and terms of the penalised QP of `w.act` (targets on the bounds).
fn set_row_terms(m: &Model, w: &mut Work, rho: f64) {
    for r in 0..w.flag.len() {
        let (wr, cr) = match w.act[r] {
            AT_LO => {
                w.target[r] = w.bound[0][r];
                (rho, rho * (w.g[r] - w.bound[0][r]))
            }
            AT_UP => {
                w.target[r] = w.bound[1][r];
                (rho, rho * (w.g[r] - w.bound[1][r]))
            }
            // d/dg of ρ_s (lo − g) and of ρ_s (g − up).
            OVER_LO => (0.0, -m.rho[r]),
            OVER_UP => (0.0, m.rho[r]),
            _ => (0.0, 0.0),
        };
        w.wagg[r] = wr;
        w.cagg[r] = cr;
    }
}

/// One primal-dual active-set update of `w.act` from the rejected point g⁺ = g + Δg:
/// free rows that it violates become active on that side (a soft one too), active rows
/// whose multiplier has the wrong sign become free, soft active rows whose multiplier
/// exceeds ρ_soft become violated, violated soft rows back inside become active.
/// Returns whether anything changed.
fn correct_guess(m: &Model, w: &mut Work, rho: f64, tol: Tolerances) -> bool {
    let (p, d) = (tol.primal, DUAL_SIGN_FRACTION * tol.dual);
    let mut changed = false;
    for r in 0..w.flag.len() {
        let f = w.flag[r];
        let g = w.g[r] + w.dg[r];
        let soft = f & SOFT != 0;
        let next = match w.act[r] {
            AT_LO => {
                let lambda = rho * (w.target[r] - g);
                if lambda < -d {
                    FREE
                } else if soft && lambda > m.rho[r] + d {
                    OVER_LO
                } else {
                    AT_LO
                }
            }
            AT_UP => {
                let lambda = rho * (g - w.target[r]);
                if lambda < -d {
                    FREE
                } else if soft && lambda > m.rho[r] + d {
                    OVER_UP
                } else {
                    AT_UP
                }
            }
            OVER_LO if g > w.bound[0][r] + p => AT_LO,
            OVER_UP if g < w.bound[1][r] - p => AT_UP,
            FREE if f & LO != 0 && g < w.bound[0][r] - p => AT_LO,
            FREE if f & UP != 0 && g > w.bound[1][r] + p => AT_UP,
            state => state,
        };
        changed |= next != w.act[r];
        w.act[r] = next;
    }
    changed
}

/// The first solve and the multiplier updates: τ ← τ + (bound − g⁺) on every active row,
/// until each is on its bound within a tenth of the primal tolerance. False if the
/// step is not finite.
fn solve_with_updates<S: Sz>(sz: S, m: &Model, w: &mut Work, rho: f64, tol: Tolerances) -> bool {
    for update in 0..=AL_UPDATES {
        solve_step(sz, m, w, false);
        let mut worst: f64 = 0.0;
        for r in 0..w.flag.len() {
            let bound = match w.act[r] {
                AT_LO => w.bound[0][r],
                AT_UP => w.bound[1][r],
                _ => continue,
            };
            let off = bound - (w.g[r] + w.dg[r]);
            if !off.is_finite() {
                return false;
            }
            worst = worst.max(off.abs());
            if update < AL_UPDATES {
                w.target[r] += off;
                w.cagg[r] = rho * (w.g[r] - w.target[r]);
            }
        }
        if worst <= 1e-3 * tol.primal {
            return true;
        }
    }
    true
}

/// The KKT checks of the module docs on g⁺ = g + Δg.
fn kkt_holds(m: &Model, w: &Work, rho: f64, tol: Tolerances) -> bool {
    let (p, d) = (tol.primal, DUAL_SIGN_FRACTION * tol.dual);
    for r in 0..w.flag.len() {
        let f = w.flag[r];
        let g = w.g[r] + w.dg[r];
        if !g.is_finite() {
            return false;
        }
        let below = f & LO != 0 && g < w.bound[0][r] - p;
        let above = f & UP != 0 && g > w.bound[1][r] + p;
        let soft = f & SOFT != 0;
        let ok = match w.act[r] {
            AT_LO => {
                let lambda = rho * (w.target[r] - g);
                (w.bound[0][r] - g).abs() <= p && lambda >= -d && (!soft || lambda <= m.rho[r] + d)
            }
            AT_UP => {
                let lambda = rho * (g - w.target[r]);
                (g - w.bound[1][r]).abs() <= p && lambda >= -d && (!soft || lambda <= m.rho[r] + d)
            }
            OVER_LO => g <= w.bound[0][r] + p,
            OVER_UP => g >= w.bound[1][r] - p,
            // Free: inside the bounds (a soft row too: outside, its L1 term would act).
            _ => !below && !above,
        };
        if !ok {
            return false;
        }
    }
    true
}
