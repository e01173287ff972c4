//! Prediction matrices of DESIGN §3: stacking N steps of x⁺ = Ad x + Bd u, z = Cd x,
//!
//!   Z = At x_k + Bt U,   At row i = Cd Ad^i (i = 1..N),
//!   Bt[i][j] = Cd Ad^(i−j) Bd for j ≤ i (lower-triangular Toeplitz).
//!
//! Bt is Toeplitz, so it is filled from the N Markov parameters h_m = Cd Ad^m Bd,
//! which costs O(N nx²) plus the O(N²) copy, not O(N² nx²). The construction is the
//! one the state prediction of the condensed OCP uses too
//! ([`output_prediction`](crate::condense::states)).

use nalgebra::{DMatrix, DVector, RowDVector};

use crate::condense::states::{output_prediction, Association};
use crate::error::ModelError;
use crate::problem::discretize::LipmModel;
use crate::problem::model::Output;

/// At (N × nx) and Bt (N × N) for one output of one model.
#[derive(Debug, Clone, PartialEq)]
pub struct PredictionMatrices {
    pub output: Output,
    /// Free response: row i−1 is Cd Ad^i.
    pub at: DMatrix<f64>,
    /// Forced response, lower-triangular Toeplitz.
    pub bt: DMatrix<f64>,
}

impl PredictionMatrices {
    /// Builds At and Bt over `n` steps for `output`.
    pub fn new(model: &LipmModel, output: Output, n: usize) -> Result<Self, ModelError> {
        if n == 0 {
            return Err(crate::error::ConfigError::EmptyHorizon(n).into());
        }
        let c = model.output_row(output)?;
        Ok(Self::from_output_row(model, &c, output, n))
    }

    /// Builds At and Bt for an arbitrary output row `c` (labelled `output`), through the
    /// one prediction the condensed forms share (`condense::states`).
    pub fn from_output_row(model: &LipmModel, c: &RowDVector<f64>, output: Output, n: usize) -> Self {
        let nx = model.state_dim();
        let c = DMatrix::from_row_slice(1, nx, c.as_slice());
        let bd = DMatrix::from_column_slice(nx, 1, model.bd.as_slice());
        let (at, bt) = output_prediction(&c, &model.ad, &bd, n, Association::OutputFirst);
        Self { output, at, bt }
    }

    /// Horizon length N.
    pub fn horizon(&self) -> usize {
        self.bt.nrows()
    }

    /// Predicted outputs Z = At x + Bt U.
    pub fn predict(&self, x: &DVector<f64>, u: &DVector<f64>) -> DVector<f64> {
        &self.at * x + &self.bt * u
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::model::{Formulation, STUDY_ROWS};
    use crate::problem::params::Params;

    /// At/Bt equal a step-by-step simulation of the discrete system.
    #[test]
    fn prediction_equals_direct_simulation() {
        let params = Params::default();
        for (f, output) in STUDY_ROWS.into_iter().chain([(Formulation::D, Output::ComVelocity)]) {
            let model = LipmModel::new(f, &params).unwrap();
            for n in [1, 37, 250] {
                let pm = PredictionMatrices::new(&model, output, n).unwrap();
                let c = model.output_row(output).unwrap();
                let nx = model.state_dim();
                let x0 = DVector::from_fn(nx, |i, _| 0.05 * (i as f64 + 1.0) - 0.07);
                let u = DVector::from_fn(n, |k, _| (0.37 * k as f64).sin());
                let mut x = x0.clone();
                let mut sim = DVector::zeros(n);
                for k in 0..n {
                    x = model.step(&x, u[k]);
                    sim[k] = (&c * &x)[0];
                }
                let pred = pm.predict(&x0, &u);
                let rel = (&pred - &sim).norm() / sim.norm();
                assert!(rel < 1e-12, "{f}-{output} n={n}: relative error {rel:e}");
            }
        }
    }

    #[test]
    fn bt_is_lower_triangular_toeplitz() {
        let model = LipmModel::new(Formulation::D, &Params::default()).unwrap();
        let pm = PredictionMatrices::new(&model, Output::Cop, 20).unwrap();
        for i in 0..20 {
            for j in 0..20 {
                if j > i {
                    assert_eq!(pm.bt[(i, j)], 0.0);
                } else {
                    assert_eq!(pm.bt[(i, j)], pm.bt[(i - j, 0)]);
                }
            }
        }
    }

    #[test]
    fn unavailable_output_and_empty_horizon_are_errors() {
        let a = LipmModel::new(Formulation::A, &Params::default()).unwrap();
        assert!(PredictionMatrices::new(&a, Output::Cop, 10).is_err());
        assert!(PredictionMatrices::new(&a, Output::Cp, 0).is_err());
    }
}
