//! Discretisation at the sampling period T (DESIGN §2, last paragraph).
//!
//! Exact zero-order hold uses the matrix exponential of the augmented matrix
//! [[A, B], [0, 0]] T, whose top blocks are (Ad, Bd). Formulation B is the
//! deliberately crude forward-Euler variant, Ad = I + T A, Bd = T B.

use nalgebra::{DMatrix, DVector, RowDVector};

use crate::error::ModelError;
use crate::problem::model::{Formulation, Output};
use crate::problem::params::Params;

/// Exact ZOH discretisation of x' = A x + B u at period `dt`.
pub fn zoh(a: &DMatrix<f64>, b: &DVector<f64>, dt: f64) -> (DMatrix<f64>, DVector<f64>) {
    let nx = a.nrows();
    let mut aug = DMatrix::zeros(nx + 1, nx + 1);
    aug.view_mut((0, 0), (nx, nx)).copy_from(&(a * dt));
    aug.view_mut((0, nx), (nx, 1)).copy_from(&(b * dt));
    let e = aug.exp();
    let ad = e.view((0, 0), (nx, nx)).into_owned();
    let bd = e.view((0, nx), (nx, 1)).column(0).into_owned();
    (ad, bd)
}

/// Forward-Euler discretisation, Ad = I + dt A, Bd = dt B.
pub fn euler(a: &DMatrix<f64>, b: &DVector<f64>, dt: f64) -> (DMatrix<f64>, DVector<f64>) {
    let nx = a.nrows();
    (DMatrix::identity(nx, nx) + a * dt, b * dt)
}

/// A formulation with its continuous and discrete matrices at one parameter set.
///
/// Built once; everything downstream (prediction matrices, QP, analysis, the MPC)
/// reads from it.
#[derive(Debug, Clone, PartialEq)]
pub struct LipmModel {
    pub formulation: Formulation,
    pub params: Params,
    /// Continuous state matrix.
    pub a: DMatrix<f64>,
    /// Continuous input column.
    pub b: DVector<f64>,
    /// Discrete state matrix at `params.dt`.
    pub ad: DMatrix<f64>,
    /// Discrete input column at `params.dt`.
    pub bd: DVector<f64>,
}

impl LipmModel {
    /// Validates the parameters and discretises the formulation (ZOH, or Euler for B).
    pub fn new(formulation: Formulation, params: &Params) -> Result<Self, ModelError> {
        params.validate()?;
        let (a, b) = formulation.continuous(params);
        let (ad, bd) = if formulation.uses_euler() {
            euler(&a, &b, params.dt)
        } else {
            zoh(&a, &b, params.dt)
        };
        if ad.iter().chain(bd.iter()).any(|v| !v.is_finite()) {
            return Err(ModelError::NonFinite(formulation));
        }
        Ok(Self {
            formulation,
            params: *params,
            a,
            b,
            ad,
            bd,
        })
    }

    /// Number of states.
    pub fn state_dim(&self) -> usize {
        self.formulation.state_dim()
    }

    /// Output row Cd for `output` (see [`Formulation::output_row`]).
    pub fn output_row(&self, output: Output) -> Result<RowDVector<f64>, ModelError> {
        self.formulation.output_row(output, &self.params)
    }

    /// One discrete step, x⁺ = Ad x + Bd u.
    pub fn step(&self, x: &DVector<f64>, u: f64) -> DVector<f64> {
        &self.ad * x + &self.bd * u
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Classical RK4 of x' = A x + B u with u held constant, `substeps` steps over dt.
    fn rk4(a: &DMatrix<f64>, b: &DVector<f64>, x0: &DVector<f64>, u: f64, dt: f64, substeps: usize) -> DVector<f64> {
        let h = dt / substeps as f64;
        let f = |x: &DVector<f64>| a * x + b * u;
        let mut x = x0.clone();
        for _ in 0..substeps {
            let k1 = f(&x);
            let k2 = f(&(&x + &k1 * (h / 2.0)));
            let k3 = f(&(&x + &k2 * (h / 2.0)));
            let k4 = f(&(&x + &k3 * h));
            x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
        x
    }

    #[test]
    fn zoh_matches_fine_rk4_for_every_exact_formulation() {
        for params in [Params::default(), Params::default().zc(0.8).dt(0.05)] {
            for f in Formulation::ALL.into_iter().filter(|f| !f.uses_euler()) {
                let m = LipmModel::new(f, &params).unwrap();
                let nx = m.state_dim();
                let x0 = DVector::from_fn(nx, |i, _| 0.3 - 0.17 * i as f64);
                let u = 0.7;
                let exact = m.step(&x0, u);
                let reference = rk4(&m.a, &m.b, &x0, u, params.dt, 1000);
                let err = (&exact - &reference).amax() / reference.amax();
                assert!(err < 1e-12, "{f} dt={}: relative error {err:e}", params.dt);
            }
        }
    }

    #[test]
    fn b_differs_from_a_only_by_discretisation() {
        let p = Params::default();
        let a = LipmModel::new(Formulation::A, &p).unwrap();
        let b = LipmModel::new(Formulation::B, &p).unwrap();
        assert_eq!((&a.a, &a.b), (&b.a, &b.b));
        let (ad_e, bd_e) = euler(&a.a, &a.b, p.dt);
        assert_eq!((&b.ad, &b.bd), (&ad_e, &bd_e));
        let (ad_z, bd_z) = zoh(&b.a, &b.b, p.dt);
        assert_eq!((&a.ad, &a.bd), (&ad_z, &bd_z));
        // They do differ, at second order in dt: |Ad_zoh - Ad_euler| ~ dt² |A²| / 2.
        let gap = (&a.ad - &b.ad).amax();
        let expected = p.dt.powi(2) * (&a.a * &a.a).amax() / 2.0;
        assert!(
            gap > 0.5 * expected && gap < 2.0 * expected,
            "gap {gap:e} vs {expected:e}"
        );
    }

    #[test]
    fn invalid_params_are_rejected() {
        assert!(LipmModel::new(Formulation::D, &Params::default().dt(0.0)).is_err());
        assert!(matches!(
            LipmModel::new(Formulation::C, &Params::default().zc(1e-300).dt(1e3)),
            Err(ModelError::NonFinite(Formulation::C))
        ));
    }
}
