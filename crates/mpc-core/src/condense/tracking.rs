//! The condensed tracking QP of DESIGN §3,
//!
//!   min ½ Uᵀ H U + fᵀ U,  H = Btᵀ Bt + (R/Q) I,  f = Btᵀ (At x_k − Zref),
//!
//! split as HPIPM splits condensing: the matrices (H, Btᵀ At) once at construction,
//! the vector f per tick from the state and the reference, without allocating.

use nalgebra::{DMatrix, DVector};

use crate::error::ModelError;
use crate::problem::params::Params;
use crate::problem::prediction::PredictionMatrices;

/// Hessian and the constant parts of the gradient of the condensed QP.
#[derive(Debug, Clone, PartialEq)]
pub struct CondensedQp {
    /// H = Btᵀ Bt + (R/Q) I, N × N, symmetric positive definite in exact arithmetic.
    pub h: DMatrix<f64>,
    /// Btᵀ At, N × nx: the gradient's sensitivity to the state.
    pub bt_t_at: DMatrix<f64>,
    /// Bt itself, for the reference part −Btᵀ Zref.
    pub bt: DMatrix<f64>,
}

impl CondensedQp {
    pub fn new(pred: &PredictionMatrices, params: &Params) -> Self {
        let n = pred.horizon();
        // An explicit transpose lets the product run through nalgebra's blocked gemm;
        // `tr_mul` takes one dot product per entry and is ~10x slower at N = 2000.
        let bt_t = pred.bt.transpose();
        let mut h = &bt_t * &pred.bt;
        let ratio = params.input_weight_ratio();
        for i in 0..n {
            h[(i, i)] += ratio;
        }
        Self {
            h,
            bt_t_at: &bt_t * &pred.at,
            bt: pred.bt.clone(),
        }
    }

    /// Horizon length N (number of decision variables).
    pub fn horizon(&self) -> usize {
        self.h.nrows()
    }

    /// Writes f = Btᵀ At x − Btᵀ Zref into `f` without allocating.
    pub fn linear_term_into(
        &self,
        x: &DVector<f64>,
        zref: &DVector<f64>,
        f: &mut DVector<f64>,
    ) -> Result<(), ModelError> {
        let n = self.horizon();
        check_len("x", self.bt_t_at.ncols(), x.len())?;
        check_len("zref", n, zref.len())?;
        check_len("f", n, f.len())?;
        f.gemv_tr(-1.0, &self.bt, zref, 0.0);
        f.gemv(1.0, &self.bt_t_at, x, 1.0);
        Ok(())
    }

    /// Allocating convenience form of [`Self::linear_term_into`].
    pub fn linear_term(&self, x: &DVector<f64>, zref: &DVector<f64>) -> Result<DVector<f64>, ModelError> {
        let mut f = DVector::zeros(self.horizon());
        self.linear_term_into(x, zref, &mut f)?;
        Ok(f)
    }

    /// Value of ½ Uᵀ H U + fᵀ U.
    pub fn objective(&self, f: &DVector<f64>, u: &DVector<f64>) -> f64 {
        0.5 * u.dot(&(&self.h * u)) + f.dot(u)
    }
}

pub(crate) fn check_len(name: &'static str, expected: usize, got: usize) -> Result<(), ModelError> {
    if expected == got {
        Ok(())
    } else {
        Err(ModelError::WrongLength { name, expected, got })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::discretize::LipmModel;
    use crate::problem::model::{Formulation, Output};

    /// The condensed QP's objective equals the cost J / (2Q) of DESIGN §3, up to the
    /// constant ½|At x − Zref|², evaluated by direct prediction.
    #[test]
    fn objective_equals_tracking_cost() {
        let params = Params::default().r(1e-3).q(2.0);
        let model = LipmModel::new(Formulation::D, &params).unwrap();
        let n = 60;
        let pred = PredictionMatrices::new(&model, Output::Cop, n).unwrap();
        let qp = CondensedQp::new(&pred, &params);
        let x = DVector::from_row_slice(&[0.01, 0.2, -0.3, 0.02]);
        let zref = DVector::from_fn(n, |k, _| 0.1 * (k as f64 * 0.1).cos());
        let u = DVector::from_fn(n, |k, _| (k as f64 * 0.3).sin());
        let f = qp.linear_term(&x, &zref).unwrap();
        let free = &pred.at * &x - &zref;
        let z_err = &free + &pred.bt * &u;
        let cost = (params.q * z_err.norm_squared() + params.r * u.norm_squared()) / (2.0 * params.q);
        let qp_value = qp.objective(&f, &u) + 0.5 * free.norm_squared();
        assert!((cost - qp_value).abs() < 1e-10 * cost, "{cost} vs {qp_value}");
    }

    #[test]
    fn wrong_lengths_are_typed_errors() {
        let params = Params::default();
        let model = LipmModel::new(Formulation::C, &params).unwrap();
        let qp = CondensedQp::new(&PredictionMatrices::new(&model, Output::Cop, 10).unwrap(), &params);
        let err = qp.linear_term(&DVector::zeros(4), &DVector::zeros(10)).unwrap_err();
        assert_eq!(
            err,
            ModelError::WrongLength {
                name: "x",
                expected: 3,
                got: 4
            }
        );
        assert!(qp.linear_term(&DVector::zeros(3), &DVector::zeros(9)).is_err());
    }
}
