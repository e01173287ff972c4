//! The condensed form of an [`OcpQp`] (DESIGN §3): states eliminated through the
//! dynamics, x = Φ x0 + Γ U, leaving the inputs U as the only variables,
//!
//!   min ½ Uᵀ H U + fᵀ U   s.t.   G U ≤ b,
//!
//! with H, G (and the state sensitivities of f and b) built once on the state prediction
//! [`Condensing`], f and b per tick.

use nalgebra::{DMatrix, DVector, DVectorView};

use super::states::Condensing;
use crate::problem::{OcpDims, OcpQp};

/// One side (lower or upper) of a constraint row at one stage, as a row of G U ≤ b.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConstraintSide {
    /// Stage k (N for the terminal rows).
    pub stage: usize,
    /// Row within the stage (or terminal) rows.
    pub row: usize,
    /// +1 for an upper bound, −1 for a lower bound.
    pub sign: i8,
    /// Index of the soft row's violation variable, if the row is soft.
    pub slack: Option<usize>,
}

/// H, f and G of the condensed problem, built from an `OcpQp`'s constant matrices.
///
/// Only sides whose bound is finite in the `OcpQp` given to `new` exist; later
/// bounds that are infinite on such a side are clamped to ±[`Self::FAR`].
#[derive(Debug, Clone)]
pub struct CondensedOcp {
    pub dims: OcpDims,
    pub condensing: Condensing,
    /// nu N × nu N.
    pub h: DMatrix<f64>,
    /// f = f_x x0 + Γᵀ q_stack + r_stack; f_x is nu N × nx.
    pub f_x: DMatrix<f64>,
    pub sides: Vec<ConstraintSide>,
    /// Signed constraint rows over U, one per side.
    pub g: DMatrix<f64>,
    /// Signed sensitivity of each side to x0: b = sign·bound − g_x x0.
    pub g_x: DMatrix<f64>,
    /// L1 weight of each violation variable.
    pub slack_weights: Vec<f64>,
}

impl CondensedOcp {
    /// A bound far beyond any COP or rate, used where a side exists but is unbounded
    /// at this tick (keeps the solver's structure fixed without infinite data).
    pub const FAR: f64 = 1e9;

    pub fn new(qp: &OcpQp) -> Self {
        let dims = qp.dims;
        let OcpDims {
            nx,
            nu,
            n,
            ng,
            ng_terminal,
        } = dims;
        let condensing = Condensing::new(qp);
        let nv = nu * n;
        let gamma_k = |k: usize| condensing.gamma.view((k * nx, 0), (nx, nv));
        let phi_k = |k: usize| condensing.phi.view((k * nx, 0), (nx, nx));
        let mut h = DMatrix::zeros(nv, nv);
        let mut f_x = DMatrix::zeros(nv, nx);
        for k in 1..=n {
            let qk = if k == n { &qp.q_terminal } else { &qp.q };
            let q_gamma = qk * gamma_k(k);
            h += gamma_k(k).transpose() * &q_gamma;
            f_x += q_gamma.transpose() * phi_k(k);
        }
        for k in 0..n {
            // u_kᵀ S x_k couples block row k with Γ_k and Φ_k.
            let s_gamma = &qp.s * gamma_k(k);
            let mut rows = h.view_mut((k * nu, 0), (nu, nv));
            rows += &s_gamma;
            let mut cols = h.view_mut((0, k * nu), (nv, nu));
            cols += s_gamma.transpose();
            let mut fx_rows = f_x.view_mut((k * nu, 0), (nu, nx));
            fx_rows += &qp.s * phi_k(k);
            let mut block = h.view_mut((k * nu, k * nu), (nu, nu));
            block += &qp.r;
        }
        let mut sides = Vec::new();
        let mut slack_weights = Vec::new();
        let mut add_row = |stage: usize, row: usize, lo: f64, hi: f64, weight: f64| {
            let slack = (weight > 0.0 && (lo.is_finite() || hi.is_finite())).then(|| {
                slack_weights.push(weight);
                slack_weights.len() - 1
            });
            for (sign, bound) in [(1i8, hi), (-1i8, lo)] {
                if bound.is_finite() {
                    sides.push(ConstraintSide {
                        stage,
                        row,
                        sign,
                        slack,
                    });
                }
            }
        };
        for k in 0..n {
            for i in 0..ng {
                add_row(k, i, qp.lower[(i, k)], qp.upper[(i, k)], qp.soft_weight[i]);
            }
        }
        for i in 0..ng_terminal {
            add_row(
                n,
                i,
                qp.lower_terminal[i],
                qp.upper_terminal[i],
                qp.soft_weight_terminal[i],
            );
        }
        let mut g = DMatrix::zeros(sides.len(), nv);
        let mut g_x = DMatrix::zeros(sides.len(), nx);
        for (s, side) in sides.iter().enumerate() {
            let sign = f64::from(side.sign);
            let (d_row, e_row) = if side.stage == n {
                (qp.d_terminal.row(side.row), None)
            } else {
                (qp.d.row(side.row), Some(qp.e.row(side.row)))
            };
            let mut g_row = d_row * gamma_k(side.stage);
            if let Some(e_row) = e_row {
                let mut block = g_row.columns_mut(side.stage * nu, nu);
                block += e_row;
            }
            g.row_mut(s).copy_from(&(g_row * sign));
            g_x.row_mut(s).copy_from(&(d_row * phi_k(side.stage) * sign));
        }
        Self {
            dims,
            condensing,
            h,
            f_x,
            sides,
            g,
            g_x,
            slack_weights,
        }
    }

    /// Writes f for this tick (allocation-free).
    pub fn linear_term_into(&self, qp: &OcpQp, f: &mut DVector<f64>) {
        let OcpDims { nx, nu, n, .. } = self.dims;
        f.copy_from_slice(qp.r_lin.as_slice());
        f.gemv(1.0, &self.f_x, &qp.x0, 1.0);
        let q_stack = DVectorView::from_slice(qp.q_lin.as_slice(), nx * (n + 1));
        f.gemv_tr(1.0, &self.condensing.gamma, &q_stack, 1.0);
        debug_assert_eq!(f.len(), nu * n);
    }

    /// Writes b (one entry per side) for this tick (allocation-free).
    pub fn bounds_into(&self, qp: &OcpQp, b: &mut DVector<f64>) {
        let n = self.dims.n;
        b.gemv(-1.0, &self.g_x, &qp.x0, 0.0);
        for (s, side) in self.sides.iter().enumerate() {
            let bound = match (side.stage == n, side.sign > 0) {
                (false, true) => qp.upper[(side.row, side.stage)],
                (false, false) => qp.lower[(side.row, side.stage)],
                (true, true) => qp.upper_terminal[side.row],
                (true, false) => qp.lower_terminal[side.row],
            };
            let signed = f64::from(side.sign) * bound;
            b[s] += if signed.is_finite() { signed } else { Self::FAR };
        }
    }

    /// States of a candidate U by rollout (exact, O(N nx²)).
    pub fn rollout(qp: &OcpQp, inputs: &DMatrix<f64>, states: &mut DMatrix<f64>) {
        let OcpDims { nx, n, .. } = qp.dims;
        states.column_mut(0).copy_from(&qp.x0);
        for k in 0..n {
            let b = qp.b_at(k);
            for i in 0..nx {
                let mut v = 0.0;
                for j in 0..nx {
                    v += qp.a[(i, j)] * states[(j, k)];
                }
                for j in 0..qp.dims.nu {
                    v += b[(i, j)] * inputs[(j, k)];
                }
                states[(i, k + 1)] = v;
            }
        }
    }
}
