//! Python mirrors of the model types (`Formulation`, `Output`, `Params`) and the
//! model-level functions. Mirrors convert with `to_internal()` (Clarabel's pattern).

use numpy::{PyArray1, PyArray2};
use poise_mpc_core as core;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::convert::{self, Vector};
use crate::error::ResultExt;

/// A state-space formulation of the LIPM (DESIGN §2).
///
/// A, B: state [x, xd], input p (B is forward Euler). C: [x, xd, p], input pd.
/// D_PRIME: [x, xd, xdd, p], input pd. D: [x, xd, xdd, p], input jerk (proposed).
/// E: [x, xd, xdd], input jerk (cart-table model).
#[pyclass(name = "Formulation", module = "poise", eq, eq_int, frozen, hash, from_py_object)]
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
#[allow(non_camel_case_types, clippy::upper_case_acronyms)]
pub enum PyFormulation {
    A,
    B,
    C,
    D_PRIME,
    D,
    E,
}

impl PyFormulation {
    pub fn to_internal(self) -> core::Formulation {
        match self {
            PyFormulation::A => core::Formulation::A,
            PyFormulation::B => core::Formulation::B,
            PyFormulation::C => core::Formulation::C,
            PyFormulation::D_PRIME => core::Formulation::DPrime,
            PyFormulation::D => core::Formulation::D,
            PyFormulation::E => core::Formulation::E,
        }
    }
}

#[pymethods]
impl PyFormulation {
    /// The paper's name: "A", "B", "C", "D'", "D" or "E".
    #[getter]
    fn label(&self) -> &'static str {
        self.to_internal().label()
    }
    /// Number of states.
    #[getter]
    fn state_dim(&self) -> usize {
        self.to_internal().state_dim()
    }
    /// Names of the state components.
    #[getter]
    fn state_names(&self) -> Vec<&'static str> {
        self.to_internal().state_names().to_vec()
    }
    /// Parses "A", "B", "C", "D'" (or "DP", "D_PRIME"), "D", "E".
    #[staticmethod]
    fn parse(name: &str) -> PyResult<Self> {
        FormulationArg::Name(name.to_owned()).resolve().map(PyFormulation::from)
    }
    fn __str__(&self) -> &'static str {
        self.label()
    }
}

impl From<core::Formulation> for PyFormulation {
    fn from(f: core::Formulation) -> Self {
        match f {
            core::Formulation::A => PyFormulation::A,
            core::Formulation::B => PyFormulation::B,
            core::Formulation::C => PyFormulation::C,
            core::Formulation::DPrime => PyFormulation::D_PRIME,
            core::Formulation::D => PyFormulation::D,
            core::Formulation::E => PyFormulation::E,
        }
    }
}

/// A model output: the COP, the capture point or the COM velocity.
#[pyclass(name = "Output", module = "poise", eq, eq_int, frozen, hash, from_py_object)]
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
#[allow(non_camel_case_types, clippy::upper_case_acronyms)]
pub enum PyOutput {
    COP,
    CP,
    COM_VELOCITY,
}

impl PyOutput {
    pub fn to_internal(self) -> core::Output {
        match self {
            PyOutput::COP => core::Output::Cop,
            PyOutput::CP => core::Output::Cp,
            PyOutput::COM_VELOCITY => core::Output::ComVelocity,
        }
    }
}

#[pymethods]
impl PyOutput {
    /// "cop", "cp" or "com_velocity".
    #[getter]
    fn label(&self) -> &'static str {
        self.to_internal().label()
    }
    fn __str__(&self) -> &'static str {
        self.label()
    }
}

/// A formulation argument: the enum or its name.
#[derive(FromPyObject)]
pub enum FormulationArg {
    Enum(PyFormulation),
    Name(String),
}

impl FormulationArg {
    pub fn resolve(self) -> PyResult<core::Formulation> {
        match self {
            FormulationArg::Enum(f) => Ok(f.to_internal()),
            FormulationArg::Name(s) => s
                .parse()
                .map_err(|e: core::ParseError| PyValueError::new_err(e.to_string())),
        }
    }
}

/// An output argument: the enum or its name.
#[derive(FromPyObject)]
pub enum OutputArg {
    Enum(PyOutput),
    Name(String),
}

impl OutputArg {
    pub fn resolve(self) -> PyResult<core::Output> {
        match self {
            OutputArg::Enum(o) => Ok(o.to_internal()),
            OutputArg::Name(s) => s
                .parse()
                .map_err(|e: core::ParseError| PyValueError::new_err(e.to_string())),
        }
    }
}

/// Model, horizon and cost parameters (DESIGN §2–3). Defaults are the spec values.
///
/// Args:
///     zc: COM height, m. g: gravity, m/s². dt: sampling period T, s.
///     n: horizon in steps. q: tracking weight Q. r: input weight R.
///
/// Raises:
///     ConfigError (a ValueError): if a value is not finite and positive (r may be 0).
#[pyclass(name = "Params", module = "poise", from_py_object)]
#[derive(Clone, Copy)]
pub struct PyParams {
    pub inner: core::Params,
}

#[pymethods]
impl PyParams {
    #[new]
    #[pyo3(signature = (*, zc = 1.05, g = core::GRAVITY, dt = 0.01, n = 250, q = 1.0, r = 1e-6))]
    fn new(zc: f64, g: f64, dt: f64, n: usize, q: f64, r: f64) -> PyResult<Self> {
        let inner = core::Params { zc, g, dt, n, q, r };
        inner.validate().py()?;
        Ok(Self { inner })
    }
    #[getter]
    fn zc(&self) -> f64 {
        self.inner.zc
    }
    #[getter]
    fn g(&self) -> f64 {
        self.inner.g
    }
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt
    }
    #[getter]
    fn n(&self) -> usize {
        self.inner.n
    }
    #[getter]
    fn q(&self) -> f64 {
        self.inner.q
    }
    #[getter]
    fn r(&self) -> f64 {
        self.inner.r
    }
    /// w = sqrt(g / zc), rad/s.
    #[getter]
    fn omega(&self) -> f64 {
        self.inner.omega()
    }
    /// A copy with some fields replaced, validated.
    #[pyo3(signature = (*, zc = None, g = None, dt = None, n = None, q = None, r = None))]
    fn replace(
        &self,
        zc: Option<f64>,
        g: Option<f64>,
        dt: Option<f64>,
        n: Option<usize>,
        q: Option<f64>,
        r: Option<f64>,
    ) -> PyResult<Self> {
        let p = self.inner;
        Self::new(
            zc.unwrap_or(p.zc),
            g.unwrap_or(p.g),
            dt.unwrap_or(p.dt),
            n.unwrap_or(p.n),
            q.unwrap_or(p.q),
            r.unwrap_or(p.r),
        )
    }
    fn __repr__(&self) -> String {
        let p = self.inner;
        format!(
            "Params(zc={}, g={}, dt={}, n={}, q={}, r={:e})",
            p.zc, p.g, p.dt, p.n, p.q, p.r
        )
    }
    fn __eq__(&self, other: &Self) -> bool {
        self.inner == other.inner
    }
}

pub fn params_or_default(params: Option<PyParams>) -> core::Params {
    params.map(|p| p.inner).unwrap_or_default()
}

fn model(formulation: FormulationArg, params: Option<PyParams>) -> PyResult<core::LipmModel> {
    core::LipmModel::new(formulation.resolve()?, &params_or_default(params)).py()
}

type MatrixPair<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);
type HessianAndGradient<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>);

/// Continuous-time (A, B) of a formulation: A (nx, nx), B (nx, 1).
#[pyfunction]
#[pyo3(signature = (formulation, params = None))]
pub fn continuous(py: Python<'_>, formulation: FormulationArg, params: Option<PyParams>) -> PyResult<MatrixPair<'_>> {
    let m = model(formulation, params)?;
    Ok((convert::matrix(py, &m.a), convert::column(py, &m.b)))
}

/// Discrete (Ad, Bd) at params.dt: exact zero-order hold, forward Euler for B.
#[pyfunction]
#[pyo3(signature = (formulation, params = None))]
pub fn discretize(py: Python<'_>, formulation: FormulationArg, params: Option<PyParams>) -> PyResult<MatrixPair<'_>> {
    let m = model(formulation, params)?;
    Ok((convert::matrix(py, &m.ad), convert::column(py, &m.bd)))
}

/// Output row C (1, nx) with y = C x. Raises ModelError for the COP of A or B.
#[pyfunction]
#[pyo3(signature = (formulation, output, params = None))]
pub fn output_matrix<'py>(
    py: Python<'py>,
    formulation: FormulationArg,
    output: OutputArg,
    params: Option<PyParams>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let c = formulation
        .resolve()?
        .output_row(output.resolve()?, &params_or_default(params))
        .py()?;
    Ok(convert::row(py, &c))
}

/// Prediction matrices (At, Bt) over n steps: Z = At x + Bt U (DESIGN §3).
///
/// At is (n, nx) with row i = C Ad^(i+1); Bt is (n, n) lower-triangular Toeplitz.
#[pyfunction]
#[pyo3(signature = (formulation, output, n, params = None))]
pub fn prediction_matrices<'py>(
    py: Python<'py>,
    formulation: FormulationArg,
    output: OutputArg,
    n: usize,
    params: Option<PyParams>,
) -> PyResult<MatrixPair<'py>> {
    let m = model(formulation, params)?;
    let output = output.resolve()?;
    let pm = py.detach(|| core::PredictionMatrices::new(&m, output, n)).py()?;
    Ok((convert::matrix(py, &pm.at), convert::matrix(py, &pm.bt)))
}

/// Condensed QP (H, f): H = Btᵀ Bt + (r/q) I, f = Btᵀ (At x − zref) (DESIGN §3).
#[pyfunction]
#[pyo3(signature = (formulation, output, n, x, zref, params = None))]
pub fn qp_matrices<'py>(
    py: Python<'py>,
    formulation: FormulationArg,
    output: OutputArg,
    n: usize,
    x: Vector<'py>,
    zref: Vector<'py>,
    params: Option<PyParams>,
) -> PyResult<HessianAndGradient<'py>> {
    let p = params_or_default(params);
    let m = core::LipmModel::new(formulation.resolve()?, &p).py()?;
    let x = convert::dvector("x", &x, m.state_dim())?;
    let zref = convert::dvector("zref", &zref, n)?;
    let output = output.resolve()?;
    let pm = core::PredictionMatrices::new(&m, output, n).py()?;
    let qp = py.detach(|| core::CondensedQp::new(&pm, &p));
    let f = qp.linear_term(&x, &zref).py()?;
    Ok((convert::matrix(py, &qp.h), convert::vector(py, f.as_slice())))
}
