//! Every copy between nalgebra and numpy lives here, so the rest of the binding
//! never touches array layout.

use nalgebra::{DMatrix, DVector, RowDVector};
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1};
use poise_mpc_core::ModelError;
use pyo3::prelude::*;

use crate::error::ResultExt;

pub fn matrix<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]).into_pyarray(py)
}

/// A column vector as an (n, 1) array, so `Ad @ x + Bd @ u` reads as on paper.
pub fn column<'py>(py: Python<'py>, v: &DVector<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((v.len(), 1), |(i, _)| v[i]).into_pyarray(py)
}

/// A row vector as a (1, n) array.
pub fn row<'py>(py: Python<'py>, v: &RowDVector<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((1, v.len()), |(_, j)| v[j]).into_pyarray(py)
}

pub fn vector<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    Array1::from_vec(v.to_vec()).into_pyarray(py)
}

/// A 1-D float array of the expected length, copied into a `DVector`.
pub fn dvector(name: &'static str, a: &PyReadonlyArray1<'_, f64>, expected: usize) -> PyResult<DVector<f64>> {
    let view = a.as_array();
    if view.len() != expected {
        return Err(ModelError::WrongLength {
            name,
            expected,
            got: view.len(),
        })
        .py();
    }
    Ok(DVector::from_iterator(view.len(), view.iter().copied()))
}

/// Copies a 1-D array into a preallocated buffer after checking its length and
/// that every entry is finite.
pub fn fill(what: &str, a: &PyReadonlyArray1<'_, f64>, out: &mut DVector<f64>) -> PyResult<()> {
    let view = a.as_array();
    if view.len() != out.len() {
        return Err(crate::error::model_error(format!(
            "{what} has length {}, expected {}",
            view.len(),
            out.len()
        )));
    }
    for (o, x) in out.iter_mut().zip(view.iter()) {
        if !x.is_finite() {
            return Err(crate::error::model_error(format!("{what} contains a non-finite value")));
        }
        *o = *x;
    }
    Ok(())
}
