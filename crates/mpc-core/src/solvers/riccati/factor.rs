//! The backward Riccati factorisation with the current row weights, reusing the
//! unconstrained factors computed at construction where no row is weighted.

// Small dense kernels read best as index loops over the math's subscripts.
#![allow(clippy::needless_range_loop)]

use super::size::Sz;
use super::work::{Model, Work, LOC};
use crate::linalg::{dot, gemv, ldl, unit_lower_solve, unit_upper_solve};

/// The factors of the stages that carry no row weight, from the first such stage `top`
/// after the last weighted one (n + 1 if a terminal row is weighted): those are the
/// unconstrained problem's, computed once in `RiccatiIpm::new` (`Model::free`) and copied
/// into place here unless they already are (`Work::free_from`). A warm active-set solve
/// whose active rows sit in the first stages (a push's) then factorises those stages
/// only, and the unconstrained start none. Returns `top`; everything below it is
/// `factor`'s to compute. The stage factors are bit for bit those `factor` would compute
/// (the same code ran them with zero weights, which it skips).
pub(super) fn restore_unconstrained(m: &Model, w: &mut Work) -> usize {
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
pub(super) fn factor<S: Sz>(sz: S, m: &Model, w: &mut Work) -> bool {
    let (nx, nu, n, ng, ngt) = (sz.nx(), sz.nu(), m.n, m.ng, m.ngt);
    let (nxx, nux, nuu) = (nx * nx, nu * nx, nu * nu);
    // Stages from `top` on carry no row weight: theirs are the unconstrained factors.
    let top = restore_unconstrained(m, w);
    let a = &m.a[..nxx];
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
        let b = &m.b_at(k)[..nx * nu];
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
