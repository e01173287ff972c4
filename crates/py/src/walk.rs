//! `poise.walk`: G1 on the multibody plant under the humanoid stack (DESIGN §11),
//! the same closed loop as `poise walk`, with its traces out as numpy arrays.
//! Releases the GIL while running.

use numpy::ndarray::Array2;
use numpy::IntoPyArray;
use poise_sim::humanoid::{
    estimate_sample, run_walk, HumanoidScenario, NoWalkObserver, PelvisPush, StateSource, WalkConfig, WalkObserver,
    WalkOutcome, WalkResult,
};
use poise_sim::multibody::{MultibodyPlant, PlantLog, SensorPreset};
use poise_sim::runner::Percentiles;
use poise_sim::Scheme;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert;

/// Records every plant step of a walk into the MCAP robot log, with the estimate
/// beside the truth when the controller reads its sensors.
struct LogObserver {
    log: PlantLog,
    estimated: bool,
}

impl WalkObserver for LogObserver {
    fn on_step(&mut self, plant: &MultibodyPlant, controller: &poise_humanoid::WalkingController) {
        let estimate = self.estimated.then(|| estimate_sample(plant, controller));
        self.log.record_with_estimate(plant, estimate);
    }
}

fn rows<'py, const N: usize>(py: Python<'py>, v: &[[f64; N]]) -> Bound<'py, numpy::PyArray2<f64>> {
    Array2::from_shape_fn((v.len(), N), |(i, j)| v[i][j]).into_pyarray(py)
}

fn percentiles<'py>(py: Python<'py>, p: &Percentiles) -> PyResult<Bound<'py, PyDict>> {
    let d = convert::record(py, "Percentiles")?;
    d.set_item("median", p.median)?;
    d.set_item("p99", p.p99)?;
    d.set_item("max", p.max)?;
    Ok(d)
}

fn result_dict<'py>(py: Python<'py>, r: &WalkResult) -> PyResult<Bound<'py, PyDict>> {
    let d = convert::record(py, "WalkResult")?;
    d.set_item("survived", r.survived())?;
    match &r.outcome {
        // Python's walks have no observer that stops them: never interrupted.
        WalkOutcome::Survived | WalkOutcome::Interrupted { .. } => d.set_item("failure", py.None())?,
        WalkOutcome::Fell { time, reason } => {
            let f = convert::record(py, "Fall")?;
            f.set_item("time", time)?;
            f.set_item("kind", reason.kind())?;
            f.set_item("reason", reason.describe())?;
            d.set_item("failure", f)?;
        }
    }
    d.set_item("duration", r.duration)?;
    d.set_item("distance", r.distance)?;
    d.set_item("cop_margin_used", r.cop_margin_used)?;
    d.set_item("cop_margin_p95", r.cop_margin_p95)?;
    d.set_item("max_foot_slip", r.max_foot_slip)?;
    d.set_item("real_time_factor", r.real_time_factor)?;
    let ticks = convert::record(py, "TickTimes")?;
    ticks.set_item("mpc", percentiles(py, &r.mpc_us)?)?;
    ticks.set_item("wbc", percentiles(py, &r.wbc_us)?)?;
    ticks.set_item("controller", percentiles(py, &r.controller_us)?)?;
    ticks.set_item("plant", percentiles(py, &r.plant_us)?)?;
    d.set_item("tick_time_us", ticks)?;
    let l = convert::record(py, "Landings")?;
    let feet: Vec<f64> = r.landings.iter().map(|x| x.foot as f64).collect();
    let times: Vec<f64> = r.landings.iter().map(|x| x.time).collect();
    let errors: Vec<f64> = r.landings.iter().map(|x| x.error).collect();
    let planned: Vec<[f64; 2]> = r.landings.iter().map(|x| x.planned).collect();
    let reached: Vec<[f64; 2]> = r.landings.iter().map(|x| x.reached).collect();
    l.set_item("foot", convert::vector(py, &feet))?;
    l.set_item("time", convert::vector(py, &times))?;
    l.set_item("error", convert::vector(py, &errors))?;
    l.set_item("planned", rows(py, &planned))?;
    l.set_item("reached", rows(py, &reached))?;
    d.set_item("landings", l)?;
    let tr = &r.trace;
    d.set_item("t", convert::vector(py, &tr.t))?;
    d.set_item("com", rows(py, &tr.com))?;
    d.set_item("com_velocity", rows(py, &tr.com_velocity))?;
    for (name, v) in [
        ("cop", &tr.cop),
        ("cop_cmd", &tr.cop_cmd),
        ("cp", &tr.cp),
        ("pref", &tr.pref),
        ("pmin", &tr.pmin),
        ("pmax", &tr.pmax),
    ] {
        d.set_item(name, rows(py, v))?;
    }
    d.set_item("pelvis_height", convert::vector(py, &tr.pelvis_height))?;
    d.set_item("support_usage", convert::vector(py, &tr.support_usage))?;
    let stance: Vec<[f64; 2]> = tr.stance.iter().map(|s| s.map(|b| f64::from(u8::from(b)))).collect();
    d.set_item("stance", rows(py, &stance))?;
    // (n, 4): x₁, x₂, y₁, y₂ per MPC tick; (0, 4) without footstep adaptation.
    let offsets: Vec<[f64; 4]> = tr
        .footstep_offsets
        .iter()
        .map(|[x, y]| [x[0], x[1], y[0], y[1]])
        .collect();
    d.set_item("footstep_offsets", rows(py, &offsets))?;
    Ok(d)
}

/// Runs one G1 walk or stand on the multibody plant (DESIGN §11): footstep plan →
/// MPC (both axes, 100 Hz) → whole-body QP (1 kHz) → plant (2 kHz).
///
/// Args:
///     scenario: "g1-stand", "g1-walk", "g1-walk-pitch5" or "g1-walk-roll10".
///     formulation: "A", "B", "C", "D", "E" or "Eclip".
///     objective: "cop" or "cp".
///     push: a pelvis push "FORCE[N]:START:DURATION:DIRECTION" (DIRECTION x, y,
///         -x, -y or an angle "45deg"), e.g. "60N:2.6:0.1:x"; or None.
///     backend: the MPC's QP backend ("riccati", "dual_active_set", "clarabel", ...).
///     horizon: the MPC's horizon N (T = 10 ms steps).
///     mpc_iterations: MPC solver iterations per WBC tick (None: each QP whole).
///     state: "truth" (the controller reads the plant's q, v and wrenches) or
///         "estimated" (its sensors through the state estimator).
///     sensors: "ideal", "realistic" or "harsh" (for ``state="estimated"``).
///     sensor_seed: the sensors' noise seed.
///     stepping: footstep adaptation (DESIGN §14): the MPC chooses the next two
///         footsteps and the swing foot follows them.
///     step_weight: W of ½ W δ² per adapted footstep (None: the default).
///     step_change_weight: W_c of ½ W_c (δ − δ_last)², the cost of moving a
///         footstep from where the last MPC tick put it (None: the default).
///     aim_threshold: the smallest offset the swing foot follows, m (None: the
///         default).
///     log: write a Foxglove MCAP of the robot here (``poise walk --log``).
///     log_every: record every N-th plant step into it (2 kHz / N).
///     log_format: "foxglove" (JSON, Foxglove's schemas) or "ros2" (a ROS 2 bag:
///         CDR messages with ros2msg schemas, which ``ros2 bag play`` replays).
///
/// Returns:
///     dict with "survived", "failure" (None or time/kind/reason), "duration",
///     "distance", "cop_margin_used" (max of |COP − centre| / half-extent of the
///     loaded soles; 1 = at the edge), "cop_margin_p95", "max_foot_slip", "real_time_factor",
///     "tick_time_us" ({"mpc", "wbc", "controller" (the whole WalkingController
///     tick), "plant"}: median/p99/max),
///     "landings" (foot, time, planned (n, 2), reached (n, 2), error), and the
///     100 Hz traces "t", "com" (n, 3), "com_velocity" (n, 3), "cop", "cop_cmd",
///     "cp", "pref", "pmin", "pmax" (n, 2; x and y), "pelvis_height", "support_usage",
///     "stance" (n, 2; 1 = left/right foot in stance), "footstep_offsets" (n, 4:
///     x₁, x₂, y₁, y₂ of the next two footsteps from nominal, m; (0, 4) without
///     ``stepping``).
#[pyfunction]
#[pyo3(signature = (
    scenario = "g1-walk", formulation = "D", objective = "cop", push = None, *, backend = "riccati",
    horizon = 250, mpc_iterations = Some(3), state = "truth", sensors = "realistic", sensor_seed = 1,
    stepping = false, step_weight = None, step_change_weight = None, aim_threshold = None, log = None,
    log_every = 20, log_format = "foxglove"
))]
#[allow(clippy::too_many_arguments)]
pub fn walk<'py>(
    py: Python<'py>,
    scenario: &str,
    formulation: &str,
    objective: &str,
    push: Option<&str>,
    backend: &str,
    horizon: usize,
    mpc_iterations: Option<u32>,
    state: &str,
    sensors: &str,
    sensor_seed: u64,
    stepping: bool,
    step_weight: Option<f64>,
    step_change_weight: Option<f64>,
    aim_threshold: Option<f64>,
    log: Option<std::path::PathBuf>,
    log_every: usize,
    log_format: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let log_format = crate::mcap::log_format(log_format)?;
    let every =
        std::num::NonZeroUsize::new(log_every).ok_or_else(|| PyValueError::new_err("log_every must be at least 1"))?;
    let push = push
        .map(str::parse::<PelvisPush>)
        .transpose()
        .map_err(PyValueError::new_err)?;
    let scenario = HumanoidScenario::preset(scenario)
        .ok_or_else(|| {
            PyValueError::new_err(format!(
                "unknown scenario `{scenario}` ({})",
                HumanoidScenario::NAMES.join(", ")
            ))
        })?
        .with_push(push);
    let mut config = WalkConfig::new(scenario);
    config.scheme = formulation
        .parse::<Scheme>()
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    config.objective = objective
        .parse()
        .map_err(|e: poise_mpc_core::ParseError| PyValueError::new_err(e.to_string()))?;
    config.backend = crate::mpc::backend_kind(backend)?;
    config.horizon = horizon;
    config.mpc_iterations_per_tick = mpc_iterations;
    config.state = match state {
        "truth" => StateSource::Truth,
        "estimated" => StateSource::Estimated,
        other => {
            return Err(PyValueError::new_err(format!(
                "state must be `truth` or `estimated`, got `{other}`"
            )))
        }
    };
    config.sensors = match sensors {
        "ideal" => SensorPreset::Ideal,
        "realistic" => SensorPreset::Realistic,
        "harsh" => SensorPreset::Harsh,
        other => {
            return Err(PyValueError::new_err(format!(
                "sensors must be `ideal`, `realistic` or `harsh`, got `{other}`"
            )))
        }
    };
    config.sensor_seed = sensor_seed;
    config.stepping = step_adaptation(stepping, step_weight, step_change_weight, aim_threshold)?;
    let mut observer = log.map(|path| {
        let metadata = [("command", "poise.walk"), ("scenario", config.scenario.name.as_str())]
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .into();
        let records = PlantLog::records_for(30.0, config.plant_dt, every);
        LogObserver {
            log: PlantLog::new(path, config.robot.urdf(), every, records, metadata).with_format(log_format),
            estimated: config.state == StateSource::Estimated,
        }
    });
    let result = py
        .detach(|| match &mut observer {
            Some(o) => run_walk(&config, o),
            None => run_walk(&config, &mut NoWalkObserver),
        })
        .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    let d = result_dict(py, &result)?;
    if let Some(LogObserver { log, .. }) = observer {
        let summary = log
            .finish()
            .map_err(|e| PyRuntimeError::new_err(format!("cannot write the MCAP log: {e}")))?;
        if let Some(s) = summary {
            let l = convert::record(py, "LogSummary")?;
            l.set_item("path", s.path.to_string_lossy().to_string())?;
            l.set_item("records", s.written)?;
            l.set_item("dropped", s.dropped)?;
            l.set_item("bytes", s.bytes)?;
            d.set_item("log", l)?;
        }
    }
    Ok(d)
}

/// The footstep adaptation of ``stepping=True`` with the given W, W_c and aim
/// threshold (None: the defaults); a bad value is a ValueError.
pub fn step_adaptation(
    stepping: bool,
    step_weight: Option<f64>,
    step_change_weight: Option<f64>,
    aim_threshold: Option<f64>,
) -> PyResult<Option<poise_humanoid::StepAdaptation>> {
    let defaults = poise_humanoid::StepAdaptation::default();
    let adaptation = poise_humanoid::StepAdaptation {
        step_weight: step_weight.unwrap_or(defaults.step_weight),
        change_weight: step_change_weight.unwrap_or(defaults.change_weight),
        aim_threshold: aim_threshold.unwrap_or(defaults.aim_threshold),
        ..defaults
    };
    if let Some((name, value)) = adaptation.bad_setting() {
        return Err(PyValueError::new_err(format!(
            "bad {name} = {value} (not finite, or out of its range)"
        )));
    }
    if !stepping && (step_weight.is_some() || step_change_weight.is_some() || aim_threshold.is_some()) {
        return Err(PyValueError::new_err(
            "step_weight, step_change_weight and aim_threshold need stepping=True",
        ));
    }
    Ok(stepping.then_some(adaptation))
}
