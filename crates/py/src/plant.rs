//! `poise.MultibodyPlant`: the multibody plant of `poise-sim` (DESIGN §10) with
//! numpy in and out. The plant owns every buffer; `step` copies the torques into a
//! preallocated vector and runs the allocation-free step, so it keeps the GIL (a
//! step takes microseconds); `step_posture(n)` releases it for its n steps.
//! `state()` and `contacts()` allocate their numpy results.

use std::sync::Mutex;

use nalgebra::{DVector, Vector2, Vector3};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1};

use crate::convert::{self, Vector};
use poise_humanoid::PdPosture;
use poise_log::{RobotLayout, RobotLogger};
use poise_sim::multibody::{ContactGeometry, MultibodyPlant, Plane, PlantConfig, Robot, Terrain};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::error::ResultExt;

/// A terrain argument: a preset name or a list of planes
/// `(height, pitch, roll, origin_x, origin_y)` (m, rad).
#[derive(FromPyObject)]
pub enum TerrainArg {
    Preset(String),
    Planes(Vec<(f64, f64, f64, f64, f64)>),
}

fn terrain(arg: TerrainArg) -> PyResult<Terrain> {
    match arg {
        TerrainArg::Preset(name) => Terrain::preset(&name)
            .ok_or_else(|| PyValueError::new_err(format!("unknown terrain `{name}` (flat, pitch5, roll10)"))),
        TerrainArg::Planes(planes) => {
            let planes = planes
                .into_iter()
                .map(|(h, p, r, x, y)| Plane::new(h, p, r, Vector2::new(x, y)))
                .collect::<Result<Vec<_>, _>>()
                .py()?;
            Terrain::new(planes).py()
        }
    }
}

fn copy_in(what: &str, a: &Vector<'_>, out: &mut DVector<f64>) -> PyResult<()> {
    let view = a.view(what)?;
    crate::convert::check_shape(what, view.shape(), &[out.len()])?;
    for (o, x) in out.iter_mut().zip(view.iter()) {
        *o = *x;
    }
    Ok(())
}

fn vec3<'py>(py: Python<'py>, v: &Vector3<f64>) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v.as_slice())
}

/// The multibody plant (DESIGN §10): a vendored robot on compliant, sticking
/// contact over a terrain of planes, stepped by semi-implicit Euler.
///
/// ``MultibodyPlant("g1" | "solo12" | "simple_humanoid", terrain="flat" | "pitch5" |
/// "roll10" | [(height, pitch, roll, ox, oy), ...], dt=5e-4, mu=None)``. It starts
/// standing in the robot's posture, dropped from ``drop`` m (2 cm). ``step(tau)``
/// takes one torque per actuated joint (``nu`` of them, saturated at the URDF
/// limits); NaN or a wrong length raises ``ModelError`` and changes nothing.
/// q and v follow Pinocchio's conventions (base quaternion xyzw, base velocity in
/// the base frame).
#[pyclass(name = "MultibodyPlant", module = "poise")]
pub struct PyMultibodyPlant {
    /// Locked per call (waiting with the GIL released), so threads may share one
    /// plant: `step_posture` releases the GIL while it steps.
    state: Mutex<PlantState>,
    robot: String,
    which: Robot,
}

struct PlantState {
    plant: MultibodyPlant,
    pd: PdPosture,
    tau: DVector<f64>,
    q: DVector<f64>,
    v: DVector<f64>,
    /// The robot log, when `start_log` opened one.
    log: Option<PlantLog>,
}

impl PyMultibodyPlant {
    fn locked(&self, py: Python<'_>) -> std::sync::MutexGuard<'_, PlantState> {
        crate::convert::lock(py, &self.state)
    }
}

/// A running robot log: the logger, its layout, and the decimation.
struct PlantLog {
    logger: RobotLogger,
    layout: RobotLayout,
    every: usize,
    steps: usize,
}

impl PlantLog {
    /// Records the plant's current instant every `every` steps (never blocks).
    fn after_step(&mut self, plant: &MultibodyPlant) {
        if self.steps % self.every == 0 {
            let layout = &self.layout;
            self.logger.record_with(|s| plant.fill_log_sample(layout, s));
        }
        self.steps += 1;
    }
}

#[pymethods]
impl PyMultibodyPlant {
    #[new]
    #[pyo3(signature = (robot, terrain = TerrainArg::Preset("flat".into()), dt = 5e-4, mu = None, drop = 0.02))]
    fn new(robot: &str, terrain: TerrainArg, dt: f64, mu: Option<f64>, drop: f64) -> PyResult<Self> {
        let which: Robot = robot
            .parse()
            .map_err(|e: poise_rbd::UnknownRobot| PyValueError::new_err(e.to_string()))?;
        let terrain = self::terrain(terrain)?;
        let model = which.model().py()?;
        let q = which.standing(&model);
        let pd = PdPosture::new(&model, q.clone());
        let config = PlantConfig {
            dt,
            imu_link: Some(which.imu_link().to_string()),
            ..PlantConfig::default()
        };
        let mut plant = MultibodyPlant::new(model, &ContactGeometry::of(which), terrain.clone(), &config).py()?;
        if let Some(mu) = mu {
            // The derived law with another friction coefficient.
            let mut p = *plant.contact_params();
            p.mu = mu;
            let config = PlantConfig {
                contact: Some(p),
                ..config
            };
            plant = MultibodyPlant::new(plant.model().clone(), &ContactGeometry::of(which), terrain, &config).py()?;
        }
        plant.reset_above_terrain(&q, drop).py()?;
        let (nu, nq, nv) = (plant.actuated(), plant.model().nq, plant.model().nv);
        Ok(PyMultibodyPlant {
            state: Mutex::new(PlantState {
                plant,
                pd,
                tau: DVector::zeros(nu),
                q: DVector::zeros(nq),
                v: DVector::zeros(nv),
                log: None,
            }),
            robot: robot.to_string(),
            which,
        })
    }

    /// One step with joint torques ``tau`` (length ``nu``).
    fn step(&self, py: Python<'_>, tau: Vector<'_>) -> PyResult<()> {
        let s = &mut *self.locked(py);
        copy_in("tau", &tau, &mut s.tau)?;
        s.plant.step(s.tau.as_slice()).py()?;
        if let Some(log) = &mut s.log {
            log.after_step(&s.plant);
        }
        Ok(())
    }

    /// ``n`` steps holding the robot's standing posture with its PD (the drop test),
    /// with the GIL released.
    #[pyo3(signature = (n = 1))]
    fn step_posture(&self, py: Python<'_>, n: usize) -> PyResult<()> {
        let s = &mut *self.locked(py);
        let log = &mut s.log;
        let (plant, pd, tau) = (&mut s.plant, &s.pd, &mut s.tau);
        py.detach(|| {
            for _ in 0..n {
                pd.torque(plant.q(), plant.v(), tau.as_mut_slice());
                plant.step(tau.as_slice())?;
                if let Some(log) = log.as_mut() {
                    log.after_step(plant);
                }
            }
            Ok::<(), poise_sim::multibody::PlantError>(())
        })
        .py()
    }

    /// Starts the Foxglove robot log (the MCAP writer of ``poise sim --log``): from the
    /// next step on, every ``every``-th step is recorded (robot description, link
    /// transforms, joint states, contact arrows and forces). ``capacity`` records are
    /// preallocated; recording never blocks, and drops (counted) when the writer lags.
    /// A log already open is finished first. ``format="ros2"`` writes a ROS 2 bag
    /// (CDR messages with ros2msg schemas) instead of Foxglove's JSON channels.
    #[pyo3(signature = (path, every = 10, capacity = 4096, format = "foxglove"))]
    fn start_log(
        &self,
        py: Python<'_>,
        path: std::path::PathBuf,
        every: usize,
        capacity: usize,
        format: &str,
    ) -> PyResult<()> {
        let s = &mut *self.locked(py);
        let format = crate::mcap::log_format(format)?;
        if every == 0 || capacity == 0 {
            return Err(PyValueError::new_err("every and capacity must be at least 1"));
        }
        let slot = &mut s.log;
        if let Some(old) = slot.take() {
            old.logger
                .finish()
                .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        }
        let mut config = s.plant.log_config(self.which.urdf());
        config.capacity = capacity;
        config.format = format;
        // Python steps the plant at its own pace: wait for the writer, lose nothing.
        config.when_full = poise_log::WhenFull::Wait;
        config.metadata.insert("robot".into(), self.robot.clone());
        let logger =
            RobotLogger::create(&path, s.plant.model(), config).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        let layout = logger.layout().clone();
        *slot = Some(PlantLog {
            logger,
            layout,
            every,
            steps: 0,
        });
        Ok(())
    }

    /// Finishes the log (summary, index) and returns ``{"path", "records",
    /// "dropped", "messages", "bytes"}``; None when no log is open.
    fn stop_log<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let s = &mut *self.locked(py);
        let Some(log) = s.log.take() else {
            return Ok(None);
        };
        let summary = log
            .logger
            .finish()
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        let d = convert::record(py, "LogSummary")?;
        d.set_item("path", summary.path.to_string_lossy().to_string())?;
        d.set_item("records", summary.written)?;
        d.set_item("dropped", summary.dropped)?;
        d.set_item("messages", summary.messages)?;
        d.set_item("bytes", summary.bytes)?;
        Ok(Some(d))
    }

    /// The PD posture torques for the current state (length ``nu``).
    fn posture_torque<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let s = &mut *self.locked(py);
        s.pd.torque(s.plant.q(), s.plant.v(), s.tau.as_mut_slice());
        PyArray1::from_slice(py, s.tau.as_slice())
    }

    /// Restart at (q, v) (v defaults to zero), t = 0.
    #[pyo3(signature = (q, v = None))]
    fn reset(&self, py: Python<'_>, q: Vector<'_>, v: Option<Vector<'_>>) -> PyResult<()> {
        let s = &mut *self.locked(py);
        copy_in("q", &q, &mut s.q)?;
        match v {
            Some(v) => copy_in("v", &v, &mut s.v)?,
            None => s.v.fill(0.0),
        }
        s.plant.reset(&s.q, &s.v).py()
    }

    /// Schedule a force (N, world) and torque (N m, world) on a link's origin over
    /// ``[start, start + duration)`` s.
    #[pyo3(signature = (link, force, torque = (0.0, 0.0, 0.0), start = 0.0, duration = 0.1))]
    fn add_push(
        &self,
        py: Python<'_>,
        link: &str,
        force: (f64, f64, f64),
        torque: (f64, f64, f64),
        start: f64,
        duration: f64,
    ) -> PyResult<()> {
        let s = &mut *self.locked(py);
        s.plant
            .add_push(
                link,
                Vector3::new(force.0, force.1, force.2),
                Vector3::new(torque.0, torque.1, torque.2),
                start,
                duration,
            )
            .py()
    }

    /// The state: ``t``, ``q``, ``v``, ``com``, ``com_velocity``, ``com_acceleration``,
    /// ``cop`` (overall, or None), ``foot_cops`` (one per foot, None when unloaded),
    /// ``non_foot_contact``.
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = &mut *self.locked(py);
        let p = &s.plant;
        let d = convert::record(py, "PlantState")?;
        d.set_item("t", p.time())?;
        d.set_item("q", PyArray1::from_slice(py, p.q().as_slice()))?;
        d.set_item("v", PyArray1::from_slice(py, p.v().as_slice()))?;
        d.set_item("com", vec3(py, &p.com()))?;
        d.set_item("com_velocity", vec3(py, &p.com_velocity()))?;
        d.set_item("com_acceleration", vec3(py, &p.com_acceleration()))?;
        d.set_item("cop", p.cop().map(|c| vec3(py, &c)))?;
        let cops: Vec<_> = p.foot_cops().iter().map(|c| c.map(|c| vec3(py, &c))).collect();
        d.set_item("foot_cops", cops)?;
        d.set_item("non_foot_contact", p.non_foot_contact())?;
        Ok(d)
    }

    /// Per contact point (feet first): ``position``, ``force`` (n × 3, world),
    /// ``normal_force``, ``depth`` (n), ``in_contact``, ``sliding`` (bool n), ``foot``
    /// (foot index, -1 for a non-foot point).
    fn contacts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = &mut *self.locked(py);
        let c = s.plant.contacts();
        let n = c.len();
        let rows = |f: &dyn Fn(usize) -> Vector3<f64>| Array2::from_shape_fn((n, 3), |(i, j)| f(i)[j]);
        let d = convert::record(py, "Contacts")?;
        d.set_item("position", rows(&|i| c[i].position).into_pyarray(py))?;
        d.set_item("force", rows(&|i| c[i].force).into_pyarray(py))?;
        d.set_item(
            "normal_force",
            c.iter().map(|c| c.normal_force).collect::<Vec<_>>().into_pyarray(py),
        )?;
        d.set_item("depth", c.iter().map(|c| c.depth).collect::<Vec<_>>().into_pyarray(py))?;
        d.set_item("in_contact", c.iter().map(|c| c.in_contact).collect::<Vec<_>>())?;
        d.set_item("sliding", c.iter().map(|c| c.sliding).collect::<Vec<_>>())?;
        d.set_item(
            "foot",
            c.iter().map(|c| c.foot.map_or(-1, |f| f as i64)).collect::<Vec<_>>(),
        )?;
        Ok(d)
    }

    #[getter]
    fn robot(&self) -> &str {
        &self.robot
    }
    #[getter]
    fn nq(&self, py: Python<'_>) -> usize {
        let s = &mut *self.locked(py);
        s.plant.model().nq
    }
    #[getter]
    fn nv(&self, py: Python<'_>) -> usize {
        let s = &mut *self.locked(py);
        s.plant.model().nv
    }
    /// Number of actuated joints (the length of ``step``'s torque vector).
    #[getter]
    fn nu(&self, py: Python<'_>) -> usize {
        let s = &mut *self.locked(py);
        s.plant.actuated()
    }
    #[getter]
    fn dt(&self, py: Python<'_>) -> f64 {
        let s = &mut *self.locked(py);
        s.plant.dt()
    }
    #[getter]
    fn time(&self, py: Python<'_>) -> f64 {
        let s = &mut *self.locked(py);
        s.plant.time()
    }
    #[getter]
    fn mass(&self, py: Python<'_>) -> f64 {
        let s = &mut *self.locked(py);
        s.plant.mass()
    }
    /// The contact law: stiffness, damping, tangential_stiffness, tangential_damping, mu.
    #[getter]
    fn contact_params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = &mut *self.locked(py);
        let p = s.plant.contact_params();
        let d = convert::record(py, "ContactParams")?;
        d.set_item("stiffness", p.stiffness)?;
        d.set_item("damping", p.damping)?;
        d.set_item("tangential_stiffness", p.tangential_stiffness)?;
        d.set_item("tangential_damping", p.tangential_damping)?;
        d.set_item("mu", p.mu)?;
        Ok(d)
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let s = &mut *self.locked(py);
        format!(
            "MultibodyPlant({:?}, nq={}, nv={}, nu={}, dt={}, t={:.4})",
            self.robot,
            s.plant.model().nq,
            s.plant.model().nv,
            s.plant.actuated(),
            s.plant.dt(),
            s.plant.time()
        )
    }
}
