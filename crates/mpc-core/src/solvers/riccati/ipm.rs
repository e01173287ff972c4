//! The interior-point iteration: the start (unconstrained optimum, warm active set,
//! dual start), the Mehrotra predictor-corrector loop and its stopping rules.

// Small dense kernels read best as index loops over the math's subscripts.
#![allow(clippy::needless_range_loop)]

use super::factor::factor;
use super::residuals::{residuals, start_terms};
use super::settings::IpmSettings;
use super::size::Sz;
use super::steps::{add_primal_step, init_rows, row_deltas, row_rhs_corrector, solve_step, take_step};
use super::work::{Model, Residuals, Work, LO, SIDE, SOFT, UP};
use super::{active_set, dual_start, RiccatiIpm, SolvePath};
use crate::linalg::dot;

use crate::problem::OcpQp;
use crate::solvers::backend::{QpStatus, SolveInfo};

/// Iterations without a better iterate after which a nearly converged solve stops.
pub(super) const STALL_ITERS: u32 = 5;

/// Primal-dual active-set corrections of the warm guess before the IPM takes over
/// (module `active_set`).
pub(super) const WARM_CORRECTIONS: usize = 3;

/// Ticks of the controller's fast path after which the last active set is no longer
/// tried as a guess (`QpBackend::skip_tick`). A constrained tick after a quiet stretch is
/// a new push, whose active set the old one rarely is: such a guess is rejected after
/// all four solves (the first and every correction), which cost more than the IPM
/// saves. The humanoid's lateral QPs, which alternate with fast-path ticks, keep theirs
/// (1–2 old).
pub(super) const MAX_GUESS_AGE: usize = 4;

/// The path of a solve that ended in `cold_start`.
pub(super) fn cold_path(status: QpStatus) -> SolvePath {
    match status {
        QpStatus::FastPath => SolvePath::Unconstrained,
        QpStatus::Solved => SolvePath::DualStart,
        _ => SolvePath::NoStart,
    }
}

/// What the iteration carries from one Newton iteration to the next, besides `Work`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Run {
    pub(super) pscale: f64,
    pub(super) dscale: f64,
    pub(super) comp_tol: f64,
    pub(super) best: f64,
    pub(super) since_best: u32,
    pub(super) iterations: u32,
    /// The warm active set's attempt, before the IPM proper (None: the IPM runs).
    pub(super) warm: Option<WarmAttempt>,
}

/// The warm active set's attempt in progress (module `active_set`): its tolerances and the
/// equality-constrained solves made so far. Each solve counts as one iteration of a
/// slice's budget.
#[derive(Debug, Clone, Copy)]
pub(super) struct WarmAttempt {
    pub(super) tol: active_set::Tolerances,
    pub(super) solves: u32,
}

impl RiccatiIpm {
    /// Everything before the first Newton iteration: loads the per-tick data, detects
    /// trivial infeasibility, takes the unconstrained start (and the fast path) and sets
    /// the rows' slacks and duals. `Some` when the solve already ended.
    pub(super) fn begin_sized<S: Sz>(&mut self, sz: S, qp: &OcpQp) -> Option<SolveInfo> {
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
            init_rows(sz, m, w, &st, false);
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
    pub(super) fn solve_sized<S: Sz>(&mut self, sz: S, qp: &OcpQp) -> SolveInfo {
        match self.begin_sized(sz, qp) {
            Some(info) => info,
            None => self.iterate_sized(sz, qp, u32::MAX).unwrap_or(self.info),
        }
    }

    /// At most `max_steps` Newton iterations of the solve in progress; `Some` when it
    /// ended. Stopping between iterations and calling again gives the same iterates as
    /// one uninterrupted loop: everything carried over lives in `Run` and `Work`.
    pub(super) fn iterate_sized<S: Sz>(&mut self, sz: S, qp: &OcpQp, max_steps: u32) -> Option<SolveInfo> {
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
}

/// Copies bounds and row flags from `qp`; returns the primal and dual scales
/// (1 + max(|x0|, |finite bounds|), 1 + max(|q_lin|, |r_lin|, ρ)).
pub(super) fn load(m: &Model, w: &mut Work, qp: &OcpQp) -> (f64, f64) {
    let (n, ng, ngt) = (m.n, m.ng, m.ngt);
    let lo = qp.lower.as_slice();
    let up = qp.upper.as_slice();
    w.bound[0][..n * ng].copy_from_slice(lo);
    w.bound[1][..n * ng].copy_from_slice(up);
    w.bound[0][n * ng..].copy_from_slice(qp.lower_terminal.as_slice());
    w.bound[1][n * ng..].copy_from_slice(qp.upper_terminal.as_slice());
    let mut pscale = qp.x0.amax();
    let mut count = 0;
    w.has_soft = false;
    for r in 0..n * ng + ngt {
        let mut f = 0;
        for s in 0..2 {
            let b = w.bound[s][r];
            if b.is_finite() {
                f |= SIDE[s];
                pscale = pscale.max(b.abs());
                count += 1;
            }
        }
        if f != 0 && m.rho[r] > 0.0 {
            f |= SOFT;
            count += 1;
            w.has_soft = true;
        }
        w.flag[r] = f;
    }
    w.m = count;
    let dscale = qp.q_lin.amax().max(qp.r_lin.amax()).max(m.rho_max);
    (1.0 + pscale, 1.0 + dscale)
}

/// Hard rows that no point can satisfy: lower > upper, or a stage-0 row without input
/// coefficients whose constant D x0 lies outside its bounds.
pub(super) fn trivially_infeasible(m: &Model, w: &Work, qp: &OcpQp) -> bool {
    let (nx, nu, ng) = (m.nx, m.nu, m.ng);
    for r in 0..w.flag.len() {
        if m.rho[r] == 0.0 && w.flag[r] & (LO | UP) == (LO | UP) && w.bound[0][r] > w.bound[1][r] {
            return true;
        }
    }
    let x0 = qp.x0.as_slice();
    for i in 0..ng {
        if m.rho[i] > 0.0 || m.erow[i * nu..(i + 1) * nu].iter().any(|&e| e != 0.0) {
            continue;
        }
        let g = dot(&m.drow[i * nx..(i + 1) * nx], x0);
        if (w.flag[i] & LO != 0 && g < w.bound[0][i]) || (w.flag[i] & UP != 0 && g > w.bound[1][i]) {
            return true;
        }
    }
    false
}

/// Initial primal point: the previous solution (warm) or zero inputs and states; x_0 = x0
/// either way; π = 0.
pub(super) fn init_primal(m: &Model, w: &mut Work, qp: &OcpQp, warm: bool) {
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
pub(super) fn unconstrained_step<S: Sz>(sz: S, m: &Model, w: &mut Work, qp: &OcpQp, duals: bool) -> Option<Residuals> {
    start_step(sz, m, w, qp, duals, 0.0)
}

/// One Newton step from the initial point of [`init_primal`] on the cost plus
/// ½ `pull` (g − c)² on every two-sided row, c the middle of its bounds (0: no rows, the
/// unconstrained optimum), π's too when `duals`. The start point's terms, or None if the
/// factorisation fails.
fn start_step<S: Sz>(sz: S, m: &Model, w: &mut Work, qp: &OcpQp, duals: bool, pull: f64) -> Option<Residuals> {
    let start = start_terms(sz, m, w, qp);
    for r in 0..w.flag.len() {
        (w.wagg[r], w.cagg[r]) = if pull > 0.0 && w.flag[r] & (LO | UP) == (LO | UP) {
            let centre = 0.5 * (w.bound[0][r] + w.bound[1][r]);
            (pull, pull * (w.g[r] - centre))
        } else {
            (0.0, 0.0)
        };
    }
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
pub(super) fn tolerances(st: &IpmSettings, pscale: f64, dscale: f64, res: &Residuals) -> (f64, f64) {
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
pub(super) fn cold_start<S: Sz>(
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
    // Judged at the unconstrained optimum, before the dual start moves the point.
    let centred = w.has_soft && far_outside(w, m.ng);
    if st.dual_start {
        let (tol_primal, _) = tolerances(st, scales.0, scales.1, &start);
        if let Some(steps) = dual_start::solve(sz, m, w, qp, tol_primal) {
            return Err((QpStatus::Solved, steps));
        }
    }
    if centred && !centred_step(sz, m, w, qp, scales.1) {
        return Err((QpStatus::NumericalError, 0));
    }
    init_rows(sz, m, w, st, centred);
    Ok(())
}

/// Whether some two-sided row of the first stage (the rows of u_0, the command applied
/// now), at the current point (g, as `satisfies_rows` left it), lies outside its bounds
/// by more than their width: then the unconstrained optimum is a poor start (see
/// [`centred_step`]). Far violations deep in a long horizon alone (a 100 s plan) keep the
/// usual start: there it ends within 2e-6 of Clarabel, where the centred one stops 3e-5
/// away along the flat directions of R/Q = 1e-6 (the same objective to 1e-15).
fn far_outside(w: &Work, ng: usize) -> bool {
    (0..ng.min(w.flag.len())).any(|r| {
        let (lo, up) = (w.bound[0][r], w.bound[1][r]);
        w.flag[r] & (LO | UP) == (LO | UP) && (lo - w.g[r]).max(w.g[r] - up) > up - lo
    })
}

/// The IPM's start for a QP with soft rows whose unconstrained optimum lies far outside
/// their bounds ([`far_outside`]): replaces the primal iterate by the minimiser
/// of the cost plus ½ w0 (g − c)² on every two-sided row, c the middle of its bounds and
/// w0 the dual scale (for soft rows about ρ, the price of a unit of violation). It is the
/// kind of point Clarabel starts its QPs from (the cost plus ½‖Ax − b‖²), in one Riccati
/// factorisation and solve. The unconstrained optimum is a poor start when rows are far
/// violated: a fresh controller with the COM at 2–10 m/s commands COP rates of hundreds
/// of m/s there, and from it the IPM needed 45–85 iterations where from this point it
/// needs 13–19 (`tests/controller.rs`, the fast fresh starts). `false` if the
/// factorisation fails.
pub(super) fn centred_step<S: Sz>(sz: S, m: &Model, w: &mut Work, qp: &OcpQp, w0: f64) -> bool {
    init_primal(m, w, qp, false);
    start_step(sz, m, w, qp, true, w0).is_some()
}

/// Whether the rows of the current iterate (g after `solve_step`: g + Δg) lie within
/// every finite bound, soft rows included.
pub(super) fn satisfies_rows(w: &mut Work) -> bool {
    let mut ok = true;
    for r in 0..w.flag.len() {
        let g = w.g[r] + w.dg[r];
        w.g[r] = g;
        let f = w.flag[r];
        // NaN-safe: a NaN row value fails both tests.
        let below = g.is_nan() || g < w.bound[0][r];
        let above = g.is_nan() || g > w.bound[1][r];
        if (f & LO != 0 && below) || (f & UP != 0 && above) {
            ok = false;
        }
    }
    ok
}
