//! What the dual active-set iteration reads: the constant transformed data (built once)
//! and the per-tick vectors (written each solve without allocating).
//!
//! In the transformed variable v = Lᵀ U, with H = L Lᵀ, the condensed QP of DESIGN §3
//! becomes min ½‖v‖² + (L⁻¹ f)ᵀ v s.t. m_sᵀ v ≤ b_s with m_s = L⁻¹ g_sᵀ. H and G are
//! constant, so L and every m_s are computed once; a tick only needs L⁻¹ f (one
//! triangular solve) and b.

// Dense kernels read best as index loops over the math's subscripts.
#![allow(clippy::needless_range_loop)]

use nalgebra::{DMatrix, DVector};

use crate::condense::CondensedOcp;
use crate::problem::{OcpDims, OcpQp};
use crate::solvers::backend::BackendSetupError;

use super::factor::dot;

/// Constant data of every constraint side (one row of G U ≤ b).
#[derive(Debug, Clone)]
pub(super) struct Sides {
    pub dims: OcpDims,
    pub nv: usize,
    /// Lower Cholesky factor of H.
    pub l: DMatrix<f64>,
    /// nv × sides; column s is m_s = L⁻¹ g_sᵀ.
    pub m: DMatrix<f64>,
    /// ‖m_s‖.
    pub m_norm: Vec<f64>,
    pub stage: Vec<usize>,
    pub row: Vec<usize>,
    /// +1 upper side, −1 lower side.
    pub sign: Vec<f64>,
    /// L1 weight of a soft side; +∞ for a hard one (its multiplier is unbounded).
    pub weight: Vec<f64>,
    /// The other side of the same row, if it exists.
    pub partner: Vec<Option<usize>>,
    /// The same side one stage earlier (warm start, see [`super::WarmStart::Shifted`]).
    pub shifted: Vec<Option<usize>>,
}

impl Sides {
    pub fn new(cond: &CondensedOcp, qp: &OcpQp, pd_tol: f64) -> Result<Self, BackendSetupError> {
        let dims = cond.dims;
        let OcpDims {
            nu, n, ng, ng_terminal, ..
        } = dims;
        let nv = nu * n;
        let chol = cond
            .h
            .clone()
            .cholesky()
            .ok_or(BackendSetupError::NotPositiveDefinite { ratio: 0.0 })?;
        let l = chol.l();
        let max_h = (0..nv).map(|i| cond.h[(i, i)]).fold(0.0, f64::max);
        let min_pivot = (0..nv).map(|i| l[(i, i)] * l[(i, i)]).fold(f64::INFINITY, f64::min);
        let ratio = min_pivot / max_h;
        if ratio.is_nan() || ratio < pd_tol {
            return Err(BackendSetupError::NotPositiveDefinite { ratio });
        }
        let ns = cond.sides.len();
        let mut m = cond.g.transpose();
        if ns > 0 && !l.solve_lower_triangular_mut(&mut m) {
            return Err(BackendSetupError::NotPositiveDefinite { ratio: 0.0 });
        }
        let m_norm = (0..ns).map(|s| m.column(s).norm()).collect();
        let stage: Vec<usize> = cond.sides.iter().map(|s| s.stage).collect();
        let row: Vec<usize> = cond.sides.iter().map(|s| s.row).collect();
        let sign: Vec<f64> = cond.sides.iter().map(|s| f64::from(s.sign)).collect();
        let weight = cond
            .sides
            .iter()
            .map(|s| s.slack.map_or(f64::INFINITY, |v| cond.slack_weights[v]))
            .collect();
        // (stage, row, upper?) → side.
        let rows = ng.max(ng_terminal);
        let key = |k: usize, i: usize, up: bool| (k * rows + i) * 2 + usize::from(up);
        let mut index = vec![None; (n + 1) * rows.max(1) * 2];
        for s in 0..ns {
            index[key(stage[s], row[s], sign[s] > 0.0)] = Some(s);
        }
        let partner = (0..ns).map(|s| index[key(stage[s], row[s], sign[s] < 0.0)]).collect();
        // A terminal row may seed stage N − 1 when it is that stage's row (D_N = D, E = 0).
        let same_as_stage_row =
            |i: usize| i < ng && qp.d_terminal.row(i) == qp.d.row(i) && qp.e.row(i).iter().all(|&v| v == 0.0);
        let shifted = (0..ns)
            .map(|s| {
                let (k, i, up) = (stage[s], row[s], sign[s] > 0.0);
                match k {
                    0 => None,
                    k if k == n => same_as_stage_row(i).then(|| index[key(n - 1, i, up)]).flatten(),
                    k => index[key(k - 1, i, up)],
                }
            })
            .collect();
        Ok(Self {
            dims,
            nv,
            l,
            m,
            m_norm,
            stage,
            row,
            sign,
            weight,
            partner,
            shifted,
        })
    }

    pub fn len(&self) -> usize {
        self.stage.len()
    }

    /// m_s.
    pub fn m_col(&self, s: usize) -> &[f64] {
        &self.m.as_slice()[s * self.nv..(s + 1) * self.nv]
    }
}

/// The per-tick vectors.
#[derive(Debug, Clone)]
pub(super) struct Tick {
    /// f of the condensed QP.
    pub f: DVector<f64>,
    /// L⁻¹ f.
    pub vf: DVector<f64>,
    /// b of G U ≤ b, one per side (after the crossed-soft-bounds rewrite below).
    pub b: DVector<f64>,
    /// The signed bound sign·bound of each side: G U − b = sign·(D x + E u) − bnd.
    pub bnd: Vec<f64>,
    gx0: DVector<f64>,
}

impl Tick {
    pub fn new(nv: usize, ns: usize) -> Self {
        Self {
            f: DVector::zeros(nv),
            vf: DVector::zeros(nv),
            b: DVector::zeros(ns),
            bnd: vec![0.0; ns],
            gx0: DVector::zeros(ns),
        }
    }

    /// Writes f, L⁻¹ f and b for `qp`. Returns false when they are not finite.
    ///
    /// A soft row with lower > upper costs w·max(lower − g, g − upper) =
    /// w·(lower − upper)/2 + w·|g − mid|: both sides are moved to the midpoint, so that
    /// each side's multiplier is independently capped at w and the L1 penalty stays
    /// exact (up to the constant, which `OcpQp::objective` reports anyway).
    pub fn fill(&mut self, cond: &CondensedOcp, sides: &Sides, qp: &OcpQp) -> bool {
        cond.linear_term_into(qp, &mut self.f);
        cond.bounds_into(qp, &mut self.b);
        for s in 0..sides.len() {
            if let Some(p) = sides.partner[s] {
                if sides.weight[s].is_finite() && sides.sign[s] > 0.0 && self.b[s] + self.b[p] < 0.0 {
                    let mid = 0.5 * (self.b[s] - self.b[p]);
                    self.b[s] = mid;
                    self.b[p] = -mid;
                }
            }
        }
        self.gx0.gemv(1.0, &cond.g_x, &qp.x0, 0.0);
        for s in 0..sides.len() {
            self.bnd[s] = self.b[s] + self.gx0[s];
        }
        self.vf.copy_from(&self.f);
        let ok = sides.l.solve_lower_triangular_mut(&mut self.vf);
        ok && self.vf.iter().chain(self.b.iter()).all(|v| v.is_finite())
    }
}

/// G U − b for every side, from a rollout of U (O(N nx²), far cheaper than G U).
/// `inputs` is nu × N, `states` nx × (N + 1) and is overwritten.
pub(super) fn side_values(
    qp: &OcpQp,
    sides: &Sides,
    tick: &Tick,
    inputs: &DMatrix<f64>,
    states: &mut DMatrix<f64>,
    out: &mut [f64],
) {
    CondensedOcp::rollout(qp, inputs, states);
    let OcpDims { nx, nu, n, .. } = sides.dims;
    for s in 0..sides.len() {
        let (k, i) = (sides.stage[s], sides.row[s]);
        let mut g = 0.0;
        if k < n {
            for j in 0..nx {
                g += qp.d[(i, j)] * states[(j, k)];
            }
            for j in 0..nu {
                g += qp.e[(i, j)] * inputs[(j, k)];
            }
        } else {
            for j in 0..nx {
                g += qp.d_terminal[(i, j)] * states[(j, n)];
            }
        }
        out[s] = sides.sign[s] * g - tick.bnd[s];
    }
}

/// m_sᵀ v.
#[inline]
pub(super) fn m_dot(sides: &Sides, s: usize, v: &[f64]) -> f64 {
    dot(sides.m_col(s), v)
}
