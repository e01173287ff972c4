//! The prediction every condensed form is built on (DESIGN §3): N steps of
//! x⁺ = A x + B u observed through y = C x, stacked as
//!
//!   Y = At x0 + Bt U,   block row i of At = C A^(i+1),
//!   block (i, j) of Bt = C A^(i−j) B for j ≤ i (block lower-triangular Toeplitz).
//!
//! [`output_prediction`] is the one implementation: the output prediction of the
//! numerical study ([`PredictionMatrices`](crate::PredictionMatrices), C one output row)
//! and the state prediction [`Condensing`] (C = I, Φ and Γ) of the condensed OCP both
//! call it. Bt is filled from the N Markov parameters C A^m B, which costs O(N nx²)
//! plus the O(N²) copy, not O(N² nx²).
//!
//! The one formula has two associations, and both are kept because rounding tells them
//! apart: the study forms (C A^m) B ([`Association::OutputFirst`]), and Table II's
//! condition numbers reach past 1/ε, where the rounding of that order decides the
//! value; the state prediction forms C (A^m B) ([`Association::InputFirst`]), on which
//! the condensed backends agree with the sparse ones to the tolerances of the
//! controller tests (with the other order, B-CP at N = 60 drifts past 1e-6).

use nalgebra::DMatrix;

use crate::problem::{OcpDims, OcpQp};

/// Which product of C A^m B the recursion walks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Association {
    /// (C A^m) B: the rows C A^m, walked by right multiplication with A.
    OutputFirst,
    /// C (A^m B): the columns A^m B (and A^m), walked by left multiplication with A.
    InputFirst,
}

/// At (p N × nx) and Bt (p N × nu N) of the outputs C x (C is p × nx) over `n` steps
/// of x⁺ = A x + B u; see the module documentation for the layout.
pub(crate) fn output_prediction(
    c: &DMatrix<f64>,
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    n: usize,
    association: Association,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let (p, nx) = c.shape();
    let nu = b.ncols();
    let mut at = DMatrix::zeros(p * n, nx);
    // Block m of `markov` is C A^m B.
    let mut markov = DMatrix::zeros(p * n, nu);
    match association {
        Association::OutputFirst => {
            // `row` walks C A^m.
            let mut row = c.clone();
            for i in 0..n {
                markov.view_mut((i * p, 0), (p, nu)).copy_from(&(&row * b));
                row = &row * a;
                at.view_mut((i * p, 0), (p, nx)).copy_from(&row);
            }
        }
        Association::InputFirst => {
            // `pow` walks A^m, `forced` A^m B.
            let mut pow = DMatrix::identity(nx, nx);
            let mut forced = b.clone();
            for i in 0..n {
                markov.view_mut((i * p, 0), (p, nu)).copy_from(&(c * &forced));
                forced = a * &forced;
                pow = a * &pow;
                at.view_mut((i * p, 0), (p, nx)).copy_from(&(c * &pow));
            }
        }
    }
    let mut bt = DMatrix::zeros(p * n, nu * n);
    for j in 0..n {
        bt.view_mut((j * p, j * nu), ((n - j) * p, nu))
            .copy_from(&markov.rows(0, (n - j) * p));
    }
    (at, bt)
}

/// Dense prediction of a stage-state trajectory: row i of `phi` and `gamma` give
/// x_i = Φ_i x0 + Γ_i U stacked (nx (N+1) rows).
#[derive(Debug, Clone)]
pub struct Condensing {
    /// nx (N+1) × nx.
    pub phi: DMatrix<f64>,
    /// nx (N+1) × nu N.
    pub gamma: DMatrix<f64>,
}

impl Condensing {
    /// Φ and Γ of `qp`'s dynamics: the output prediction of the states (C = I, in the
    /// input-first association), with
    /// x_0 = x0 on top.
    pub fn new(qp: &OcpQp) -> Self {
        let OcpDims { nx, nu, n, .. } = qp.dims;
        let (at, bt) = output_prediction(&DMatrix::identity(nx, nx), &qp.a, &qp.b, n, Association::InputFirst);
        let mut phi = DMatrix::zeros(nx * (n + 1), nx);
        let mut gamma = DMatrix::zeros(nx * (n + 1), nu * n);
        phi.view_mut((0, 0), (nx, nx)).fill_with_identity();
        phi.view_mut((nx, 0), (nx * n, nx)).copy_from(&at);
        gamma.view_mut((nx, 0), (nx * n, nu * n)).copy_from(&bt);
        Self { phi, gamma }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::{Formulation, LipmModel, Params};

    /// The two associations are one formula: for every study row they agree to
    /// rounding, and C = I reproduces a step-by-step rollout of the states.
    #[test]
    fn both_associations_give_one_prediction() {
        let params = Params::default();
        for (f, output) in crate::problem::STUDY_ROWS {
            let model = LipmModel::new(f, &params).unwrap();
            let nx = model.state_dim();
            let c = model.output_row(output).unwrap();
            let c = DMatrix::from_row_slice(1, nx, c.as_slice());
            let bd = DMatrix::from_column_slice(nx, 1, model.bd.as_slice());
            let n = 50;
            let (at1, bt1) = output_prediction(&c, &model.ad, &bd, n, Association::OutputFirst);
            let (at2, bt2) = output_prediction(&c, &model.ad, &bd, n, Association::InputFirst);
            let dat = (&at1 - &at2).amax();
            let dbt = (&bt1 - &bt2).amax();
            assert!(dat <= 1e-12 * at1.amax(), "{f}-{output}: At differs by {dat:e}");
            assert!(dbt <= 1e-12 * bt1.amax(), "{f}-{output}: Bt differs by {dbt:e}");
        }
        let model = LipmModel::new(Formulation::D, &params).unwrap();
        let nx = model.state_dim();
        let bd = DMatrix::from_column_slice(nx, 1, model.bd.as_slice());
        let n = 30;
        let (at, bt) = output_prediction(&DMatrix::identity(nx, nx), &model.ad, &bd, n, Association::InputFirst);
        let x0 = nalgebra::DVector::from_fn(nx, |i, _| 0.1 * i as f64 - 0.05);
        let u = nalgebra::DVector::from_fn(n, |k, _| (0.3 * k as f64).cos());
        let stacked = &at * &x0 + &bt * &u;
        let mut x = x0.clone();
        for k in 0..n {
            x = model.step(&x, u[k]);
            let err = (stacked.rows(k * nx, nx) - &x).amax();
            assert!(err <= 1e-12 * x.amax().max(1.0), "state {k}: {err:e}");
        }
    }
}
