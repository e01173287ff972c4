//! The numerical study of DESIGN §4 (paper Table II, Figs 4–5).
//!
//! For each formulation, output and horizon it reports
//! - CN, the 2-norm condition number of the condensed Hessian H;
//! - EV, the spectral radius of the closed loop Ad − Bd K of the unconstrained MPC,
//!   K the first row of H⁻¹ Btᵀ At;
//! - the last row of Bt (how strongly each input moves the final output).
//!
//! Nothing is clamped or hidden: values past 1/ε are what double precision gives
//! and are flagged as such, because showing where each formulation breaks is the
//! point of the study. The large dense decompositions use faer, which is several
//! times faster than nalgebra's unblocked ones at N = 2000 (20 s horizons).

use faer::linalg::solvers::Solve;
use nalgebra::{DMatrix, RowDVector};
use rayon::prelude::*;

use crate::condense::tracking::CondensedQp;
use crate::error::ModelError;
use crate::problem::discretize::LipmModel;
use crate::problem::model::{Formulation, Output, STUDY_ROWS};
use crate::problem::params::Params;
use crate::problem::prediction::PredictionMatrices;

/// 1/ε of f64: a condition number past this leaves no correct digit in a solve.
pub const INV_EPS: f64 = 1.0 / f64::EPSILON;

/// The paper's horizons, s.
pub const DEFAULT_HORIZONS: [f64; 5] = [1.5, 2.5, 3.5, 4.5, 5.5];

/// One cell of the study: a (formulation, output) row at one horizon.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StudyCell {
    pub formulation: Formulation,
    pub output: Output,
    pub horizon_s: f64,
    pub n: usize,
    /// σ_max(H) / σ_min(H) as computed (NaN if the eigensolver did not converge).
    pub cn: f64,
    /// Spectral radius of Ad − Bd K as computed.
    pub ev: f64,
    /// `cn` is past 1/ε (or not a number): the computed value carries no digits.
    pub past_inv_eps: bool,
    /// Last row of Bt, length n.
    pub bt_last_row: Vec<f64>,
}

/// 2-norm condition number of a symmetric matrix, max |λ| / min |λ|.
///
/// For symmetric H the singular values are the |λ|, so this is σ_max/σ_min at the
/// cost of a symmetric eigenvalue solve. Returns NaN if the solver fails.
pub fn condition_number_symmetric(h: &DMatrix<f64>) -> f64 {
    let n = h.nrows();
    let hf = faer::Mat::<f64>::from_fn(n, n, |i, j| h[(i, j)]);
    match hf.self_adjoint_eigenvalues(faer::Side::Lower) {
        Ok(eigs) => {
            let (lo, hi) = eigs.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &l| {
                (lo.min(l.abs()), hi.max(l.abs()))
            });
            hi / lo
        }
        Err(_) => f64::NAN,
    }
}

/// K = first row of H⁻¹ Btᵀ At: u₀ = −K x is the unconstrained MPC's feedback.
///
/// Solved by LU with partial pivoting, not Cholesky, because the computed H of the
/// ill-conditioned formulations need not be numerically positive definite.
pub fn feedback_gain(qp: &CondensedQp) -> RowDVector<f64> {
    let n = qp.horizon();
    let nx = qp.bt_t_at.ncols();
    let hf = faer::Mat::<f64>::from_fn(n, n, |i, j| qp.h[(i, j)]);
    let rhs = faer::Mat::<f64>::from_fn(n, nx, |i, j| qp.bt_t_at[(i, j)]);
    let sol = hf.partial_piv_lu().solve(&rhs);
    RowDVector::from_fn(nx, |_, j| sol[(0, j)])
}

/// Spectral radius of a small square matrix (largest |eigenvalue|).
pub fn spectral_radius(m: &DMatrix<f64>) -> f64 {
    if m.iter().any(|v| !v.is_finite()) {
        return f64::NAN;
    }
    m.complex_eigenvalues().iter().map(|l| l.norm()).fold(0.0, f64::max)
}

/// Computes one study cell at horizon `n` steps.
pub fn study_cell(
    formulation: Formulation,
    output: Output,
    params: &Params,
    n: usize,
) -> Result<StudyCell, ModelError> {
    let model = LipmModel::new(formulation, params)?;
    let pred = PredictionMatrices::new(&model, output, n)?;
    let qp = CondensedQp::new(&pred, params);
    let cn = condition_number_symmetric(&qp.h);
    let k = feedback_gain(&qp);
    let closed_loop = &model.ad - &model.bd * &k;
    let ev = spectral_radius(&closed_loop);
    Ok(StudyCell {
        formulation,
        output,
        horizon_s: n as f64 * params.dt,
        n,
        cn,
        ev,
        past_inv_eps: cn.is_nan() || cn > INV_EPS,
        bt_last_row: pred.bt.row(n - 1).iter().copied().collect(),
    })
}

/// The whole study: every row of Table II at every horizon (seconds), in row-major
/// order (all horizons of A-CP first). Cells run in parallel on all cores.
pub fn analyze(params: &Params, horizons_s: &[f64]) -> Result<Vec<StudyCell>, ModelError> {
    params.validate()?;
    let steps = horizons_s
        .iter()
        .map(|&h| params.steps_for(h))
        .collect::<Result<Vec<_>, _>>()?;
    let cells: Vec<(Formulation, Output, usize)> = STUDY_ROWS
        .iter()
        .flat_map(|&(f, o)| steps.iter().map(move |&n| (f, o, n)))
        .collect();
    cells
        .into_par_iter()
        .map(|(f, o, n)| study_cell(f, o, params, n))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;

    #[test]
    fn condition_number_of_a_known_matrix() {
        let h = DMatrix::from_diagonal(&DVector::from_row_slice(&[4.0, 1.0, 0.5, 2.0]));
        assert!((condition_number_symmetric(&h) - 8.0).abs() < 1e-12);
    }

    /// K from LU must equal an independent Cholesky-based gain on a well-conditioned
    /// case. D conserves the LIPM residual xdd − w² (x − p) whatever the input (the
    /// push it measured persists in its prediction), so its closed loop keeps exactly
    /// one eigenvalue at 1: EV = 1 once the horizon is long enough to stabilise the COM.
    #[test]
    fn feedback_gain_matches_cholesky_and_d_keeps_its_invariant_mode() {
        let params = Params::default();
        let model = LipmModel::new(Formulation::D, &params).unwrap();
        let pred = PredictionMatrices::new(&model, Output::Cop, 250).unwrap();
        let qp = CondensedQp::new(&pred, &params);
        let k = feedback_gain(&qp);
        let chol = qp.h.clone().cholesky().unwrap();
        let reference = chol.solve(&qp.bt_t_at);
        let k_ref = reference.row(0);
        assert!((&k - k_ref).norm() < 1e-9 * k_ref.norm(), "{k} vs {k_ref}");
        let cell = study_cell(Formulation::D, Output::Cop, &params, 250).unwrap();
        assert!((cell.ev - 1.0).abs() < 1e-9, "D-COP EV = {}", cell.ev);
        assert!(!cell.past_inv_eps);
        // E, the same dynamics without the residual state, is strictly stable.
        let e = study_cell(Formulation::E, Output::Cop, &params, 250).unwrap();
        assert!(e.ev < 0.99, "E-COP EV = {}", e.ev);
    }

    #[test]
    fn study_covers_every_row_and_horizon_in_order() {
        let params = Params::default();
        let cells = analyze(&params, &[0.3, 0.5]).unwrap();
        assert_eq!(cells.len(), 20);
        for (i, c) in cells.iter().enumerate() {
            let (f, o) = STUDY_ROWS[i / 2];
            assert_eq!((c.formulation, c.output), (f, o));
            assert_eq!(c.n, [30, 50][i % 2]);
            assert_eq!(c.bt_last_row.len(), c.n);
        }
    }

    /// The qualitative result of Table II: C's CP tracking H is past 1/ε at 5.5 s,
    /// while D's COP tracking stays many orders of magnitude below.
    #[test]
    fn c_cp_breaks_down_where_d_cop_does_not() {
        let params = Params::default();
        let c = study_cell(Formulation::C, Output::Cp, &params, 550).unwrap();
        let d = study_cell(Formulation::D, Output::Cop, &params, 550).unwrap();
        assert!(c.past_inv_eps, "C-CP cn = {:e}", c.cn);
        assert!(!d.past_inv_eps && d.cn < 1e-6 * c.cn, "D-COP cn = {:e}", d.cn);
    }
}
