//! `poise.Mpc`, `poise.plan` and `poise.walk_timeline`: the real-time controller and
//! the planner, with numpy in and out.

use nalgebra::{DMatrix, DVector};
use poise_mpc_core as core;
use poise_mpc_core::CondensedOcp;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{self, Vector};
use crate::model::{params_or_default, FormulationArg, OutputArg, PyParams};

pub(crate) fn backend_kind(name: &str) -> PyResult<core::BackendKind> {
    name.parse()
        .map_err(|e: core::UnknownBackend| PyValueError::new_err(e.to_string()))
}

fn constraint_set(name: &str, soft_weight: f64) -> PyResult<core::ConstraintSet> {
    match name {
        "hard" | "zmp_and_rate" => Ok(core::ConstraintSet::ZmpAndRate),
        "rate_only" | "clip" => Ok(core::ConstraintSet::RateOnly),
        "soft" => Ok(core::ConstraintSet::SoftZmp { weight: soft_weight }),
        _ => Err(PyValueError::new_err(format!(
            "unknown constraints `{name}` (hard, rate_only, soft)"
        ))),
    }
}

pub(crate) fn status_label(s: core::QpStatus) -> &'static str {
    s.label()
}

pub(crate) fn source_label(s: core::CommandSource) -> &'static str {
    s.label()
}

/// The real-time MPC of one axis (DESIGN §3, §9), built once and stepped per tick.
///
/// Args:
///     formulation: "A", "B", "C", "D'", "D" or "E" (or a Formulation).
///     objective: "cop" or "cp".
///     params: Params (n is the horizon).
///     pd_max: COP-rate limit, m/s.
///     constraints: "hard" (ZMP and rate), "rate_only" (E clip) or "soft" (L1 ZMP).
///     soft_weight: L1 weight of soft ZMP rows (and of the infeasibility fallback).
///     backend: "riccati" (ours, allocation-free), "dual-active-set" (ours, condensed,
///         allocation-free, warm-started), "clarabel-sparse" or "clarabel-condensed".
///     fast_path: try the exact unconstrained optimum first.
///
/// Raises:
///     ValueError: for an invalid configuration.
#[pyclass(name = "Mpc", module = "poise")]
pub struct PyMpc {
    /// Locked per call, so threads may share one controller (a pyclass must be
    /// `Sync`; the backends are `Send`).
    state: std::sync::Mutex<core::Mpc>,
}

impl PyMpc {
    fn locked(&self, py: Python<'_>) -> std::sync::MutexGuard<'_, core::Mpc> {
        convert::lock(py, &self.state)
    }
}

#[pymethods]
impl PyMpc {
    #[new]
    #[pyo3(signature = (formulation = FormulationArg::Name("D".into()), objective = OutputArg::Name("cop".into()), params = None, *, pd_max = 2.0, constraints = "hard", soft_weight = core::ConstraintSet::DEFAULT_SOFT_WEIGHT, backend = "riccati", fast_path = true))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        formulation: FormulationArg,
        objective: OutputArg,
        params: Option<PyParams>,
        pd_max: f64,
        constraints: &str,
        soft_weight: f64,
        backend: &str,
        fast_path: bool,
    ) -> PyResult<Self> {
        let config = core::MpcConfig::default()
            .formulation(formulation.resolve()?)
            .objective(objective.resolve()?)
            .params(params_or_default(params))
            .pd_max(pd_max)
            .constraints(constraint_set(constraints, soft_weight)?)
            .backend(backend_kind(backend)?)
            .fast_path(fast_path)
            .fallback_soft_weight(Some(soft_weight));
        let inner = core::Mpc::new(config).map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Self {
            state: std::sync::Mutex::new(inner),
        })
    }

    /// Horizon N.
    #[getter]
    fn horizon(&self, py: Python<'_>) -> usize {
        let s = &mut *self.locked(py);
        s.horizon()
    }

    /// One tick. `reference`, `pmin`, `pmax` are float arrays of length N (steps 1..N).
    ///
    /// Returns a dict: u0, cop_rate, next_cop, predicted_cop (N,), predicted_com (N,), inputs (N,),
    /// status, source, iterations, solve_time_s, primal_residual.
    ///
    /// Raises:
    ///     ValueError: non-finite measurement, wrong lengths, pmin > pmax. The
    ///     controller is unchanged and the next valid tick works normally.
    #[pyo3(signature = (x, xd, xdd, p, reference, pmin, pmax))]
    #[allow(clippy::too_many_arguments)]
    fn step<'py>(
        &self,
        py: Python<'py>,
        x: f64,
        xd: f64,
        xdd: f64,
        p: f64,
        reference: Vector<'py>,
        pmin: Vector<'py>,
        pmax: Vector<'py>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (reference, pmin, pmax) = (reference.slice("reference")?, pmin.slice("pmin")?, pmax.slice("pmax")?);
        let m = core::Measurement { x, xd, xdd, p };
        let preview = core::Preview { reference, pmin, pmax };
        let mut mpc = self.locked(py);
        let cmd = mpc
            .step(&m, &preview)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let d = convert::record(py, "MpcCommand")?;
        d.set_item("u0", cmd.u0)?;
        d.set_item("cop_rate", cmd.cop_rate)?;
        d.set_item("next_cop", cmd.next_cop)?;
        d.set_item("predicted_cop", convert::vector(py, cmd.predicted_cop))?;
        d.set_item("predicted_com", convert::vector(py, cmd.predicted_com))?;
        d.set_item("inputs", convert::vector(py, cmd.inputs))?;
        d.set_item("status", status_label(cmd.status))?;
        d.set_item("source", source_label(cmd.source))?;
        d.set_item("iterations", cmd.iterations)?;
        d.set_item("solve_time_s", cmd.solve_time.as_secs_f64())?;
        d.set_item("primal_residual", cmd.primal_residual)?;
        Ok(d)
    }

    /// The last tick's QP in condensed form: min ½ Uᵀ H U + fᵀ U s.t. G U ≤ b.
    ///
    /// Soft ZMP rows add violation variables v ≥ 0 after U (cost `slack_weights`
    /// each, column `slack_columns[s]` of side s, or −1): the dict then also holds
    /// `slack_weights` and `slack_of_side`.
    fn condensed_qp<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = &mut *self.locked(py);
        let qp = s.last_qp();
        let cond = CondensedOcp::new(qp);
        let mut f = DVector::zeros(cond.h.nrows());
        cond.linear_term_into(qp, &mut f);
        let mut b = DVector::zeros(cond.sides.len());
        cond.bounds_into(qp, &mut b);
        let d = convert::record(py, "CondensedQp")?;
        d.set_item("H", convert::matrix(py, &cond.h))?;
        d.set_item("f", convert::vector(py, f.as_slice()))?;
        d.set_item("G", convert::matrix(py, &cond.g))?;
        d.set_item("b", convert::vector(py, b.as_slice()))?;
        d.set_item("slack_weights", convert::vector(py, &cond.slack_weights))?;
        let slack_of_side: Vec<i64> = cond.sides.iter().map(|s| s.slack.map_or(-1, |v| v as i64)).collect();
        d.set_item("slack_of_side", slack_of_side)?;
        Ok(d)
    }

    /// The last tick's QP in stage-wise form (all `OcpQp` fields as numpy arrays):
    /// a, b, q, s, r, q_terminal, q_lin, r_lin, d, e, lower, upper, soft_weight,
    /// d_terminal, lower_terminal, upper_terminal, soft_weight_terminal, x0.
    fn stage_qp<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = &mut *self.locked(py);
        let qp = s.last_qp();
        let d = convert::record(py, "StageQp")?;
        let mats: [(&str, &DMatrix<f64>); 13] = [
            ("a", &qp.a),
            ("b", &qp.b),
            ("q", &qp.q),
            ("s", &qp.s),
            ("r", &qp.r),
            ("q_terminal", &qp.q_terminal),
            ("q_lin", &qp.q_lin),
            ("r_lin", &qp.r_lin),
            ("d", &qp.d),
            ("e", &qp.e),
            ("lower", &qp.lower),
            ("upper", &qp.upper),
            ("d_terminal", &qp.d_terminal),
        ];
        for (name, m) in mats {
            d.set_item(name, convert::matrix(py, m))?;
        }
        for (name, v) in [
            ("soft_weight", &qp.soft_weight),
            ("lower_terminal", &qp.lower_terminal),
            ("upper_terminal", &qp.upper_terminal),
            ("soft_weight_terminal", &qp.soft_weight_terminal),
            ("x0", &qp.x0),
        ] {
            d.set_item(name, convert::vector(py, v.as_slice()))?;
        }
        Ok(d)
    }
}

/// The walk-10s references sampled at dt for `seconds` plus `padding` samples:
/// dict of t, pref, pmin, pmax, cp_ref arrays.
#[pyfunction]
#[pyo3(signature = (seconds = 10.0, padding = 260, params = None))]
pub fn walk_timeline<'py>(
    py: Python<'py>,
    seconds: f64,
    padding: usize,
    params: Option<PyParams>,
) -> PyResult<Bound<'py, PyDict>> {
    let p = params_or_default(params);
    if padding > core::Params::MAX_STEPS {
        return Err(PyValueError::new_err(format!(
            "padding must be at most {} samples, got {padding}",
            core::Params::MAX_STEPS
        )));
    }
    let samples = p.steps_for(seconds).map_err(|e| PyValueError::new_err(e.to_string()))? + padding + 1;
    let tl = core::FootstepPlan::walk_10s().sample(p.dt, samples, p.omega());
    let t: Vec<f64> = (0..samples).map(|i| i as f64 * p.dt).collect();
    let d = convert::record(py, "WalkTimeline")?;
    d.set_item("t", convert::vector(py, &t))?;
    d.set_item("pref", convert::vector(py, &tl.pref))?;
    d.set_item("pmin", convert::vector(py, &tl.pmin))?;
    d.set_item("pmax", convert::vector(py, &tl.pmax))?;
    d.set_item("cp_ref", convert::vector(py, &tl.cp_ref))?;
    Ok(d)
}

/// One long-horizon QP over the walk-10s pattern continued for `duration` s (DESIGN §6).
///
/// Returns a dict with n, status, iterations, setup_time_s, solve_time_s,
/// max_zmp_violation, rms_cop_error and arrays t, com, com_velocity, cop, cop_rate,
/// pref, pmin, pmax, cp.
#[pyfunction]
#[pyo3(signature = (duration = 100.0, formulation = FormulationArg::Name("D".into()), objective = OutputArg::Name("cp".into()), backend = "riccati", params = None, pd_max = 2.0))]
pub fn plan<'py>(
    py: Python<'py>,
    duration: f64,
    formulation: FormulationArg,
    objective: OutputArg,
    backend: &str,
    params: Option<PyParams>,
    pd_max: f64,
) -> PyResult<Bound<'py, PyDict>> {
    if !(pd_max.is_finite() && pd_max > 0.0) {
        return Err(PyValueError::new_err(format!(
            "pd_max must be finite and > 0, got {pd_max}"
        )));
    }
    let config = core::PlannerConfig {
        formulation: formulation.resolve()?,
        objective: objective.resolve()?,
        params: params_or_default(params),
        pd_max,
        backend: backend_kind(backend)?,
        duration,
    };
    let steps = core::FootstepPlan::walking_for(duration);
    let plan = py.detach(|| core::plan(&steps, &config)).map_err(|e| match e {
        core::PlannerError::Config(_) | core::PlannerError::CondensedTooLong { .. } => {
            PyValueError::new_err(e.to_string())
        }
        other => PyRuntimeError::new_err(other.to_string()),
    })?;
    let d = convert::record(py, "Plan")?;
    d.set_item("n", plan.n)?;
    d.set_item("status", status_label(plan.status))?;
    d.set_item("iterations", plan.iterations)?;
    d.set_item("setup_time_s", plan.setup_time)?;
    d.set_item("solve_time_s", plan.solve_time)?;
    d.set_item("max_zmp_violation", plan.max_zmp_violation)?;
    d.set_item("rms_cop_error", plan.rms_cop_error)?;
    for (name, v) in [
        ("t", &plan.t),
        ("com", &plan.com),
        ("com_velocity", &plan.com_velocity),
        ("cop", &plan.cop),
        ("cop_rate", &plan.cop_rate),
        ("pref", &plan.pref),
        ("pmin", &plan.pmin),
        ("pmax", &plan.pmax),
        ("cp", &plan.cp),
    ] {
        d.set_item(name, convert::vector(py, v))?;
    }
    Ok(d)
}
