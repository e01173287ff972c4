//! The walking controller (`poise_humanoid::WalkingController`) as a Python class,
//! its robot description, and MuJoCo's floating-base layout conversions.

use nalgebra::{DVector, Vector3};
use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3};
use poise_humanoid::{
    Observation, RobotDescription, RobotError, Scheme, Side, StackError, StepTiming, WalkingConfig, WalkingController,
    WalkingError,
};
use poise_rbd::{Force, LayoutError, Model, Robot};
use poise_wbc::FootConfig;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{self, fill, vector, Matrix, Vector};
use crate::error::{config_error, model_error, IntoPyErr, ResultExt};
use crate::mpc::backend_kind;

impl IntoPyErr for RobotError {
    fn into_py_err(self) -> PyErr {
        match self {
            RobotError::Urdf(e) => e.into_py_err(),
            e => config_error(e.to_string()),
        }
    }
}

/// Bad settings and commands are `ConfigError`s, a bad observation a `ModelError`
/// (both `ValueError`s; the controller takes the next observation); a command while
/// walking and a failed tick are `RuntimeError`s.
impl IntoPyErr for WalkingError {
    fn into_py_err(self) -> PyErr {
        match self {
            WalkingError::Robot(e) => e.into_py_err(),
            WalkingError::Observation(e) => model_error(e.to_string()),
            WalkingError::Dynamics(e) => e.into_py_err(),
            WalkingError::Stack(StackError::Wbc(e)) => e.into_py_err(),
            e @ (WalkingError::BadSetting { .. }
            | WalkingError::BadMaxSteps(_)
            | WalkingError::BadHorizon(_)
            | WalkingError::TooManySteps { .. }
            | WalkingError::BadCommand(_)
            | WalkingError::Heading { .. }
            | WalkingError::SetupFieldChanged(_)
            | WalkingError::Stack(StackError::TooManySteps { .. } | StackError::BadSetting { .. })) => {
                config_error(e.to_string())
            }
            e => PyRuntimeError::new_err(e.to_string()),
        }
    }
}

impl IntoPyErr for LayoutError {
    fn into_py_err(self) -> PyErr {
        model_error(self.to_string())
    }
}

fn corners(name: &str, a: &Matrix<'_>) -> PyResult<[Vector3<f64>; 4]> {
    let a = a.view(name)?;
    if a.shape() != [4, 3] || !a.iter().all(|x| x.is_finite()) {
        return Err(config_error(format!(
            "{name}: sole corners must be a finite (4, 3) array, got shape {:?}",
            a.shape()
        )));
    }
    Ok(std::array::from_fn(|i| Vector3::new(a[(i, 0)], a[(i, 1)], a[(i, 2)])))
}

/// A biped for the walking controller: its floating-base URDF model, its two feet
/// (the frame of each sole and the sole's four corners in that frame, left foot
/// first), a standing posture and joint torque limits.
///
/// ``RobotDescription(urdf, feet, standing=None, standing_joints=None,
/// torque_limits=None, name=None)``: ``urdf`` is the URDF's text or a path to it;
/// ``feet`` is ``[(left_frame, corners (4, 3)), (right_frame, corners (4, 3))]``;
/// ``standing`` a full q (nq, Pinocchio layout) or ``standing_joints`` a dict of
/// joint angles over the neutral posture; ``torque_limits`` (nv − 6) replaces the
/// URDF's effort limits. ``RobotDescription.builtin("g1" | "simple_humanoid")``.
///
/// Raises:
///     ConfigError: an unknown frame or joint, a wrong size, a non-finite value, a
///         fixed-base model.
///     UrdfError: a URDF that does not parse.
#[pyclass(name = "RobotDescription", module = "poise", from_py_object)]
#[derive(Clone)]
pub struct PyRobotDescription {
    pub(crate) inner: RobotDescription,
}

#[pymethods]
impl PyRobotDescription {
    #[new]
    #[pyo3(signature = (urdf, feet, standing = None, standing_joints = None, torque_limits = None, name = None))]
    fn new(
        py: Python<'_>,
        urdf: &str,
        feet: Vec<(String, Matrix<'_>)>,
        standing: Option<Vector<'_>>,
        standing_joints: Option<std::collections::HashMap<String, f64>>,
        torque_limits: Option<Vector<'_>>,
        name: Option<String>,
    ) -> PyResult<Self> {
        let text = if urdf.trim_start().starts_with('<') {
            urdf.to_owned()
        } else {
            std::fs::read_to_string(urdf).map_err(|e| config_error(format!("cannot read URDF `{urdf}`: {e}")))?
        };
        let model = py
            .detach(|| Model::from_urdf_str(&text, poise_rbd::BaseKind::Floating))
            .py()?;
        if feet.len() != 2 {
            return Err(config_error(format!(
                "feet: expected 2 (left, right), got {}",
                feet.len()
            )));
        }
        let foot = |k: usize| -> PyResult<FootConfig> {
            Ok(FootConfig {
                frame: feet[k].0.clone(),
                corners: corners(&feet[k].0, &feet[k].1)?,
            })
        };
        let feet = [foot(0)?, foot(1)?];
        let mut q = poise_rbd::neutral(&model);
        if let Some(s) = standing {
            crate::convert::fill("standing", &s, &mut q)?;
        }
        for (joint, value) in standing_joints.unwrap_or_default() {
            let j = model
                .joint_id(&joint)
                .ok_or_else(|| config_error(format!("standing_joints: unknown joint `{joint}`")))?;
            q[model.joints[j].idx_q] = value;
        }
        let name = name.unwrap_or_else(|| model.name.clone());
        let mut inner = RobotDescription::new(name, model, feet, q).py()?;
        if let Some(t) = torque_limits {
            let t = t.view("torque_limits")?;
            inner.set_torque_limits(&t.iter().copied().collect::<Vec<_>>()).py()?;
        }
        Ok(Self { inner })
    }

    /// A vendored biped: "g1" or "simple_humanoid".
    #[staticmethod]
    fn builtin(name: &str) -> PyResult<Self> {
        let robot = name
            .parse::<Robot>()
            .map_err(|e| PyValueError::new_err(format!("{e}; the walking controller takes g1 or simple_humanoid")))?;
        Ok(Self {
            inner: RobotDescription::builtin(robot).py()?,
        })
    }

    #[getter]
    fn name(&self) -> &str {
        &self.inner.name
    }
    #[getter]
    fn nq(&self) -> usize {
        self.inner.model().nq
    }
    #[getter]
    fn nv(&self) -> usize {
        self.inner.model().nv
    }
    /// The actuated joints' names in q/v order.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.inner.joint_names().map(str::to_owned).collect()
    }
    /// The foot frames (left, right).
    #[getter]
    fn foot_frames(&self) -> (String, String) {
        let f = self.inner.feet();
        (f[0].frame.clone(), f[1].frame.clone())
    }
    /// The standing posture (nq).
    fn standing_posture<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.inner.standing().as_slice())
    }
    /// Each sole's corners in its foot frame, (2, 4, 3).
    fn sole_corners<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f64>> {
        sole_corners(py, &self.inner)
    }
    /// The joint torque limits (nv − 6), N m.
    fn torque_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.inner.torque_limits().as_slice())
    }
    fn __repr__(&self) -> String {
        let f = self.inner.feet();
        format!(
            "RobotDescription('{}', feet=('{}', '{}'), nq={})",
            self.inner.name,
            f[0].frame,
            f[1].frame,
            self.inner.model().nq
        )
    }
}

fn sole_corners<'py>(py: Python<'py>, robot: &RobotDescription) -> Bound<'py, PyArray3<f64>> {
    let c = robot.sole_corners();
    Array3::from_shape_fn((2, 4, 3), |(f, i, a)| c[f][i][a]).into_pyarray(py)
}

/// The robot argument: a vendored name or a description.
#[derive(FromPyObject)]
pub enum RobotArg<'py> {
    Name(String),
    Description(PyRef<'py, PyRobotDescription>),
}

/// The walking controller (DESIGN §12): observation in, joint command out, once per
/// control tick (1 kHz by default); stand / walk / footstep commands between ticks.
///
/// ``WalkingController(robot="g1", *, formulation="D", objective="cop",
/// backend="riccati", horizon=250, mpc_iterations=3, control_period=0.001,
/// single_support=0.6, double_support=0.2, initial_double_support=1.0,
/// weight_shift=0.4, swing_apex=0.05, max_steps=64, joint_gains=(0.0, 0.0))``;
/// ``robot`` is "g1", "simple_humanoid" or a ``RobotDescription``;
/// ``mpc_iterations=None`` solves each MPC QP in the tick it starts.
///
/// ``step(t, q, v, foot_wrenches=None)`` takes q (nq) and v (nv) in Pinocchio's
/// layout (base quaternion x, y, z, w; base velocities in the base frame; convert
/// MuJoCo's with ``poise.from_mujoco``) and optionally the (2, 6) foot wrenches
/// (the ground's wrench on each foot about its frame origin, in that frame,
/// ``[fx, fy, fz, tx, ty, tz]``), and returns a dict with "tau", "q_des", "v_des",
/// "kp", "kd" (nv − 6 each, actuated joint order): apply
/// ``tau + kp (q_des − q) + kd (v_des − v)``. The GIL is released while it runs.
///
/// Raises:
///     ConfigError: a bad setting or command.
///     ModelError: a bad observation (the controller takes the next one).
///     RuntimeError: a command while walking, or a tick the controller could not
///         compute.
#[pyclass(name = "WalkingController", module = "poise")]
pub struct PyWalkingController {
    /// Locked per call (waiting with the GIL released), so threads may share one
    /// controller: `step` and `step_sensors` release the GIL while they run.
    state: std::sync::Mutex<WalkingState>,
}

struct WalkingState {
    ctl: WalkingController,
    q: DVector<f64>,
    v: DVector<f64>,
    wrenches: [Force; 2],
    /// The joints' positions and velocities of `step_sensors` (na).
    joint_positions: DVector<f64>,
    joint_velocities: DVector<f64>,
}

/// A joint command as the dict `step` returns.
fn command_dict<'py>(py: Python<'py>, c: &poise_humanoid::JointCommand) -> PyResult<Bound<'py, PyDict>> {
    let d = convert::record(py, "JointCommand")?;
    d.set_item("tau", vector(py, c.tau.as_slice()))?;
    d.set_item("q_des", vector(py, c.q_des.as_slice()))?;
    d.set_item("v_des", vector(py, c.v_des.as_slice()))?;
    d.set_item("kp", vector(py, c.kp.as_slice()))?;
    d.set_item("kd", vector(py, c.kd.as_slice()))?;
    Ok(d)
}

impl PyWalkingController {
    fn locked(&self, py: Python<'_>) -> std::sync::MutexGuard<'_, WalkingState> {
        convert::lock(py, &self.state)
    }
}

impl WalkingState {
    /// Copies a (2, 6) foot-wrench array into `wrenches`; whether one was given.
    fn read_wrenches(&mut self, foot_wrenches: Option<Matrix<'_>>) -> PyResult<bool> {
        let Some(w) = foot_wrenches else {
            return Ok(false);
        };
        let w = w.view("foot_wrenches")?;
        convert::check_shape("foot_wrenches", w.shape(), &[2, 6])?;
        for (k, wrench) in self.wrenches.iter_mut().enumerate() {
            for r in 0..6 {
                wrench[r] = w[(k, r)];
            }
        }
        Ok(true)
    }
}

#[pymethods]
impl PyWalkingController {
    #[new]
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (
        robot = RobotArg::Name("g1".into()), *, formulation = "D", objective = "cop", backend = "riccati",
        horizon = 250, mpc_iterations = Some(3), control_period = 1e-3, single_support = 0.6,
        double_support = 0.2, initial_double_support = 1.0, weight_shift = 0.4, swing_apex = 0.05,
        max_steps = 64, joint_gains = (0.0, 0.0), stepping = false, step_weight = None, step_change_weight = None,
        aim_threshold = None
    ))]
    fn new(
        py: Python<'_>,
        robot: RobotArg<'_>,
        formulation: &str,
        objective: &str,
        backend: &str,
        horizon: usize,
        mpc_iterations: Option<u32>,
        control_period: f64,
        single_support: f64,
        double_support: f64,
        initial_double_support: f64,
        weight_shift: f64,
        swing_apex: f64,
        max_steps: usize,
        joint_gains: (f64, f64),
        stepping: bool,
        step_weight: Option<f64>,
        step_change_weight: Option<f64>,
        aim_threshold: Option<f64>,
    ) -> PyResult<Self> {
        let robot = match robot {
            RobotArg::Name(name) => PyRobotDescription::builtin(&name)?.inner,
            RobotArg::Description(d) => d.inner.clone(),
        };
        let config = WalkingConfig {
            scheme: formulation
                .parse::<Scheme>()
                .map_err(|e| PyValueError::new_err(e.to_string()))?,
            objective: objective
                .parse()
                .map_err(|e: poise_mpc_core::ParseError| PyValueError::new_err(e.to_string()))?,
            backend: backend_kind(backend)?,
            horizon,
            mpc_iterations_per_tick: mpc_iterations,
            control_period,
            timing: StepTiming {
                initial_double_support,
                single_support,
                double_support,
                weight_shift,
            },
            swing_apex,
            max_steps,
            joint_kp: joint_gains.0,
            joint_kd: joint_gains.1,
            stepping: crate::walk::step_adaptation(stepping, step_weight, step_change_weight, aim_threshold)?,
            ..WalkingConfig::default()
        };
        let (nq, nv) = (robot.model().nq, robot.model().nv);
        let ctl = py.detach(|| WalkingController::new(robot, config)).py()?;
        Ok(Self {
            state: std::sync::Mutex::new(WalkingState {
                ctl,
                q: DVector::zeros(nq),
                v: DVector::zeros(nv),
                wrenches: [Force::zeros(); 2],
                joint_positions: DVector::zeros(nv - 6),
                joint_velocities: DVector::zeros(nv - 6),
            }),
        })
    }

    /// One control tick; see the class docs.
    #[pyo3(signature = (t, q, v, foot_wrenches = None))]
    fn step<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        q: Vector<'py>,
        v: Vector<'py>,
        foot_wrenches: Option<Matrix<'py>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let s = &mut *self.locked(py);
        fill("q", &q, &mut s.q)?;
        fill("v", &v, &mut s.v)?;
        let with_wrenches = s.read_wrenches(foot_wrenches)?;
        let ctl = &mut s.ctl;
        let (q, v, wrenches) = (&s.q, &s.v, &s.wrenches);
        let obs = Observation {
            t,
            q,
            v,
            foot_wrenches: with_wrenches.then_some(wrenches),
        };
        py.detach(|| ctl.step(&obs).map(|_| ())).py()?;
        command_dict(py, ctl.command())
    }

    /// One control tick from the robot's sensors: the state estimator (attitude
    /// filter, contact-aided Kalman filter, stance from the foot loads) in front of
    /// ``step``. ``joint_positions`` and ``joint_velocities`` (nv − 6, actuated
    /// order), ``imu_quat`` the IMU's orientation (x, y, z, w: convert MuJoCo's
    /// framequat, w first), ``imu_gyro`` its angular velocity and ``imu_acc`` its
    /// specific force (+9.81 up at rest), both in the IMU frame, and optionally the
    /// (2, 6) foot wrenches. Returns the command dict of ``step``; the GIL is
    /// released while it runs. A bad reading raises ``ModelError`` and changes
    /// nothing.
    #[pyo3(signature = (t, joint_positions, joint_velocities, imu_quat, imu_gyro, imu_acc, foot_wrenches = None))]
    #[allow(clippy::too_many_arguments)]
    fn step_sensors<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        joint_positions: Vector<'py>,
        joint_velocities: Vector<'py>,
        imu_quat: [f64; 4],
        imu_gyro: [f64; 3],
        imu_acc: [f64; 3],
        foot_wrenches: Option<Matrix<'py>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let s = &mut *self.locked(py);
        fill("joint_positions", &joint_positions, &mut s.joint_positions)?;
        fill("joint_velocities", &joint_velocities, &mut s.joint_velocities)?;
        let with_wrenches = s.read_wrenches(foot_wrenches)?;
        let quaternion = nalgebra::Quaternion::new(imu_quat[3], imu_quat[0], imu_quat[1], imu_quat[2]);
        let norm = quaternion.norm();
        if norm.is_nan() || (norm - 1.0).abs() > 1e-3 {
            return Err(model_error(format!("imu_quat has norm {norm}, not 1")));
        }
        let ctl = &mut s.ctl;
        let reading = poise_humanoid::SensorReading {
            t,
            joint_positions: &s.joint_positions,
            joint_velocities: &s.joint_velocities,
            imu_orientation: nalgebra::UnitQuaternion::new_unchecked(quaternion / norm),
            imu_angular_velocity: imu_gyro.into(),
            imu_specific_force: imu_acc.into(),
            foot_wrenches: with_wrenches.then_some(&s.wrenches),
        };
        py.detach(|| ctl.step_sensors(&reading).map(|_| ())).py()?;
        command_dict(py, ctl.command())
    }

    /// The q and v (Pinocchio's layout) the estimator gave at the last
    /// ``step_sensors``.
    fn estimated_state<'py>(&self, py: Python<'py>) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let s = &mut *self.locked(py);
        let ctl = &s.ctl;
        let (q, v) = ctl.estimated_state();
        (vector(py, q.as_slice()), vector(py, v.as_slice()))
    }

    /// Stand on both feet where they are (refused while walking).
    fn stand(&self, py: Python<'_>) -> PyResult<()> {
        let s = &mut *self.locked(py);
        s.ctl.stand().py()
    }

    /// Walk ``steps`` steps of ``step_length`` m along +x, left foot first, the feet
    /// ``step_width`` m apart (None: as they stand), then close the feet and stand.
    #[pyo3(signature = (steps, step_length = 0.2, step_width = None))]
    fn walk(&self, py: Python<'_>, steps: usize, step_length: f64, step_width: Option<f64>) -> PyResult<()> {
        let s = &mut *self.locked(py);
        s.ctl.walk(steps, step_length, step_width).py()
    }

    /// Walk through ``steps`` ((n, 2): the touch-down places of the swinging feet,
    /// alternating, ``first_swing`` = "left" or "right" first).
    #[pyo3(signature = (steps, first_swing = "left"))]
    fn set_footsteps(&self, py: Python<'_>, steps: Matrix<'_>, first_swing: &str) -> PyResult<()> {
        let s = &mut *self.locked(py);
        let side = match first_swing {
            "left" => Side::Left,
            "right" => Side::Right,
            other => {
                return Err(config_error(format!(
                    "first_swing must be `left` or `right`, got `{other}`"
                )))
            }
        };
        let a = steps.view("steps")?;
        if a.ncols() != 2 {
            return Err(config_error(format!(
                "steps has shape {}, expected (n, 2)",
                convert::shape_text(a.shape())
            )));
        }
        let list: Vec<[f64; 2]> = a.rows().into_iter().map(|r| [r[0], r[1]]).collect();
        s.ctl.set_footsteps(side, &list).py()
    }

    /// The standing posture the controller holds (nq).
    fn standing_posture<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let s = &mut *self.locked(py);
        vector(py, s.ctl.robot().standing().as_slice())
    }

    /// Each sole's corners in its foot frame, (2, 4, 3).
    fn sole_corners<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f64>> {
        let s = &mut *self.locked(py);
        sole_corners(py, s.ctl.robot())
    }

    /// The actuated joints' names, in command order.
    #[getter]
    fn joint_names(&self, py: Python<'_>) -> Vec<String> {
        let s = &mut *self.locked(py);
        s.ctl.robot().joint_names().map(str::to_owned).collect()
    }
    /// The foot frames (left, right).
    #[getter]
    fn foot_frames(&self, py: Python<'_>) -> (String, String) {
        let s = &mut *self.locked(py);
        let ctl = &s.ctl;
        let f = ctl.robot().feet();
        (f[0].frame.clone(), f[1].frame.clone())
    }
    #[getter]
    fn nq(&self, py: Python<'_>) -> usize {
        let s = &mut *self.locked(py);
        s.q.len()
    }
    #[getter]
    fn nv(&self, py: Python<'_>) -> usize {
        let s = &mut *self.locked(py);
        s.v.len()
    }
    /// Whether each foot (left, right) is in stance.
    #[getter]
    fn stance(&self, py: Python<'_>) -> (bool, bool) {
        let s = &mut *self.locked(py);
        let s = s.ctl.stance();
        (s[0], s[1])
    }
    /// Whether the robot stands (a new walk is taken).
    #[getter]
    fn is_standing(&self, py: Python<'_>) -> bool {
        let s = &mut *self.locked(py);
        s.ctl.is_standing()
    }
    /// The COP commanded at the last tick (world x, y), m.
    #[getter]
    fn cop_command<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let s = &mut *self.locked(py);
        vector(py, &s.ctl.cop_command())
    }
    /// The measured COP of the last tick (world), None without foot wrenches.
    #[getter]
    fn measured_cop<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        let s = &mut *self.locked(py);
        s.ctl.measured_cop().map(|c| vector(py, c.as_slice()))
    }
    /// COM (world) of the last observation.
    #[getter]
    fn com<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let s = &mut *self.locked(py);
        vector(py, s.ctl.com().0.as_slice())
    }
    /// The COM the MPC predicts over its horizon, (2, N): x and y rows, m.
    #[getter]
    fn predicted_com<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let s = &mut *self.locked(py);
        let ctl = &s.ctl;
        let (x, y) = (ctl.predicted_com(0), ctl.predicted_com(1));
        let n = x.len().min(y.len());
        Array2::from_shape_fn((2, n), |(a, i)| if a == 0 { x[i] } else { y[i] }).into_pyarray(py)
    }
    /// The MPC's support box now, [[xmin, xmax], [ymin, ymax]] (world), m.
    #[getter]
    fn support_polygon<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let s = &mut *self.locked(py);
        let s = s.ctl.support_polygon();
        Array2::from_shape_fn((2, 2), |(a, i)| s[a][i]).into_pyarray(py)
    }
    /// Time since the first observation, s.
    #[getter]
    fn time(&self, py: Python<'_>) -> f64 {
        let s = &mut *self.locked(py);
        s.ctl.time()
    }
}

/// A (q, v) or (qpos, qvel) pair of arrays.
type StatePair<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// MuJoCo's floating-base (qpos, qvel) → Pinocchio's (q, v): the quaternion from
/// (w, x, y, z) to (x, y, z, w) (normalised), the base linear velocity from the
/// world frame into the base frame; the joints unchanged.
///
/// Raises:
///     ModelError: sizes that are not a floating base's, a zero quaternion.
#[pyfunction]
pub fn from_mujoco<'py>(py: Python<'py>, qpos: Vector<'py>, qvel: Vector<'py>) -> PyResult<StatePair<'py>> {
    let (qpos, qvel) = (qpos.view("qpos")?.to_vec(), qvel.view("qvel")?.to_vec());
    let (mut q, mut v) = (vec![0.0; qpos.len()], vec![0.0; qvel.len()]);
    poise_rbd::from_mujoco(&qpos, &qvel, &mut q, &mut v).py()?;
    Ok((q.into_pyarray(py), v.into_pyarray(py)))
}

/// Pinocchio's (q, v) → MuJoCo's (qpos, qvel); the inverse of ``from_mujoco``.
///
/// Raises:
///     ModelError: sizes that are not a floating base's, a zero quaternion.
#[pyfunction]
pub fn to_mujoco<'py>(py: Python<'py>, q: Vector<'py>, v: Vector<'py>) -> PyResult<StatePair<'py>> {
    let (q, v) = (q.view("q")?.to_vec(), v.view("v")?.to_vec());
    let (mut qpos, mut qvel) = (vec![0.0; q.len()], vec![0.0; v.len()]);
    poise_rbd::to_mujoco(&q, &v, &mut qpos, &mut qvel).py()?;
    Ok((qpos.into_pyarray(py), qvel.into_pyarray(py)))
}
