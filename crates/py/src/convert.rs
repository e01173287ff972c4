//! Every copy between nalgebra and numpy lives here, so the rest of the binding
//! never touches array layout.
//!
//! Array arguments are [`Vector`] and [`Matrix`]: they take what numpy users pass
//! (lists, tuples, int or float32 arrays, non-contiguous views) and convert it to a
//! C-contiguous float64 array, as `numpy.asarray(x, dtype=float, order="C")` does. A
//! value that is not an array of numbers, or has the wrong number of dimensions, is
//! kept as a problem and raised as `ModelError` (a `ValueError`) by the first helper
//! that reads it, with the argument's name and the expected shape.

use nalgebra::{DMatrix, DVector, RowDVector};
use numpy::ndarray::{Array1, Array2, ArrayView, Dimension, Ix1, Ix2};
use numpy::{IntoPyArray, PyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyString};

use crate::error::model_error;

/// An array argument of `D::NDIM` dimensions, converted to float64 at extraction.
pub struct ArrayArg<'py, D: Dimension> {
    array: Result<PyReadonlyArray<'py, f64, D>, String>,
}

/// A 1-D array argument (any array-like of numbers).
pub type Vector<'py> = ArrayArg<'py, Ix1>;
/// A 2-D array argument (any array-like of numbers).
pub type Matrix<'py> = ArrayArg<'py, Ix2>;

static ASARRAY: PyOnceLock<Py<PyAny>> = PyOnceLock::new();
static RECORDS: PyOnceLock<Py<PyModule>> = PyOnceLock::new();

/// An empty result record of class `poise.<class>`: a `dict` subclass whose keys
/// are also attributes (`python/poise/_records.py`), filled like any dict.
pub fn record<'py>(py: Python<'py>, class: &str) -> PyResult<Bound<'py, PyDict>> {
    let module = RECORDS.get_or_try_init(py, || -> PyResult<_> { Ok(py.import("poise._records")?.unbind()) })?;
    Ok(module.bind(py).getattr(class)?.call0()?.cast_into::<PyDict>()?)
}

fn asarray<'py>(ob: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    let py = ob.py();
    let f = ASARRAY.get_or_try_init(py, || -> PyResult<_> {
        Ok(py.import("numpy")?.getattr("asarray")?.unbind())
    })?;
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", "float64")?;
    kwargs.set_item("order", "C")?;
    f.bind(py).call((ob,), Some(&kwargs))
}

impl<'py, D: Dimension> ArrayArg<'py, D> {
    fn convert(ob: &Bound<'py, PyAny>) -> Result<PyReadonlyArray<'py, f64, D>, String> {
        if let Ok(a) = ob.cast::<PyArray<f64, D>>() {
            if a.is_c_contiguous() {
                return Ok(a.readonly());
            }
        }
        if ob.is_instance_of::<PyString>() {
            return Err("is a string, not an array of numbers".into());
        }
        let converted = asarray(ob).map_err(|e| {
            let kind = ob.get_type().name().map(|n| n.to_string()).unwrap_or_default();
            format!("is not an array of numbers ({kind}: {e})")
        })?;
        match converted.cast::<PyArray<f64, D>>() {
            Ok(a) => Ok(a.readonly()),
            Err(_) => {
                let shape = converted
                    .cast::<numpy::PyUntypedArray>()
                    .map(|a| a.shape().to_vec())
                    .unwrap_or_default();
                let want = match D::NDIM {
                    Some(1) => "a 1-D array, shape (n,)",
                    Some(2) => "a 2-D array, shape (rows, columns)",
                    _ => "an array of another dimension",
                };
                Err(format!("has shape {}, expected {want}", shape_text(&shape)))
            }
        }
    }

    /// The array, or `ModelError("{name} …")` if the argument was not one.
    pub fn array(&self, name: &str) -> PyResult<&PyReadonlyArray<'py, f64, D>> {
        self.array
            .as_ref()
            .map_err(|problem| model_error(format!("{name} {problem}")))
    }

    /// A view of the array (see [`ArrayArg::array`]).
    pub fn view(&self, name: &str) -> PyResult<ArrayView<'_, f64, D>> {
        Ok(self.array(name)?.as_array())
    }

    /// The entries in row-major order (the array is C-contiguous by construction).
    pub fn slice(&self, name: &str) -> PyResult<&[f64]> {
        self.array(name)?
            .as_slice()
            .map_err(|_| model_error(format!("{name} is not contiguous")))
    }
}

impl<'a, 'py, D: Dimension> FromPyObject<'a, 'py> for ArrayArg<'py, D> {
    type Error = PyErr;

    fn extract(ob: Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        Ok(Self {
            array: Self::convert(&ob.to_owned()),
        })
    }
}

/// A shape as numpy prints it: `(3,)`, `(4, 4)`.
pub fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape.iter().map(|n| n.to_string()).collect::<Vec<_>>().join(", ")
        ),
    }
}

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

/// A 1-D array of the expected length, copied into a `DVector`.
pub fn dvector(name: &str, a: &Vector<'_>, expected: usize) -> PyResult<DVector<f64>> {
    let view = a.view(name)?;
    check_shape(name, view.shape(), &[expected])?;
    Ok(DVector::from_iterator(view.len(), view.iter().copied()))
}

/// `ModelError("{name} has shape (…), expected (…)")` unless `shape == expected`.
pub fn check_shape(name: &str, shape: &[usize], expected: &[usize]) -> PyResult<()> {
    if shape == expected {
        return Ok(());
    }
    Err(model_error(format!(
        "{name} has shape {}, expected {}",
        shape_text(shape),
        shape_text(expected)
    )))
}

/// Copies a 1-D array into a preallocated buffer after checking its length and
/// that every entry is finite.
pub fn fill(what: &str, a: &Vector<'_>, out: &mut DVector<f64>) -> PyResult<()> {
    let view = a.view(what)?;
    check_shape(what, view.shape(), &[out.len()])?;
    for (o, x) in out.iter_mut().zip(view.iter()) {
        if !x.is_finite() {
            return Err(model_error(format!("{what} contains a non-finite value")));
        }
        *o = *x;
    }
    Ok(())
}

/// Locks `mutex`, waiting for it with the GIL released: a Python thread blocked on
/// an object another thread is using (inside a call that released the GIL) lets the
/// rest of the interpreter run, and never sees pyo3's "Already borrowed". A poisoned
/// lock (a panic inside a call, already raised as an error) is taken as it is: every
/// call validates its input and leaves the state consistent before it can fail.
pub fn lock<'a, T: Send>(py: Python<'_>, mutex: &'a std::sync::Mutex<T>) -> std::sync::MutexGuard<'a, T> {
    loop {
        match mutex.try_lock() {
            Ok(guard) => return guard,
            Err(std::sync::TryLockError::Poisoned(p)) => return p.into_inner(),
            Err(std::sync::TryLockError::WouldBlock) => py.detach(|| drop(mutex.lock())),
        }
    }
}
