//! Setup validation and allocation-free evaluation shared by the [`OcpQp`] backends.
//!
//! Both backends check a problem the same way at construction ([`validate_setup`]) and
//! per solve ([`per_tick_data_ok`]), and report the objective and the constraint
//! violation of their answer with the same non-allocating loops ([`objective`],
//! [`max_violation`]), which follow `OcpQp::objective` and `OcpQp::max_violation`
//! term by term.

// Small dense kernels read best as index loops over the math's subscripts.
#![allow(clippy::needless_range_loop)]

use nalgebra::DMatrix;

use crate::linalg::{gemv, gemv_add};

use crate::problem::ocp_qp::{OcpDims, OcpQp};

/// Why a backend refuses an [`OcpQp`] at construction.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OcpSetupError {
    /// A matrix or vector does not have the size `dims` says, or a size is zero.
    #[error("bad problem sizes: {0}")]
    Dims(String),
    /// A constant matrix (A, B, Q, S, R, Q_N, D, E, D_N) or a soft weight is NaN or ±∞.
    #[error("`{0}` has non-finite entries")]
    NonFinite(&'static str),
    /// A Hessian block that must be symmetric is not (relative tolerance 1e-9).
    #[error("`{0}` is not symmetric")]
    NotSymmetric(&'static str),
    /// R must be symmetric positive definite (its Cholesky factorisation failed).
    #[error("input Hessian R is not positive definite")]
    InputHessianNotPositiveDefinite,
    /// The stage Hessian [[Q, Sᵀ], [S, R]] or the terminal Q_N is not positive semidefinite.
    #[error("`{0}` is not positive semidefinite (the QP would not be convex)")]
    NotConvex(&'static str),
    /// A soft weight is negative.
    #[error("soft weight `{name}`[{index}] = {value} is negative")]
    NegativeSoftWeight {
        name: &'static str,
        index: usize,
        value: f64,
    },
    /// The backend cannot take this problem's structure (a condensed backend and a
    /// stage-0 input matrix of its own, `OcpQp::b_initial`).
    #[error("this backend does not support {0}")]
    Unsupported(&'static str),
    /// A solver setting is out of range.
    #[error("setting `{name}` = {value} is invalid: {reason}")]
    BadSetting {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },
    /// The Clarabel backend's own setup failed.
    #[error("clarabel setup failed: {0}")]
    Clarabel(String),
    /// A settings update changed a field fixed at construction (`validate_as_update`).
    #[error(transparent)]
    SetupFieldChanged(#[from] poise_settings::SetupFieldChanged),
}

impl OcpSetupError {
    /// The first of the named solver settings that is not finite and > 0, as a
    /// [`OcpSetupError::BadSetting`].
    pub(crate) fn check_positive(settings: &[(&'static str, f64)]) -> Result<(), OcpSetupError> {
        for &(name, value) in settings {
            if !(value.is_finite() && value > 0.0) {
                return Err(OcpSetupError::BadSetting {
                    name,
                    value,
                    reason: "must be finite and > 0",
                });
            }
        }
        Ok(())
    }

    /// An iteration limit of at least one.
    pub(crate) fn check_max_iter(max_iter: u32) -> Result<(), OcpSetupError> {
        if max_iter == 0 {
            return Err(OcpSetupError::BadSetting {
                name: "max_iter",
                value: 0.0,
                reason: "must be >= 1",
            });
        }
        Ok(())
    }
}

fn all_finite(m: &DMatrix<f64>) -> bool {
    m.iter().all(|v| v.is_finite())
}

fn check_symmetric(m: &DMatrix<f64>, name: &'static str) -> Result<(), OcpSetupError> {
    let scale = m.amax().max(f64::MIN_POSITIVE);
    let n = m.nrows();
    for j in 0..n {
        for i in 0..j {
            if (m[(i, j)] - m[(j, i)]).abs() > 1e-9 * scale {
                return Err(OcpSetupError::NotSymmetric(name));
            }
        }
    }
    Ok(())
}

fn check_psd(m: DMatrix<f64>, name: &'static str) -> Result<(), OcpSetupError> {
    let scale = m.amax();
    if scale == 0.0 {
        return Ok(());
    }
    let sym = (&m + m.transpose()) * 0.5;
    let min = sym.symmetric_eigenvalues().min();
    if min < -1e-10 * scale {
        return Err(OcpSetupError::NotConvex(name));
    }
    Ok(())
}

/// The checks every backend runs at construction: sizes, finite constant matrices,
/// symmetric Hessians, R ≻ 0, convex stage and terminal costs, soft weights ≥ 0.
/// Allocates (eigenvalues); setup only.
pub fn validate_setup(qp: &OcpQp) -> Result<(), OcpSetupError> {
    qp.check_dims().map_err(OcpSetupError::Dims)?;
    let OcpDims { nx, nu, n, .. } = qp.dims;
    if nx == 0 || nu == 0 || n == 0 {
        return Err(OcpSetupError::Dims(format!(
            "nx = {nx}, nu = {nu} and n = {n} must all be >= 1"
        )));
    }
    let mats: [(&'static str, &DMatrix<f64>); 9] = [
        ("a", &qp.a),
        ("b", &qp.b),
        ("q", &qp.q),
        ("s", &qp.s),
        ("r", &qp.r),
        ("q_terminal", &qp.q_terminal),
        ("d", &qp.d),
        ("e", &qp.e),
        ("d_terminal", &qp.d_terminal),
    ];
    for (name, m) in mats {
        if !all_finite(m) {
            return Err(OcpSetupError::NonFinite(name));
        }
    }
    if qp.b_initial.as_ref().is_some_and(|b0| !all_finite(b0)) {
        return Err(OcpSetupError::NonFinite("b_initial"));
    }
    for (name, w) in [
        ("soft_weight", &qp.soft_weight),
        ("soft_weight_terminal", &qp.soft_weight_terminal),
    ] {
        for (index, &value) in w.iter().enumerate() {
            if !value.is_finite() {
                return Err(OcpSetupError::NonFinite(name));
            }
            if value < 0.0 {
                return Err(OcpSetupError::NegativeSoftWeight { name, index, value });
            }
        }
    }
    check_symmetric(&qp.q, "q")?;
    check_symmetric(&qp.r, "r")?;
    check_symmetric(&qp.q_terminal, "q_terminal")?;
    if qp.r.clone().cholesky().is_none() {
        return Err(OcpSetupError::InputHessianNotPositiveDefinite);
    }
    let mut h = DMatrix::zeros(nx + nu, nx + nu);
    h.view_mut((0, 0), (nx, nx)).copy_from(&qp.q);
    h.view_mut((nx, 0), (nu, nx)).copy_from(&qp.s);
    h.view_mut((0, nx), (nx, nu)).copy_from(&qp.s.transpose());
    h.view_mut((nx, nx), (nu, nu)).copy_from(&qp.r);
    check_psd(h, "[[q, sᵀ], [s, r]]")?;
    check_psd(qp.q_terminal.clone(), "q_terminal")?;
    Ok(())
}

/// Whether `qp` fits a backend built for `dims` (every matrix and vector of the right
/// size) and its per-tick data holds no NaN: x0 and the linear costs finite, bounds finite
/// or ±∞. Allocation-free (unlike `OcpQp::check_dims`, which formats its error).
pub fn per_tick_data_ok(qp: &OcpQp, dims: &OcpDims) -> bool {
    let OcpDims {
        nx,
        nu,
        n,
        ng,
        ng_terminal,
    } = *dims;
    let shapes_ok = qp.dims == *dims
        && qp.a.shape() == (nx, nx)
        && qp.b.shape() == (nx, nu)
        && qp.q.shape() == (nx, nx)
        && qp.s.shape() == (nu, nx)
        && qp.r.shape() == (nu, nu)
        && qp.q_terminal.shape() == (nx, nx)
        && qp.q_lin.shape() == (nx, n + 1)
        && qp.r_lin.shape() == (nu, n)
        && qp.d.shape() == (ng, nx)
        && qp.e.shape() == (ng, nu)
        && qp.lower.shape() == (ng, n)
        && qp.upper.shape() == (ng, n)
        && qp.soft_weight.len() == ng
        && qp.d_terminal.shape() == (ng_terminal, nx)
        && qp.lower_terminal.len() == ng_terminal
        && qp.upper_terminal.len() == ng_terminal
        && qp.soft_weight_terminal.len() == ng_terminal
        && qp.x0.len() == nx;
    if !shapes_ok {
        return false;
    }
    let finite = |s: &[f64]| s.iter().all(|v| v.is_finite());
    let not_nan = |s: &[f64]| s.iter().all(|v| !v.is_nan());
    finite(qp.x0.as_slice())
        && finite(qp.q_lin.as_slice())
        && finite(qp.r_lin.as_slice())
        && not_nan(qp.lower.as_slice())
        && not_nan(qp.upper.as_slice())
        && not_nan(qp.lower_terminal.as_slice())
        && not_nan(qp.upper_terminal.as_slice())
}

/// Row i of a column-major `rows × cols` matrix times x.
#[inline(always)]
fn row_dot(m: &[f64], rows: usize, i: usize, x: &[f64]) -> f64 {
    x.iter().enumerate().map(|(j, &xj)| m[i + j * rows] * xj).sum()
}

/// ½ xᵀ M x for a column-major square matrix.
#[inline(always)]
fn quad(m: &[f64], x: &[f64]) -> f64 {
    let n = x.len();
    let mut acc = 0.0;
    for j in 0..n {
        let mut col = 0.0;
        for i in 0..n {
            col += m[i + j * n] * x[i];
        }
        acc += col * x[j];
    }
    0.5 * acc
}

/// Calls `$f(qp, .., nx, nu)` with nx and nu as constants for the LIPM's sizes (nu = 1,
/// nx = 2..=4), so that the small loops of the inlined body unroll; run-time sizes
/// otherwise. These evaluations run once per solve, next to solvers whose own kernels
/// are monomorphised: generic loops over 4-vectors cost as much as a Riccati pass.
macro_rules! with_lipm_size {
    ($f:ident($qp:expr $(, $arg:expr)*)) => {
        match ($qp.dims.nx, $qp.dims.nu) {
            (2, 1) => $f($qp $(, $arg)*, 2, 1),
            (3, 1) => $f($qp $(, $arg)*, 3, 1),
            (4, 1) => $f($qp $(, $arg)*, 4, 1),
            (nx, nu) => $f($qp $(, $arg)*, nx, nu),
        }
    };
}

/// `OcpQp::objective` without allocating: `states` is nx × (N+1) and `inputs` nu × N,
/// both column-major slices. Stage-0 constants and soft penalties are included.
pub fn objective(qp: &OcpQp, states: &[f64], inputs: &[f64]) -> f64 {
    with_lipm_size!(objective_sized(qp, states, inputs))
}

#[inline(always)]
fn objective_sized(qp: &OcpQp, states: &[f64], inputs: &[f64], nx: usize, nu: usize) -> f64 {
    let OcpDims { n, ng, .. } = qp.dims;
    let (q, s, r, qn) = (
        qp.q.as_slice(),
        qp.s.as_slice(),
        qp.r.as_slice(),
        qp.q_terminal.as_slice(),
    );
    let (d, e) = (qp.d.as_slice(), qp.e.as_slice());
    let (ql, rl) = (qp.q_lin.as_slice(), qp.r_lin.as_slice());
    let (lo, up) = (qp.lower.as_slice(), qp.upper.as_slice());
    let mut j = 0.0;
    for k in 0..n {
        let x = &states[k * nx..(k + 1) * nx];
        let u = &inputs[k * nu..(k + 1) * nu];
        j += quad(q, x) + quad(r, u);
        for i in 0..nu {
            j += u[i] * row_dot(s, nu, i, x);
        }
        j += ql[k * nx..(k + 1) * nx].iter().zip(x).map(|(a, b)| a * b).sum::<f64>();
        j += rl[k * nu..(k + 1) * nu].iter().zip(u).map(|(a, b)| a * b).sum::<f64>();
        for i in 0..ng {
            let w = qp.soft_weight[i];
            if w != 0.0 {
                let g = row_dot(d, ng, i, x) + row_dot(e, ng, i, u);
                let v = (lo[i + k * ng] - g).max(g - up[i + k * ng]).max(0.0);
                j += w * v;
            }
        }
    }
    let x = &states[n * nx..(n + 1) * nx];
    j += quad(qn, x);
    j += ql[n * nx..(n + 1) * nx].iter().zip(x).map(|(a, b)| a * b).sum::<f64>();
    let ngt = qp.dims.ng_terminal;
    for i in 0..ngt {
        let w = qp.soft_weight_terminal[i];
        if w != 0.0 {
            let g = row_dot(qp.d_terminal.as_slice(), ngt, i, x);
            let v = (qp.lower_terminal[i] - g).max(g - qp.upper_terminal[i]).max(0.0);
            j += w * v;
        }
    }
    j
}

/// `OcpQp::max_violation` without allocating. `scratch` must hold at least nx values.
pub fn max_violation(qp: &OcpQp, states: &[f64], inputs: &[f64], scratch: &mut [f64]) -> f64 {
    with_lipm_size!(max_violation_sized(qp, states, inputs, scratch))
}

#[inline(always)]
fn max_violation_sized(qp: &OcpQp, states: &[f64], inputs: &[f64], scratch: &mut [f64], nx: usize, nu: usize) -> f64 {
    let OcpDims { n, ng, .. } = qp.dims;
    let (a, b) = (qp.a.as_slice(), qp.b.as_slice());
    let (d, e) = (qp.d.as_slice(), qp.e.as_slice());
    let (lo, up) = (qp.lower.as_slice(), qp.upper.as_slice());
    let mut worst = states[..nx]
        .iter()
        .zip(qp.x0.iter())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let next = &mut scratch[..nx];
    for k in 0..n {
        let x = &states[k * nx..(k + 1) * nx];
        let u = &inputs[k * nu..(k + 1) * nu];
        let b = match &qp.b_initial {
            Some(b0) if k == 0 => b0.as_slice(),
            _ => b,
        };
        gemv(a, nx, nx, x, next);
        gemv_add(b, nx, nu, u, next);
        for i in 0..nx {
            worst = worst.max((next[i] - states[(k + 1) * nx + i]).abs());
        }
        for i in 0..ng {
            if qp.soft_weight[i] == 0.0 {
                let g = row_dot(d, ng, i, x) + row_dot(e, ng, i, u);
                worst = worst.max(lo[i + k * ng] - g).max(g - up[i + k * ng]);
            }
        }
    }
    let x = &states[n * nx..(n + 1) * nx];
    let ngt = qp.dims.ng_terminal;
    for i in 0..ngt {
        if qp.soft_weight_terminal[i] == 0.0 {
            let g = row_dot(qp.d_terminal.as_slice(), ngt, i, x);
            worst = worst.max(qp.lower_terminal[i] - g).max(g - qp.upper_terminal[i]);
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;

    #[test]
    fn allocation_free_evaluation_matches_ocpqp() {
        let dims = OcpDims {
            nx: 3,
            nu: 2,
            n: 7,
            ng: 2,
            ng_terminal: 1,
        };
        let mut qp = OcpQp::zeros(dims);
        let f = |i: usize, j: usize, s: f64| ((i * 7 + j * 3) as f64 * s).sin();
        qp.a = DMatrix::from_fn(3, 3, |i, j| f(i, j, 0.7));
        qp.b = DMatrix::from_fn(3, 2, |i, j| f(i, j, 1.1));
        qp.q = DMatrix::identity(3, 3);
        qp.s = DMatrix::from_fn(2, 3, |i, j| 0.1 * f(i, j, 0.3));
        qp.r = DMatrix::identity(2, 2) * 2.0;
        qp.q_terminal = DMatrix::identity(3, 3) * 3.0;
        qp.q_lin = DMatrix::from_fn(3, 8, |i, j| f(i, j, 0.9));
        qp.r_lin = DMatrix::from_fn(2, 7, |i, j| f(i, j, 1.3));
        qp.d = DMatrix::from_fn(2, 3, |i, j| f(i, j, 0.2));
        qp.e = DMatrix::from_fn(2, 2, |i, j| f(i, j, 0.4));
        qp.lower = DMatrix::from_fn(2, 7, |i, j| -0.1 - 0.01 * (i + j) as f64);
        qp.upper = DMatrix::from_fn(2, 7, |i, j| if j == 3 { f64::INFINITY } else { 0.1 + 0.01 * i as f64 });
        qp.soft_weight = DVector::from_row_slice(&[0.0, 5.0]);
        qp.d_terminal = DMatrix::from_row_slice(1, 3, &[1.0, -1.0, 0.5]);
        qp.lower_terminal[0] = -0.05;
        qp.upper_terminal[0] = 0.05;
        qp.soft_weight_terminal[0] = 2.0;
        qp.x0 = DVector::from_row_slice(&[0.2, -0.1, 0.4]);
        let states = DMatrix::from_fn(3, 8, |i, j| if j == 0 { qp.x0[i] } else { f(i, j, 2.1) });
        let inputs = DMatrix::from_fn(2, 7, |i, j| f(i, j, 1.7));
        let j = objective(&qp, states.as_slice(), inputs.as_slice());
        let want = qp.objective(&states, &inputs);
        assert!((j - want).abs() <= 1e-13 * want.abs().max(1.0), "{j} vs {want}");
        let mut scratch = [0.0; 3];
        assert_eq!(
            max_violation(&qp, states.as_slice(), inputs.as_slice(), &mut scratch),
            qp.max_violation(&states, &inputs)
        );
        assert!(validate_setup(&qp).is_ok());
        assert!(per_tick_data_ok(&qp, &dims));
        qp.lower[(0, 2)] = f64::NAN;
        assert!(!per_tick_data_ok(&qp, &dims));
    }
}
