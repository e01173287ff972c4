//! Residuals of an iterate, and the row weights and terms of the next Newton step
//! computed in the same pass.

// Small dense kernels read best as index loops over the math's subscripts.
#![allow(clippy::needless_range_loop)]

use super::size::Sz;
use super::work::{Model, Residuals, Work, LOC, SIDE, SIGN, SOFT};
use crate::linalg::{amax, dot, fmax, gemv_add, gemv_t_add};

use crate::problem::OcpQp;

/// Row values g = D x + E u of the current iterate.
#[inline(always)]
pub(super) fn row_values<S: Sz>(sz: S, m: &Model, x: &[f64], u: &[f64], g: &mut [f64]) {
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

/// h −= Σ_i (λ_l − λ_u)_r c_i over the `count` constraint rows c_i of `rows` (row-major,
/// each `h.len()` long) whose multipliers start at index `first` of `lam`; a row with
/// `has_row[i]` false is all zero and is skipped.
#[inline(always)]
fn sub_net_rows(
    rows: &[f64],
    lam: &[Vec<f64>; 2],
    first: usize,
    count: usize,
    has_row: Option<&[bool]>,
    h: &mut [f64],
) {
    let width = h.len();
    for i in 0..count {
        if has_row.is_some_and(|has| !has[i]) {
            continue;
        }
        let r = first + i;
        let net = lam[0][r] - lam[1][r];
        let c = &rows[i * width..(i + 1) * width];
        for j in 0..width {
            h[j] -= c[j] * net;
        }
    }
}

/// Folds one stage block of the stationarity residual into the running maxima: the
/// cost gradient `grad`, the homogeneous part `homog_part` and their sum (the dual
/// residual).
#[inline(always)]
fn fold_stationarity(grad: &[f64], homog_part: &[f64], grad_norm: &mut f64, homog: &mut f64, rd: &mut f64) {
    for j in 0..grad.len() {
        *grad_norm = amax(*grad_norm, grad[j]);
        *homog = amax(*homog, homog_part[j]);
        *rd = amax(*rd, grad[j] + homog_part[j]);
    }
}

/// Residuals of the current iterate; fills g, rpl, rpu, gx, gu, bres as by-products.
#[inline(never)]
pub(super) fn residuals<S: Sz>(sz: S, m: &Model, w: &mut Work, qp: &OcpQp) -> Residuals {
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
        gemv_add(m.b_at(k), nx, nu, uk, hx);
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
        gemv_t_add(m.b_at(k), nx, nu, pik1, hu);
        sub_net_rows(&m.erow, &w.lam, k * ng, ng, Some(&m.has_e), hu);
        fold_stationarity(gul, hu, &mut grad_norm, &mut homog, &mut rd);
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
            sub_net_rows(&m.drow, &w.lam, k * ng, ng, None, hx);
            fold_stationarity(gxl, hx, &mut grad_norm, &mut homog, &mut rd);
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
        sub_net_rows(&m.dnrow, &w.lam, n * ng, ngt, None, hx);
        fold_stationarity(gxl, hx, &mut grad_norm, &mut homog, &mut rd);
    }
    for r in 0..w.flag.len() {
        let f = w.flag[r];
        let v = w.v[r];
        // Per side: its weight W = λ / t and predictor term ℓ = −W rp (0 when infinite).
        let (mut ws, mut e) = ([0.0; 2], [0.0; 2]);
        for s in 0..2 {
            if f & SIDE[s] != 0 {
                let (t, l) = (w.t[s][r], w.lam[s][r]);
                let h = SIGN[s] * (w.g[r] - w.bound[s][r]) + v;
                let rps = h - t;
                w.rp[s][r] = rps;
                rp = amax(rp, rps);
                comp += t * l;
                lam_h += l * h;
                lam_max = fmax(lam_max, l);
                let it = 1.0 / t;
                w.it[s][r] = it;
                ws[s] = l * it;
                e[s] = -ws[s] * rps;
            }
        }
        let [wl, wu] = ws;
        let [el, eu] = e;
        w.weight[0][r] = wl;
        w.weight[1][r] = wu;
        if f & SOFT != 0 {
            let lv = w.lv[r];
            comp += v * lv;
            lam_h += lv * v;
            lam_max = fmax(lam_max, lv);
            // Stationarity in v: ρ − λ_l − λ_u − λ_v (homogeneous part without ρ).
            let sum = w.lam[0][r] + w.lam[1][r] + lv;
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
pub(super) fn start_terms<S: Sz>(sz: S, m: &Model, w: &mut Work, qp: &OcpQp) -> Residuals {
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
