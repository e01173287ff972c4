//! Maps core errors to Python exceptions (polars' `error.rs` pattern).
//!
//! Hierarchy: `poise.PoiseError(Exception)`; `ConfigError`, `ModelError` and
//! `UrdfError` derive from both `PoiseError` and `ValueError`, so `except ValueError` works as users
//! expect for bad arguments while `except poise.PoiseError` catches everything ours.

use poise_mpc_core::{ConfigError, ModelError};
use poise_rbd::{DynamicsError, UrdfError};
use poise_sim::multibody::PlantError;
use poise_wbc::WbcError;
use pyo3::exceptions::{PyException, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};

pyo3::create_exception!(
    poise,
    PoiseError,
    PyException,
    "Base class of every error raised by poise."
);

static CONFIG_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static MODEL_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static URDF_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();

fn subclass(py: Python<'_>, name: &str, doc: &str) -> PyResult<Py<PyType>> {
    let bases = PyTuple::new(py, [py.get_type::<PoiseError>(), py.get_type::<PyValueError>()])?;
    let namespace = PyDict::new(py);
    namespace.set_item("__doc__", doc)?;
    namespace.set_item("__module__", "poise")?;
    let class = py.get_type::<PyType>().call1((name, bases, namespace))?;
    Ok(class.cast_into::<PyType>()?.unbind())
}

/// Creates the exception classes and adds them to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("PoiseError", py.get_type::<PoiseError>())?;
    let config = CONFIG_ERROR.get_or_try_init(py, || {
        subclass(py, "ConfigError", "Invalid parameters or configuration.")
    })?;
    let model = MODEL_ERROR.get_or_try_init(py, || {
        subclass(py, "ModelError", "A request the chosen model cannot answer.")
    })?;
    let urdf = URDF_ERROR.get_or_try_init(py, || {
        subclass(py, "UrdfError", "A URDF that cannot become a robot model.")
    })?;
    m.add("ConfigError", config.bind(py))?;
    m.add("UrdfError", urdf.bind(py))?;
    m.add("ModelError", model.bind(py))?;
    Ok(())
}

fn raise(py: Python<'_>, cell: &PyOnceLock<Py<PyType>>, message: String) -> PyErr {
    match cell.get(py) {
        Some(class) => PyErr::from_type(class.bind(py).clone(), message),
        None => PyValueError::new_err(message),
    }
}

/// Converts a core error into the matching Python exception.
pub trait IntoPyErr {
    fn into_py_err(self) -> PyErr;
}

impl IntoPyErr for ConfigError {
    fn into_py_err(self) -> PyErr {
        Python::attach(|py| raise(py, &CONFIG_ERROR, self.to_string()))
    }
}

impl IntoPyErr for ModelError {
    fn into_py_err(self) -> PyErr {
        match self {
            ModelError::Config(err) => err.into_py_err(),
            other => Python::attach(|py| raise(py, &MODEL_ERROR, other.to_string())),
        }
    }
}

impl IntoPyErr for UrdfError {
    fn into_py_err(self) -> PyErr {
        Python::attach(|py| raise(py, &URDF_ERROR, self.to_string()))
    }
}

/// Bad input to a rigid-body algorithm (wrong size, NaN): a `ModelError`.
impl IntoPyErr for DynamicsError {
    fn into_py_err(self) -> PyErr {
        Python::attach(|py| raise(py, &MODEL_ERROR, self.to_string()))
    }
}

/// Whole-body controller errors: bad settings or frames are a `ConfigError`, bad
/// per-tick input (NaN, wrong size) a `ModelError`, solver setup or a mass matrix
/// that is not positive definite a `RuntimeError`.
impl IntoPyErr for WbcError {
    fn into_py_err(self) -> PyErr {
        match self {
            WbcError::Dynamics(e) => e.into_py_err(),
            e @ (WbcError::BadSetting { .. }
            | WbcError::UnknownFrame(_)
            | WbcError::NotFloating
            | WbcError::UnknownSolver(_)
            | WbcError::SetupFieldChanged(_)) => Python::attach(|py| raise(py, &CONFIG_ERROR, e.to_string())),
            e @ WbcError::NonFiniteReference => Python::attach(|py| raise(py, &MODEL_ERROR, e.to_string())),
            e @ (WbcError::Solver(_) | WbcError::Update | WbcError::MassMatrix(_)) => {
                PyRuntimeError::new_err(e.to_string())
            }
        }
    }
}

/// A `ConfigError` with a message (for checks made in the binding itself).
pub fn config_error(message: String) -> PyErr {
    Python::attach(|py| raise(py, &CONFIG_ERROR, message))
}

/// Plant errors: bad settings are `ConfigError`, bad step input `ModelError` (both
/// `ValueError`s); the plant stays usable after either.
impl IntoPyErr for PlantError {
    fn into_py_err(self) -> PyErr {
        let cell = match self {
            PlantError::BadSetting { .. }
            | PlantError::BadPlane(_)
            | PlantError::ZeroNormal
            | PlantError::EmptyTerrain
            | PlantError::UnknownLink(_)
            | PlantError::TooManyPushes(_)
            | PlantError::BadTimeStep(_)
            | PlantError::SetupFieldChanged(_) => &CONFIG_ERROR,
            _ => &MODEL_ERROR,
        };
        Python::attach(|py| raise(py, cell, self.to_string()))
    }
}

/// A `ModelError` with a message (for checks made in the binding itself).
pub fn model_error(message: String) -> PyErr {
    Python::attach(|py| raise(py, &MODEL_ERROR, message))
}

/// `result.map_err(IntoPyErr::into_py_err)` as a method.
pub trait ResultExt<T> {
    fn py(self) -> PyResult<T>;
}

impl<T, E: IntoPyErr> ResultExt<T> for Result<T, E> {
    fn py(self) -> PyResult<T> {
        self.map_err(IntoPyErr::into_py_err)
    }
}
