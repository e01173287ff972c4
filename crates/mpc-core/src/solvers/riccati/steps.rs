//! The Newton step: the rows' slacks and duals, the Riccati vector pass and rollout,
//! the row deltas with the step to the boundary, and the step itself.

// Small dense kernels read best as index loops over the math's subscripts.
#![allow(clippy::needless_range_loop)]

use super::residuals::row_values;
use super::settings::IpmSettings;
use super::size::Sz;
use super::work::{Model, Work, LOC, SIDE, SIGN, SOFT};
use crate::linalg::{add_scaled_rows, dot, gemv_add, gemv_t_add, unit_lower_solve, unit_upper_solve};

/// k = −Q_uu⁻¹ q_u with stage k's LDLᵀ factors of Q_uu (`l`, and `dinv` = 1 / D): the
/// feed-forward term of the Riccati vector pass.
#[inline(always)]
pub(super) fn feedforward(l: &[f64], dinv: &[f64], qu: &[f64], kv: &mut [f64]) {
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
pub(super) fn add_primal_step(w: &mut Work) {
    for (x, d) in w.x.iter_mut().zip(&w.dx) {
        *x += d;
    }
    for (u, d) in w.u.iter_mut().zip(&w.du) {
        *u += d;
    }
}

/// Running minimum of the step to the boundary: α, or −t/Δt if t + α Δt < 0 (divides
/// only when the bound improves).
#[inline(always)]
pub(super) fn ratio(alpha: f64, t: f64, dt: f64) -> f64 {
    if t + alpha * dt < 0.0 {
        -t / dt
    } else {
        alpha
    }
}

/// Slacks t = max(h(z), thr0) (h with v for soft rows), violations v = the start's
/// violation + thr0, duals λ = μ0 / t; soft rows dual-feasible (λ_l + λ_u + λ_v = ρ);
/// then, from a `centred` start (`ipm::centred_step`) whose soft rows raised the mean
/// complementarity above μ0, every hard side's λ = mean / t.
pub(super) fn init_rows<S: Sz>(sz: S, m: &Model, w: &mut Work, st: &IpmSettings, centred: bool) {
    row_values(sz, m, &w.x, &w.u, &mut w.g);
    let thr = st.init_slack;
    let mu0 = st.init_mu;
    let mut comp = 0.0;
    for r in 0..w.flag.len() {
        let f = w.flag[r];
        let g = w.g[r];
        // From a centred start, a soft row's violation variable starts past the point's
        // violation, so that every side's slack t = h + v ≥ thr leaves no primal
        // residual: the start is feasible in (t, v), as an elastic-mode start should be.
        let cover = if f & SOFT != 0 && centred {
            let mut excess = 0.0f64;
            for s in 0..2 {
                if f & SIDE[s] != 0 {
                    excess = excess.max(-SIGN[s] * (g - w.bound[s][r]));
                }
            }
            Some(excess + thr)
        } else {
            None
        };
        for s in 0..2 {
            if f & SIDE[s] != 0 {
                let h = SIGN[s] * (g - w.bound[s][r]) + cover.unwrap_or(0.0);
                w.t[s][r] = h.max(thr);
                w.lam[s][r] = mu0 / w.t[s][r];
            } else {
                w.t[s][r] = 1.0;
                w.lam[s][r] = 0.0;
            }
        }
        if f & SOFT != 0 {
            // Dual feasibility in v from the start: λ_l + λ_u + λ_v = ρ with λ_v ≥ ρ/2.
            let rho = m.rho[r];
            let sum = w.lam[0][r] + w.lam[1][r];
            if sum > 0.5 * rho {
                let scale = 0.5 * rho / sum;
                w.lam[0][r] *= scale;
                w.lam[1][r] *= scale;
            }
            w.lv[r] = rho - w.lam[0][r] - w.lam[1][r];
            // Otherwise v = thr rather than the centred μ0 / λ_v (≈ 1e-4 for ρ = 1e3),
            // whose barrier makes v too stiff to grow where the row must end up violated
            // (50+ iterations instead of ~20 on pushed plans that are infeasible as hard).
            w.v[r] = cover.unwrap_or((mu0 / w.lv[r]).max(thr));
            comp += w.lv[r] * w.v[r];
        } else {
            w.lv[r] = 0.0;
            w.v[r] = 0.0;
        }
        for s in 0..2 {
            if f & SIDE[s] != 0 {
                comp += w.t[s][r] * w.lam[s][r];
            }
        }
    }
    // Soft rows start with λ_v v ~ ρ/2 · thr and more, hard sides with μ0: pairs a
    // factor 1e4 and more apart, and the hard ones, far closer to their boundary than
    // μ allows, cut every step short (45–85 iterations on the fast fresh starts). Hard
    // sides are raised to the mean, so that the start is centred.
    let mean = comp / w.m.max(1) as f64;
    if centred && mean > mu0 {
        for r in 0..w.flag.len() {
            let f = w.flag[r];
            if f & SOFT != 0 {
                continue;
            }
            for s in 0..2 {
                if f & SIDE[s] != 0 {
                    w.lam[s][r] = mean / w.t[s][r];
                }
            }
        }
    }
}

/// Row terms c (and δ of soft rows) of the corrector, with target σμ and the
/// second-order terms Δt_aff Δλ_aff of the predictor deltas still stored:
/// ℓ_j = (σμ − Δt_aff Δλ_aff) / t − W rp.
pub(super) fn row_rhs_corrector(m: &Model, w: &mut Work, smu: f64) {
    for r in 0..w.flag.len() {
        let f = w.flag[r];
        let mut e = [0.0; 2];
        for s in 0..2 {
            if f & SIDE[s] != 0 {
                e[s] = (smu - w.dt[s][r] * w.dlam[s][r]) * w.it[s][r] - w.weight[s][r] * w.rp[s][r];
            }
        }
        if f & SOFT != 0 {
            let ev = (smu - w.dv[r] * w.dlv[r]) * w.iv[r];
            let delta = e[0] + e[1] + ev - m.rho[r];
            w.delta[r] = delta;
            w.cagg[r] = -e[0] + e[1] + (w.weight[0][r] - w.weight[1][r]) * delta * w.sinv[r];
        } else {
            w.cagg[r] = -e[0] + e[1];
        }
    }
}

/// What a pass of [`row_deltas`] found.
pub(super) struct StepScan {
    /// Largest step in (0, cap] keeping slacks and multipliers ≥ 0.
    pub(super) alpha: f64,
    /// Σ (t Δλ + λ Δt) and Σ Δt Δλ, so that the complementarity after a step α is
    /// Σ t λ + α s1 + α² s2 (used for the predictor's μ_aff).
    pub(super) s1: f64,
    pub(super) s2: f64,
}

/// Δv, Δt, Δλ of every row from Δg (after `solve_step`), the largest feasible step and
/// the μ expansion. `smu` None: predictor; Some(σμ): corrector (reads the predictor's
/// deltas for the second-order term before overwriting them).
pub(super) fn row_deltas(w: &mut Work, smu: Option<f64>, cap: f64) -> StepScan {
    let corr = smu.is_some();
    let sm = smu.unwrap_or(0.0);
    let (mut a, mut s1, mut s2) = (cap, 0.0, 0.0);
    for r in 0..w.flag.len() {
        let f = w.flag[r];
        let dg = w.dg[r];
        let dv = if f & SOFT != 0 {
            (w.delta[r] - (w.weight[0][r] - w.weight[1][r]) * dg) * w.sinv[r]
        } else {
            0.0
        };
        for s in 0..2 {
            if f & SIDE[s] != 0 {
                let (t, l) = (w.t[s][r], w.lam[s][r]);
                let dt = SIGN[s] * dg + dv + w.rp[s][r];
                let target = if corr {
                    (sm - w.dt[s][r] * w.dlam[s][r]) * w.it[s][r]
                } else {
                    0.0
                };
                let dl = target - l - w.weight[s][r] * dt;
                w.dt[s][r] = dt;
                w.dlam[s][r] = dl;
                a = ratio(ratio(a, t, dt), l, dl);
                s1 += t * dl + l * dt;
                s2 += dt * dl;
            }
        }
        if f & SOFT != 0 {
            let (v, l) = (w.v[r], w.lv[r]);
            let target = if corr { (sm - w.dv[r] * w.dlv[r]) * w.iv[r] } else { 0.0 };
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

pub(super) fn take_step(w: &mut Work, a: f64) {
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
        for s in 0..2 {
            if f & SIDE[s] != 0 {
                w.t[s][r] += a * w.dt[s][r];
                w.lam[s][r] += a * w.dlam[s][r];
            }
        }
        if f & SOFT != 0 {
            w.v[r] += a * w.dv[r];
            w.lv[r] += a * w.dlv[r];
        }
    }
}

/// Backward vector pass and forward rollout for the current row terms c; fills dx, du
/// and dg, and dpi when `duals` (only the IPM's iterate carries π: the predictor, the
/// active-set solves and the dual start's point skip it, one P_{k+1} product a stage).
#[inline(never)]
pub(super) fn solve_step<S: Sz>(sz: S, m: &Model, w: &mut Work, duals: bool) {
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
    add_scaled_rows(&m.dnrow, &w.cagg[n * ng..n * ng + ngt], pnext);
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
        gemv_t_add(m.b_at(k), nx, nu, y, qu);
        add_scaled_rows(&m.erow, &w.cagg[k * ng..(k + 1) * ng], qu);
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
        add_scaled_rows(&m.drow, &w.cagg[k * ng..(k + 1) * ng], pnext);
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
        gemv_add(m.b_at(k), nx, nu, du, dxn);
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
