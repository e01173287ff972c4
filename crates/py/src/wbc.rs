//! `poise.Robot`: the rigid-body dynamics of `poise-wbc` (DESIGN §7) with numpy in
//! and out. A `Robot` owns its immutable `Model`, one `Data` and input buffers, all
//! sized at construction, so a call copies its arguments into preallocated vectors,
//! runs the allocation-free algorithm and copies the result into a fresh numpy array
//! (the only allocation). Calls take microseconds, so they keep the GIL: releasing
//! it would cost more than the work.
//!
//! `poise.WholeBodyController`: the whole-body inverse-dynamics QP of DESIGN §7
//! (paper eqs 22–25) on a `Robot`'s model; one tick per `solve`, which releases the
//! GIL (a tick is hundreds of microseconds) and returns a dict of numpy arrays.

use nalgebra::{DMatrix, DVector, Matrix3, Vector2, Vector3};
use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use poise_wbc::{
    self as wbc, BaseKind, ContactSet, Data, FootConfig, Model, ReferenceFrame, Se3, WbcConfig, WbcReference,
    WbcSolver, WbcWeights, WholeBodyController,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert;
use crate::error::{config_error, model_error, ResultExt};

const G1: &str = include_str!("../../wbc/robots/g1_29dof_rev_1_0.urdf");
const SIMPLE_HUMANOID: &str = include_str!("../../wbc/robots/simple_humanoid.urdf");
const SOLO12: &str = include_str!("../../wbc/robots/solo12.urdf");

/// The URDFs vendored in `crates/wbc/robots`, by their `Robot.builtin` names.
fn builtin_urdf(name: &str) -> Option<&'static str> {
    match name {
        "g1" | "g1_29dof_rev_1_0" => Some(G1),
        "simple_humanoid" => Some(SIMPLE_HUMANOID),
        "solo12" => Some(SOLO12),
        _ => None,
    }
}

fn base_kind(floating_base: bool) -> BaseKind {
    if floating_base {
        BaseKind::Floating
    } else {
        BaseKind::Fixed
    }
}

fn reference_frame(name: &str) -> PyResult<ReferenceFrame> {
    match name {
        "local_world_aligned" | "LOCAL_WORLD_ALIGNED" => Ok(ReferenceFrame::LocalWorldAligned),
        "local" | "LOCAL" => Ok(ReferenceFrame::Local),
        "world" | "WORLD" => Ok(ReferenceFrame::World),
        _ => Err(PyValueError::new_err(format!(
            "unknown reference frame `{name}` (local_world_aligned, local, world)"
        ))),
    }
}

/// A frame argument: its name or its index in `Robot.frame_names`.
#[derive(FromPyObject)]
pub enum FrameArg {
    Index(usize),
    Name(String),
}

/// Copies a 1-D array into a preallocated buffer after checking its length and
/// that every entry is finite.
fn fill(what: &str, a: &PyReadonlyArray1<'_, f64>, out: &mut DVector<f64>) -> PyResult<()> {
    let view = a.as_array();
    if view.len() != out.len() {
        return Err(model_error(format!(
            "{what} has length {}, expected {}",
            view.len(),
            out.len()
        )));
    }
    for (o, x) in out.iter_mut().zip(view.iter()) {
        if !x.is_finite() {
            return Err(model_error(format!("{what} contains a non-finite value")));
        }
        *o = *x;
    }
    Ok(())
}

fn vector<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// A robot model (from URDF) with its dynamics, in Pinocchio's conventions.
///
/// ``q = [base position (3), base quaternion xyzw (4), joints]`` and
/// ``v = [base linear, base angular]`` in the base frame, then joint rates, for a
/// floating base; only the joints for a fixed base. Spatial vectors are
/// ``[linear; angular]``; gravity is (0, 0, -9.81). Results match Pinocchio
/// (``pin.buildModelFromUrdf(path, pin.JointModelFreeFlyer())``) to 1e-9.
///
/// Build with ``Robot.from_urdf(path)``, ``Robot.from_urdf_string(text)`` or
/// ``Robot.builtin("g1" | "simple_humanoid" | "solo12")``. Every array argument is
/// a 1-D float64 numpy array; a wrong length or a NaN raises ``ValueError``
/// (``poise.ModelError``) and leaves the robot usable.
#[pyclass(name = "Robot", module = "poise")]
pub struct PyRobot {
    model: Model,
    data: Data,
    q: DVector<f64>,
    v: DVector<f64>,
    a: DVector<f64>,
    q_out: DVector<f64>,
    jac: DMatrix<f64>,
}

impl PyRobot {
    fn new(model: Model) -> Self {
        let data = Data::new(&model);
        let (nq, nv) = (model.nq, model.nv);
        PyRobot {
            model,
            data,
            q: DVector::zeros(nq),
            v: DVector::zeros(nv),
            a: DVector::zeros(nv),
            q_out: DVector::zeros(nq),
            jac: DMatrix::zeros(6, nv),
        }
    }

    fn frame_index(&self, frame: &FrameArg) -> PyResult<usize> {
        match frame {
            FrameArg::Index(i) if *i < self.model.frames.len() => Ok(*i),
            FrameArg::Index(i) => Err(PyValueError::new_err(format!(
                "frame index {i} does not exist ({} has {} frames)",
                self.model.name,
                self.model.frames.len()
            ))),
            FrameArg::Name(name) => self.model.frame_id(name).ok_or_else(|| {
                PyValueError::new_err(format!(
                    "unknown frame `{name}` in {} (see Robot.frame_names)",
                    self.model.name
                ))
            }),
        }
    }
}

#[pymethods]
impl PyRobot {
    /// Loads a URDF file; ``floating_base`` adds a free-flyer root joint.
    ///
    /// Raises:
    ///     UrdfError: the file cannot be read or is not a valid kinematic tree.
    #[staticmethod]
    #[pyo3(signature = (path, floating_base = true))]
    fn from_urdf(py: Python<'_>, path: std::path::PathBuf, floating_base: bool) -> PyResult<Self> {
        let model = py.detach(|| Model::from_urdf(&path, base_kind(floating_base))).py()?;
        Ok(PyRobot::new(model))
    }

    /// Builds a robot from URDF text.
    ///
    /// Raises:
    ///     UrdfError: the text is not a valid URDF kinematic tree.
    #[staticmethod]
    #[pyo3(signature = (text, floating_base = true))]
    fn from_urdf_string(py: Python<'_>, text: &str, floating_base: bool) -> PyResult<Self> {
        let model = py
            .detach(|| Model::from_urdf_str(text, base_kind(floating_base)))
            .py()?;
        Ok(PyRobot::new(model))
    }

    /// One of the URDFs embedded in the wheel: "g1" (Unitree G1, 29 DoF),
    /// "simple_humanoid" or "solo12".
    #[staticmethod]
    #[pyo3(signature = (name, floating_base = true))]
    fn builtin(py: Python<'_>, name: &str, floating_base: bool) -> PyResult<Self> {
        let text = builtin_urdf(name).ok_or_else(|| {
            PyValueError::new_err(format!("unknown builtin robot `{name}` (g1, simple_humanoid, solo12)"))
        })?;
        Self::from_urdf_string(py, text, floating_base)
    }

    /// The URDF robot name.
    #[getter]
    fn name(&self) -> &str {
        &self.model.name
    }
    /// Configuration dimension.
    #[getter]
    fn nq(&self) -> usize {
        self.model.nq
    }
    /// Velocity dimension.
    #[getter]
    fn nv(&self) -> usize {
        self.model.nv
    }
    /// Whether the root is a free-flyer joint.
    #[getter]
    fn floating_base(&self) -> bool {
        self.model
            .joints
            .get(1)
            .is_some_and(|j| j.kind == wbc::JointKind::FreeFlyer)
    }
    /// Moving joints in Pinocchio's order (without "universe"; "root_joint" first
    /// for a floating base).
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.model.joints.iter().skip(1).map(|j| j.name.clone()).collect()
    }
    /// Every frame (index = position), "universe" first.
    #[getter]
    fn frame_names(&self) -> Vec<String> {
        self.model.frames.iter().map(|f| f.name.clone()).collect()
    }
    /// Lower position limits (nq); the free-flyer's entries are -inf… as in Pinocchio.
    #[getter]
    fn lower_position_limit<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.model.lower_position_limit.as_slice())
    }
    /// Upper position limits (nq).
    #[getter]
    fn upper_position_limit<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.model.upper_position_limit.as_slice())
    }
    /// Velocity limits (nv).
    #[getter]
    fn velocity_limit<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.model.velocity_limit.as_slice())
    }
    /// Effort (torque) limits (nv).
    #[getter]
    fn effort_limit<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.model.effort_limit.as_slice())
    }
    /// Total mass of the moving bodies, kg.
    #[getter]
    fn total_mass(&self) -> f64 {
        self.model.total_mass()
    }

    /// Index of a frame by name (a link frame wins over a joint of the same name).
    fn frame_id(&self, name: String) -> PyResult<usize> {
        self.frame_index(&FrameArg::Name(name))
    }

    /// The neutral configuration (zero joints, identity base quaternion).
    fn neutral<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, wbc::neutral(&self.model).as_slice())
    }

    /// A random configuration inside the position limits, reproducible from ``seed``.
    #[pyo3(signature = (seed = 0))]
    fn random_configuration<'py>(&mut self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyArray1<f64>>> {
        wbc::random_configuration(&self.model, seed, &mut self.q_out).py()?;
        Ok(vector(py, self.q_out.as_slice()))
    }

    /// ``q ⊕ v dt`` on the configuration manifold (Pinocchio ``integrate(q, v*dt)``).
    fn integrate<'py>(
        &mut self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
        v: PyReadonlyArray1<'py, f64>,
        dt: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        fill("q", &q, &mut self.q)?;
        fill("v", &v, &mut self.v)?;
        wbc::integrate(&self.model, &self.q, &self.v, dt, &mut self.q_out).py()?;
        Ok(vector(py, self.q_out.as_slice()))
    }

    /// Joint-space inertia matrix M(q) (CRBA), full symmetric (nv × nv).
    fn mass_matrix<'py>(
        &mut self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        fill("q", &q, &mut self.q)?;
        let m = wbc::crba(&self.model, &mut self.data, &self.q).py()?;
        Ok(convert::matrix(py, m))
    }

    /// Inverse dynamics tau = M(q) a + h(q, v) (RNEA), nv.
    fn rnea<'py>(
        &mut self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
        v: PyReadonlyArray1<'py, f64>,
        a: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        fill("q", &q, &mut self.q)?;
        fill("v", &v, &mut self.v)?;
        fill("a", &a, &mut self.a)?;
        let tau = wbc::rnea(&self.model, &mut self.data, &self.q, &self.v, &self.a).py()?;
        Ok(vector(py, tau.as_slice()))
    }

    /// Nonlinear effects h(q, v) = C(q, v) v + g(q), nv.
    fn nonlinear_effects<'py>(
        &mut self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
        v: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        fill("q", &q, &mut self.q)?;
        fill("v", &v, &mut self.v)?;
        let h = wbc::nonlinear_effects(&self.model, &mut self.data, &self.q, &self.v).py()?;
        Ok(vector(py, h.as_slice()))
    }

    /// Generalised gravity g(q), nv.
    fn gravity<'py>(&mut self, py: Python<'py>, q: PyReadonlyArray1<'py, f64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        fill("q", &q, &mut self.q)?;
        let g = wbc::generalized_gravity(&self.model, &mut self.data, &self.q).py()?;
        Ok(vector(py, g.as_slice()))
    }

    /// Forward dynamics ddq = M⁻¹ (tau - h) (ABA), nv.
    fn aba<'py>(
        &mut self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
        v: PyReadonlyArray1<'py, f64>,
        tau: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        fill("q", &q, &mut self.q)?;
        fill("v", &v, &mut self.v)?;
        fill("tau", &tau, &mut self.a)?;
        let ddq = wbc::aba(&self.model, &mut self.data, &self.q, &self.v, &self.a).py()?;
        Ok(vector(py, ddq.as_slice()))
    }

    /// World placement of a frame (name or index) as a 4 × 4 homogeneous matrix.
    fn frame_placement<'py>(
        &mut self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
        frame: FrameArg,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let f = self.frame_index(&frame)?;
        fill("q", &q, &mut self.q)?;
        wbc::forward_kinematics(&self.model, &mut self.data, &self.q).py()?;
        let p = wbc::frame_placement(&self.model, &self.data, f).py()?;
        let h = Array2::from_shape_fn((4, 4), |(i, j)| match (i, j) {
            (3, 3) => 1.0,
            (3, _) => 0.0,
            (_, 3) => p.translation[i],
            _ => p.rotation[(i, j)],
        });
        Ok(h.into_pyarray(py))
    }

    /// Frame Jacobian (6 × nv, rows [linear; angular]) in ``reference``:
    /// "local_world_aligned" (default), "local" or "world" (Pinocchio
    /// ``getFrameJacobian``).
    #[pyo3(signature = (q, frame, reference = "local_world_aligned"))]
    fn frame_jacobian<'py>(
        &mut self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
        frame: FrameArg,
        reference: &str,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let f = self.frame_index(&frame)?;
        let rf = reference_frame(reference)?;
        fill("q", &q, &mut self.q)?;
        wbc::compute_joint_jacobians(&self.model, &mut self.data, &self.q).py()?;
        wbc::frame_jacobian(&self.model, &self.data, f, rf, &mut self.jac).py()?;
        Ok(convert::matrix(py, &self.jac))
    }

    /// The drift ``J̇ v`` of a frame in ``reference`` (6, [linear; angular]): the
    /// frame acceleration at zero joint acceleration, so a rigid contact reads
    /// ``J qdd + drift = 0``. Equals Pinocchio
    /// ``getFrameJacobianTimeVariation(rf) @ v``; LOCAL is the spatial acceleration,
    /// LOCAL_WORLD_ALIGNED the classical one.
    #[pyo3(signature = (q, v, frame, reference = "local_world_aligned"))]
    fn frame_acceleration_drift<'py>(
        &mut self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
        v: PyReadonlyArray1<'py, f64>,
        frame: FrameArg,
        reference: &str,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let f = self.frame_index(&frame)?;
        let rf = reference_frame(reference)?;
        fill("q", &q, &mut self.q)?;
        fill("v", &v, &mut self.v)?;
        wbc::compute_drift_kinematics(&self.model, &mut self.data, &self.q, &self.v).py()?;
        let d = wbc::frame_acceleration(&self.model, &self.data, f, rf).py()?;
        Ok(vector(py, d.as_slice()))
    }

    /// Centre of mass in the world (3).
    fn com<'py>(&mut self, py: Python<'py>, q: PyReadonlyArray1<'py, f64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        fill("q", &q, &mut self.q)?;
        let c = wbc::center_of_mass(&self.model, &mut self.data, &self.q).py()?;
        Ok(vector(py, c.as_slice()))
    }

    /// COM Jacobian (3 × nv, world axes).
    fn com_jacobian<'py>(
        &mut self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        fill("q", &q, &mut self.q)?;
        let j = wbc::jacobian_center_of_mass(&self.model, &mut self.data, &self.q).py()?;
        Ok(convert::matrix(py, j))
    }

    /// Centroidal momentum matrix Ag (6 × nv): ``Ag @ v`` is the [linear; angular]
    /// momentum about the COM in world axes (Pinocchio ``computeCentroidalMap``).
    fn centroidal_map<'py>(
        &mut self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        fill("q", &q, &mut self.q)?;
        let ag = wbc::centroidal_map(&self.model, &mut self.data, &self.q).py()?;
        Ok(convert::matrix(py, ag))
    }

    fn __repr__(&self) -> String {
        format!(
            "Robot({:?}, nq={}, nv={}, floating_base={})",
            self.model.name,
            self.model.nq,
            self.model.nv,
            if self.floating_base() { "True" } else { "False" }
        )
    }
}

/// Optional world (x, y) COP references, left and right.
type CopPair = (Option<[f64; 2]>, Option<[f64; 2]>);

fn contact_set(name: &str) -> PyResult<ContactSet> {
    match name {
        "both" => Ok(ContactSet::Both),
        "left" => Ok(ContactSet::Left),
        "right" => Ok(ContactSet::Right),
        _ => Err(PyValueError::new_err(format!(
            "unknown contact set `{name}` (both, left, right)"
        ))),
    }
}

fn contact_label(c: ContactSet) -> &'static str {
    match c {
        ContactSet::Both => "both",
        ContactSet::Left => "left",
        ContactSet::Right => "right",
    }
}

/// A 3-vector argument: finite, length 3.
fn vec3(what: &str, a: &PyReadonlyArray1<'_, f64>) -> PyResult<Vector3<f64>> {
    let mut out = DVector::zeros(3);
    fill(what, a, &mut out)?;
    Ok(Vector3::new(out[0], out[1], out[2]))
}

/// A 4 × 4 homogeneous transform argument (rotation part used as given).
fn placement(what: &str, a: &PyReadonlyArray2<'_, f64>) -> PyResult<Se3> {
    let m = a.as_array();
    if m.shape() != [4, 4] {
        return Err(model_error(format!(
            "{what} has shape {:?}, expected (4, 4)",
            m.shape()
        )));
    }
    if !m.iter().all(|x| x.is_finite()) {
        return Err(model_error(format!("{what} contains a non-finite value")));
    }
    let rotation = Matrix3::from_fn(|i, j| m[[i, j]]);
    Ok(Se3::new(rotation, Vector3::new(m[[0, 3]], m[[1, 3]], m[[2, 3]])))
}

fn set_weight(w: &mut WbcWeights, key: &str, value: f64) -> PyResult<()> {
    let slot = match key {
        "com" => &mut w.com,
        "swing" => &mut w.swing,
        "cop" => &mut w.cop,
        "posture" => &mut w.posture,
        "base_orientation" => &mut w.base_orientation,
        "angular_momentum" => &mut w.angular_momentum,
        "qdd_reg" => &mut w.qdd_reg,
        "tau_reg" => &mut w.tau_reg,
        "force_reg" => &mut w.force_reg,
        _ => {
            return Err(config_error(format!(
                "unknown weight `{key}` (com, swing, cop, posture, base_orientation, angular_momentum, qdd_reg, tau_reg, force_reg)"
            )))
        }
    };
    *slot = value;
    Ok(())
}

/// The whole-body inverse-dynamics QP (DESIGN §7, paper eqs 22–25) on a robot.
///
/// Each tick maps a COM acceleration command (from the MPC), with COM, swing-foot,
/// COP and posture tasks, to joint torques ``tau`` (the actuated dofs, nv − 6),
/// joint accelerations ``qdd`` and corner contact forces, under the floating-base
/// equations of motion, rigid stance contacts, torque limits and exact friction
/// cones. ``feet`` defaults to the G1 soles; for another robot pass
/// ``[(left_frame, left_corners), (right_frame, right_corners)]``, corners a
/// 4 × 3 array in the frame. ``weights`` is a dict with any of ``com``, ``swing``,
/// ``cop``, ``posture``, ``base_orientation``, ``qdd_reg``, ``tau_reg``, ``force_reg``.
/// ``contact_damping`` (1/s, default 20) makes the stance rows J q̈ + J̇v = −k J v
/// (0: rigid contact). ``solver`` is "ipm" (ours, default) or "clarabel" (the
/// reference).
///
/// Raises:
///     ConfigError: a bad setting, an unknown frame or weight, a fixed-base robot.
#[pyclass(name = "WholeBodyController", module = "poise")]
pub struct PyWholeBodyController {
    ctl: WholeBodyController,
    data: Data,
    q: DVector<f64>,
    v: DVector<f64>,
}

#[pymethods]
impl PyWholeBodyController {
    #[new]
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (
        robot, *, feet = None, friction = None, min_normal_force = None, torque_limit_scale = None,
        weights = None, com_gains = None, swing_gains = None, posture_gains = None,
        contact_damping = None, max_iter = None, tolerance = None, solver = "ipm"
    ))]
    fn new(
        py: Python<'_>,
        robot: PyRef<'_, PyRobot>,
        feet: Option<Vec<(String, Vec<[f64; 3]>)>>,
        friction: Option<f64>,
        min_normal_force: Option<f64>,
        torque_limit_scale: Option<f64>,
        weights: Option<std::collections::HashMap<String, f64>>,
        com_gains: Option<(f64, f64)>,
        swing_gains: Option<(f64, f64)>,
        posture_gains: Option<(f64, f64)>,
        contact_damping: Option<f64>,
        max_iter: Option<u32>,
        tolerance: Option<f64>,
        solver: &str,
    ) -> PyResult<Self> {
        let mut cfg = WbcConfig::default().solver(solver.parse::<WbcSolver>().py()?);
        if let Some(feet) = feet {
            if feet.len() != 2 {
                return Err(config_error(format!(
                    "feet must be [(left_frame, corners), (right_frame, corners)], got {} entries",
                    feet.len()
                )));
            }
            let mut fc = Vec::with_capacity(2);
            for (frame, corners) in feet {
                if corners.len() != 4 {
                    return Err(config_error(format!(
                        "foot `{frame}`: corners must be 4 points (4 x 3), got {}",
                        corners.len()
                    )));
                }
                let c = |k: usize| Vector3::new(corners[k][0], corners[k][1], corners[k][2]);
                fc.push(FootConfig {
                    frame,
                    corners: [c(0), c(1), c(2), c(3)],
                });
            }
            let right = fc.pop().expect("two feet");
            let left = fc.pop().expect("two feet");
            cfg = cfg.feet(left, right);
        }
        if let Some(x) = friction {
            cfg = cfg.friction(x);
        }
        if let Some(x) = contact_damping {
            cfg = cfg.contact_damping(x);
        }
        if let Some(x) = min_normal_force {
            cfg = cfg.min_normal_force(x);
        }
        if let Some(x) = torque_limit_scale {
            cfg = cfg.torque_limit_scale(x);
        }
        if let Some(ws) = weights {
            let mut w = cfg.weights;
            for (k, v) in ws {
                set_weight(&mut w, &k, v)?;
            }
            cfg = cfg.weights(w);
        }
        if let Some((kp, kd)) = com_gains {
            cfg = cfg.com_gains(kp, kd);
        }
        if let Some((kp, kd)) = swing_gains {
            cfg = cfg.swing_gains(kp, kd);
        }
        if let Some((kp, kd)) = posture_gains {
            cfg = cfg.posture_gains(kp, kd);
        }
        if let Some(n) = max_iter {
            cfg = cfg.max_iter(n);
        }
        if let Some(t) = tolerance {
            cfg = cfg.tolerance(t);
        }
        let model = robot.model.clone();
        let (nq, nv) = (model.nq, model.nv);
        let data = Data::new(&model);
        let ctl = py.detach(|| WholeBodyController::new(model, cfg)).py()?;
        Ok(PyWholeBodyController {
            ctl,
            data,
            q: DVector::zeros(nq),
            v: DVector::zeros(nv),
        })
    }

    /// Configuration and velocity dimensions of the robot.
    #[getter]
    fn nq(&self) -> usize {
        self.ctl.model().nq
    }
    #[getter]
    fn nv(&self) -> usize {
        self.ctl.model().nv
    }
    /// Number of actuated dofs (length of ``tau``): nv − 6.
    #[getter]
    fn na(&self) -> usize {
        self.ctl.torque_limits().len()
    }
    /// "ipm" or "clarabel".
    #[getter]
    fn solver(&self) -> &'static str {
        self.ctl.config().solver.label()
    }
    /// Friction coefficient μ of the cones.
    #[getter]
    fn friction(&self) -> f64 {
        self.ctl.config().friction
    }
    /// Velocity damping k of the stance rows J q̈ + J̇v = −k J v, 1/s.
    #[getter]
    fn contact_damping(&self) -> f64 {
        self.ctl.config().contact_damping
    }
    /// Torque limits of the actuated dofs (URDF effort × torque_limit_scale).
    #[getter]
    fn torque_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.ctl.torque_limits().as_slice())
    }
    /// Left and right sole frame names.
    #[getter]
    fn foot_frames(&self) -> (String, String) {
        let f = &self.ctl.config().feet;
        (f[0].frame.clone(), f[1].frame.clone())
    }

    /// One tick at state (q, v).
    ///
    /// ``com_acc`` is the commanded COM acceleration (world, default zero);
    /// ``com_pos``/``com_vel`` the COM references of the PD feedback (default: the
    /// current COM position and velocity, so no feedback); ``contacts`` "both",
    /// "left" or "right"; ``posture`` the posture reference q* (default q);
    /// ``cop`` a pair of optional world (x, y) COP references per foot;
    /// ``left_foot``/``right_foot`` 4 × 4 world targets for a swing foot (default:
    /// its current placement).
    ///
    /// Returns a dict: ``tau`` (na), ``qdd`` (nv), ``forces`` (2, 4, 3) corner
    /// forces, world axes, ``wrench`` (2, 6) per foot at its sole frame, world
    /// axes [force; torque], ``cop`` (2, 3) (NaN without contact), ``contacts``,
    /// ``status`` ("solved", "almost_solved", "max_iterations", ...),
    /// ``fallback`` (True when the safe output replaced a failed solve),
    /// ``iterations``, ``solve_time`` (s), and ``errors``: ``com_acc`` (3),
    /// ``swing`` (2), ``cop`` (2, 2), ``posture``.
    ///
    /// Raises:
    ///     ModelError: a wrong length or a non-finite value in an argument.
    ///     ValueError: an unknown contact set.
    ///     RuntimeError: the mass matrix is not positive definite.
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (
        q, v, com_acc = None, *, contacts = "both", com_pos = None, com_vel = None, posture = None,
        cop = None, left_foot = None, right_foot = None
    ))]
    fn solve<'py>(
        &mut self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
        v: PyReadonlyArray1<'py, f64>,
        com_acc: Option<PyReadonlyArray1<'py, f64>>,
        contacts: &str,
        com_pos: Option<PyReadonlyArray1<'py, f64>>,
        com_vel: Option<PyReadonlyArray1<'py, f64>>,
        posture: Option<PyReadonlyArray1<'py, f64>>,
        cop: Option<CopPair>,
        left_foot: Option<PyReadonlyArray2<'py, f64>>,
        right_foot: Option<PyReadonlyArray2<'py, f64>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let set = contact_set(contacts)?;
        fill("q", &q, &mut self.q)?;
        fill("v", &v, &mut self.v)?;
        let mut r = WbcReference::hold(&self.ctl, &mut self.data, &self.q, &self.v).py()?;
        r.contacts = set;
        if let Some(a) = com_acc {
            r.com_acc = vec3("com_acc", &a)?;
        }
        if let Some(a) = com_pos {
            r.com_pos = vec3("com_pos", &a)?;
        }
        if let Some(a) = com_vel {
            r.com_vel = vec3("com_vel", &a)?;
        }
        if let Some(p) = posture {
            fill("posture", &p, &mut r.posture)?;
        }
        if let Some((l, rr)) = cop {
            r.cop = [
                l.map(|c| Vector2::new(c[0], c[1])),
                rr.map(|c| Vector2::new(c[0], c[1])),
            ];
        }
        if let Some(m) = left_foot {
            r.feet[0].placement = placement("left_foot", &m)?;
        }
        if let Some(m) = right_foot {
            r.feet[1].placement = placement("right_foot", &m)?;
        }
        let (ctl, data, qv, vv) = (&mut self.ctl, &mut self.data, &self.q, &self.v);
        let out = py.detach(|| ctl.step(data, qv, vv, &r).cloned()).py()?;
        let d = PyDict::new(py);
        d.set_item("tau", vector(py, out.tau.as_slice()))?;
        d.set_item("qdd", vector(py, out.qdd.as_slice()))?;
        let forces = Array3::from_shape_fn((2, 4, 3), |(f, c, a)| out.forces[f][c][a]);
        d.set_item("forces", forces.into_pyarray(py))?;
        let wrench = Array2::from_shape_fn((2, 6), |(f, k)| out.wrench[f][k]);
        d.set_item("wrench", wrench.into_pyarray(py))?;
        let cops = Array2::from_shape_fn((2, 3), |(f, k)| out.cop[f].map_or(f64::NAN, |c| c[k]));
        d.set_item("cop", cops.into_pyarray(py))?;
        d.set_item("contacts", contact_label(out.contacts))?;
        d.set_item("status", out.status.label())?;
        d.set_item("fallback", out.fallback)?;
        d.set_item("iterations", out.iterations)?;
        d.set_item("solve_time", out.solve_time)?;
        let e = PyDict::new(py);
        e.set_item("com_acc", vector(py, out.errors.com_acc.as_slice()))?;
        e.set_item("swing", vector(py, &out.errors.swing))?;
        let ce = Array2::from_shape_fn((2, 2), |(f, k)| out.errors.cop[f][k]);
        e.set_item("cop", ce.into_pyarray(py))?;
        e.set_item("posture", out.errors.posture)?;
        e.set_item("base_orientation", out.errors.base_orientation)?;
        d.set_item("errors", e)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "WholeBodyController(robot={}, nv={}, solver={})",
            self.ctl.model().name,
            self.ctl.model().nv,
            self.ctl.config().solver.label()
        )
    }
}
