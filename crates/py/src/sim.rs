//! `poise.run` and `poise.bench_disturbance`: the closed loop of DESIGN §5 and the
//! Table III benchmark, with numpy traces out. Both release the GIL while running.

use poise_humanoid::LipmConfig;
use poise_log::McapLogger;
use poise_mpc_core as core;
use poise_sim::benchmark::{bench_disturbance as bench, BenchConfig, Footsteps};
use poise_sim::runner::{AxisTrace, AXIS_NAMES};
use poise_sim::{run_logger_config, LogObserver};
use poise_sim::{ConstraintMode, Disturbance, NoObserver, Outcome, QpForm, RunConfig, RunResult, Scenario, Scheme};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{self, Vector};
use crate::model::{params_or_default, PyParams};
use crate::mpc::{backend_kind, source_label, status_label};

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn push_arg(spec: &str, name: &str) -> PyResult<Disturbance> {
    spec.parse::<Disturbance>()
        .map_err(|e| PyValueError::new_err(format!("{name}: {e}")))
}

fn backend_or_form(backend: Option<&str>, qp: &str) -> PyResult<core::BackendKind> {
    let form: QpForm = qp.parse().map_err(PyValueError::new_err)?;
    match backend {
        Some(name) => backend_kind(name),
        None => Ok(form.backend()),
    }
}

fn axis_dict<'py>(py: Python<'py>, a: &AxisTrace) -> PyResult<Bound<'py, PyDict>> {
    let d = convert::record(py, "AxisTrace")?;
    for (name, v) in [
        ("x", &a.x),
        ("xd", &a.xd),
        ("xdd", &a.xdd),
        ("p", &a.p),
        ("cp", &a.cp),
        ("pref", &a.pref),
        ("cp_ref", &a.cp_ref),
        ("pmin", &a.pmin),
        ("pmax", &a.pmax),
        ("a_ext", &a.a_ext),
        ("cop_rate_cmd", &a.cop_rate_cmd),
        ("cop_rate_applied", &a.cop_rate_applied),
        ("next_cop", &a.next_cop),
        ("solve_time_us", &a.solve_time_us),
    ] {
        d.set_item(name, convert::vector(py, v))?;
    }
    let iterations: Vec<f64> = a.iterations.iter().map(|&i| f64::from(i)).collect();
    d.set_item("iterations", convert::vector(py, &iterations))?;
    let status: Vec<&str> = a.status.iter().map(|&s| status_label(s)).collect();
    d.set_item("status", status)?;
    let source: Vec<&str> = a.source.iter().map(|&s| source_label(s)).collect();
    d.set_item("source", source)?;
    Ok(d)
}

fn result_dict<'py>(py: Python<'py>, r: &RunResult) -> PyResult<Bound<'py, PyDict>> {
    let d = convert::record(py, "RunResult")?;
    let (outcome, failure) = match r.outcome {
        Outcome::Survived => ("survived", None),
        Outcome::Failed(f) => ("failed", Some(f)),
        Outcome::Interrupted { .. } => ("interrupted", None),
    };
    d.set_item("survived", r.survived())?;
    d.set_item("outcome", outcome)?;
    match failure {
        Some(f) => {
            let fd = convert::record(py, "Fall")?;
            fd.set_item("time", f.time)?;
            fd.set_item("kind", f.reason.kind())?;
            fd.set_item("reason", f.reason.describe())?;
            d.set_item("failure", fd)?;
        }
        None => d.set_item("failure", py.None())?,
    }
    d.set_item("saturated_ticks", r.saturated_ticks)?;
    d.set_item("unsolved_ticks", r.unsolved_ticks)?;
    d.set_item("max_sp_usage", r.max_sp_usage)?;
    let ticks = convert::record(py, "Percentiles")?;
    ticks.set_item("median", r.tick_time_us.median)?;
    ticks.set_item("p99", r.tick_time_us.p99)?;
    ticks.set_item("max", r.tick_time_us.max)?;
    d.set_item("tick_time_us", ticks)?;
    d.set_item("t", convert::vector(py, &r.t))?;
    let axes = convert::record(py, "Axes")?;
    for (i, a) in r.axes.iter().enumerate() {
        axes.set_item(AXIS_NAMES[i], axis_dict(py, a)?)?;
    }
    d.set_item("axes", axes)?;
    Ok(d)
}

/// Runs one closed-loop walk (DESIGN §5): the MPC at 100 Hz, the exact LIPM plant
/// at 1 kHz, one controller per axis.
///
/// Args:
///     scenario: "walk-10s" (sagittal) or "walk-10s-2d" (with lateral sway).
///     formulation: "C", "D", "D'", "E" or "Eclip".
///     objective: "cop" or "cp".
///     push: push along x, "none", "const:A", "const:A:START:END" or
///         "imp:START:DURATION:A" (m/s², s).
///     push_y: push along y (2-D scenarios only).
///     push_profile: instead of `push`, a sampled push along x (m/s²), held over
///         `push_profile_dt` from `push_profile_start`.
///     constraints: "hard" (an infeasible QP is a failure) or "soft" (L1 slack).
///     qp: "condensed" or "sparse" (picks the default backend).
///     backend: an explicit backend name instead.
///     duration: override the scenario's duration, s.
///     params, pd_max: MPC parameters and the COP-rate limit.
///     log: write every tick to this MCAP file (read it with `poise.read_log`).
///
/// Returns:
///     dict with "survived", "outcome", "failure" (None or time/kind/reason),
///     "saturated_ticks", "unsolved_ticks", "max_sp_usage", "tick_time_us",
///     "t" and "axes" ({"x": {field: array}, ...}).
#[pyfunction]
#[pyo3(signature = (
    scenario = "walk-10s", formulation = "D", objective = "cop", push = "none", push_y = "none",
    push_profile = None, push_profile_dt = 0.001, push_profile_start = 0.0,
    constraints = "hard", qp = "sparse", backend = None, duration = None, params = None, pd_max = 2.0,
    log = None
))]
#[allow(clippy::too_many_arguments)]
pub fn run<'py>(
    py: Python<'py>,
    scenario: &str,
    formulation: &str,
    objective: &str,
    push: &str,
    push_y: &str,
    push_profile: Option<Vector<'py>>,
    push_profile_dt: f64,
    push_profile_start: f64,
    constraints: &str,
    qp: &str,
    backend: Option<&str>,
    duration: Option<f64>,
    params: Option<PyParams>,
    pd_max: f64,
    log: Option<std::path::PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut scenario = Scenario::by_name(scenario).map_err(value_error)?;
    if let Some(d) = duration {
        scenario.duration = d;
    }
    let x_push = match push_profile {
        Some(samples) => Disturbance::Profile {
            start: push_profile_start,
            dt: push_profile_dt,
            samples: samples.view("push_profile")?.to_vec(),
        },
        None => push_arg(push, "push")?,
    };
    let mut pushes = vec![x_push];
    if scenario.axes.len() > 1 {
        pushes.push(push_arg(push_y, "push_y")?);
    } else if push_y != "none" {
        return Err(PyValueError::new_err("push_y needs a 2-D scenario (walk-10s-2d)"));
    }
    let config = RunConfig {
        controller: LipmConfig {
            scheme: formulation.parse::<Scheme>().map_err(value_error)?,
            objective: objective.parse().map_err(value_error)?,
            params: params_or_default(params),
            pd_max,
            constraints: constraints.parse::<ConstraintMode>().map_err(PyValueError::new_err)?,
            backend: backend_or_form(backend, qp)?,
            ..LipmConfig::default()
        },
        ..RunConfig::default()
    };
    let result = match log {
        None => py
            .detach(|| poise_sim::run(&scenario, &pushes, &config, &mut NoObserver, None))
            .map_err(value_error)?,
        Some(path) => {
            let log_config = run_logger_config(config.controller.params.n, scenario.axes.len());
            let logger = McapLogger::create(&path, log_config).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
            let mut observer = LogObserver::new(logger);
            let result = py
                .detach(|| poise_sim::run(&scenario, &pushes, &config, &mut observer, None))
                .map_err(value_error)?;
            observer
                .into_inner()
                .finish()
                .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
            result
        }
    };
    result_dict(py, &result)
}

/// The maximal rejectable push of each controller while walking walk-10s (DESIGN
/// §5, the paper's Table III): grid then bisection to 0.01 m/s², on all cores.
///
/// Returns the same structure as `poise bench-disturbance --json`:
/// {"params": {...}, "cells": [{"formulation", "objective", "disturbance",
/// "max_accel" (None if it fails unpushed), "ratio", "fail_reason", ...}], "elapsed_s"}.
#[pyfunction]
#[pyo3(signature = (
    qp = "condensed", constraints = "hard", formulations = vec!["C".to_string(), "D".into(), "E".into(), "Eclip".into()],
    objectives = vec!["cop".to_string(), "cp".into()], backend = None, stepping = false, step_weight = 1.0
))]
#[allow(clippy::too_many_arguments)]
pub fn bench_disturbance<'py>(
    py: Python<'py>,
    qp: &str,
    constraints: &str,
    formulations: Vec<String>,
    objectives: Vec<String>,
    backend: Option<&str>,
    stepping: bool,
    step_weight: f64,
) -> PyResult<Bound<'py, PyAny>> {
    if !(1e-6..=1e6).contains(&step_weight) {
        return Err(PyValueError::new_err(format!(
            "step_weight must be in [1e-6, 1e6], got {step_weight}"
        )));
    }
    let mut config = BenchConfig {
        qp: qp.parse().map_err(PyValueError::new_err)?,
        constraints: constraints.parse().map_err(PyValueError::new_err)?,
        schemes: formulations
            .iter()
            .map(|s| s.parse::<Scheme>())
            .collect::<Result<_, _>>()
            .map_err(value_error)?,
        objectives: objectives
            .iter()
            .map(|s| s.parse::<core::Output>())
            .collect::<Result<_, _>>()
            .map_err(value_error)?,
        ..BenchConfig::default()
    };
    if let Some(name) = backend {
        config.base.controller.backend = backend_kind(name)?;
    }
    if stepping {
        config.footsteps = vec![Footsteps::Fixed, Footsteps::Pinned, Footsteps::Adaptive];
        config.stepping.step_weight = step_weight;
    }
    let report = py.detach(|| bench(&config, &|_| {})).map_err(value_error)?;
    let text = serde_json::to_string(&report).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}
