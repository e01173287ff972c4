//! `poise.Robot`: the rigid-body dynamics of `poise-rbd` (DESIGN §7) with numpy in
//! and out. A `Robot` owns its immutable `Model`, one `Data` and input buffers, all
//! sized at construction, so a call copies its arguments into preallocated vectors,
//! runs the allocation-free algorithm and copies the result into a fresh numpy array
//! (the only allocation). Calls take microseconds, so they keep the GIL: releasing
//! it would cost more than the work.
//!

use nalgebra::{DMatrix, DVector};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use poise_rbd as rbd;
use poise_rbd::{BaseKind, Data, Model, ReferenceFrame};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::convert::{self, fill, vector, Vector};
use crate::error::ResultExt;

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
    pub(crate) model: Model,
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
        let text = name.parse::<poise_rbd::Robot>().map(|r| r.urdf()).map_err(|_| {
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
            .is_some_and(|j| j.kind == rbd::JointKind::FreeFlyer)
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
        vector(py, rbd::neutral(&self.model).as_slice())
    }

    /// A random configuration inside the position limits, reproducible from ``seed``.
    #[pyo3(signature = (seed = 0))]
    fn random_configuration<'py>(&mut self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyArray1<f64>>> {
        rbd::random_configuration(&self.model, seed, &mut self.q_out).py()?;
        Ok(vector(py, self.q_out.as_slice()))
    }

    /// ``q ⊕ v dt`` on the configuration manifold (Pinocchio ``integrate(q, v*dt)``).
    fn integrate<'py>(
        &mut self,
        py: Python<'py>,
        q: Vector<'py>,
        v: Vector<'py>,
        dt: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        fill("q", &q, &mut self.q)?;
        fill("v", &v, &mut self.v)?;
        rbd::integrate(&self.model, &self.q, &self.v, dt, &mut self.q_out).py()?;
        Ok(vector(py, self.q_out.as_slice()))
    }

    /// Joint-space inertia matrix M(q) (CRBA), full symmetric (nv × nv).
    fn mass_matrix<'py>(&mut self, py: Python<'py>, q: Vector<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        fill("q", &q, &mut self.q)?;
        let m = rbd::crba(&self.model, &mut self.data, &self.q).py()?;
        Ok(convert::matrix(py, m))
    }

    /// Inverse dynamics tau = M(q) a + h(q, v) (RNEA), nv.
    fn rnea<'py>(
        &mut self,
        py: Python<'py>,
        q: Vector<'py>,
        v: Vector<'py>,
        a: Vector<'py>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        fill("q", &q, &mut self.q)?;
        fill("v", &v, &mut self.v)?;
        fill("a", &a, &mut self.a)?;
        let tau = rbd::rnea(&self.model, &mut self.data, &self.q, &self.v, &self.a).py()?;
        Ok(vector(py, tau.as_slice()))
    }

    /// Nonlinear effects h(q, v) = C(q, v) v + g(q), nv.
    fn nonlinear_effects<'py>(
        &mut self,
        py: Python<'py>,
        q: Vector<'py>,
        v: Vector<'py>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        fill("q", &q, &mut self.q)?;
        fill("v", &v, &mut self.v)?;
        let h = rbd::nonlinear_effects(&self.model, &mut self.data, &self.q, &self.v).py()?;
        Ok(vector(py, h.as_slice()))
    }

    /// Generalised gravity g(q), nv.
    fn gravity<'py>(&mut self, py: Python<'py>, q: Vector<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        fill("q", &q, &mut self.q)?;
        let g = rbd::generalized_gravity(&self.model, &mut self.data, &self.q).py()?;
        Ok(vector(py, g.as_slice()))
    }

    /// Forward dynamics ddq = M⁻¹ (tau - h) (ABA), nv.
    fn aba<'py>(
        &mut self,
        py: Python<'py>,
        q: Vector<'py>,
        v: Vector<'py>,
        tau: Vector<'py>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        fill("q", &q, &mut self.q)?;
        fill("v", &v, &mut self.v)?;
        fill("tau", &tau, &mut self.a)?;
        let ddq = rbd::aba(&self.model, &mut self.data, &self.q, &self.v, &self.a).py()?;
        Ok(vector(py, ddq.as_slice()))
    }

    /// World placement of a frame (name or index) as a 4 × 4 homogeneous matrix.
    fn frame_placement<'py>(
        &mut self,
        py: Python<'py>,
        q: Vector<'py>,
        frame: FrameArg,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let f = self.frame_index(&frame)?;
        fill("q", &q, &mut self.q)?;
        rbd::forward_kinematics(&self.model, &mut self.data, &self.q).py()?;
        let p = rbd::frame_placement(&self.model, &self.data, f).py()?;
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
        q: Vector<'py>,
        frame: FrameArg,
        reference: &str,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let f = self.frame_index(&frame)?;
        let rf = reference_frame(reference)?;
        fill("q", &q, &mut self.q)?;
        rbd::compute_joint_jacobians(&self.model, &mut self.data, &self.q).py()?;
        rbd::frame_jacobian(&self.model, &self.data, f, rf, &mut self.jac).py()?;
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
        q: Vector<'py>,
        v: Vector<'py>,
        frame: FrameArg,
        reference: &str,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let f = self.frame_index(&frame)?;
        let rf = reference_frame(reference)?;
        fill("q", &q, &mut self.q)?;
        fill("v", &v, &mut self.v)?;
        rbd::compute_drift_kinematics(&self.model, &mut self.data, &self.q, &self.v).py()?;
        let d = rbd::frame_acceleration(&self.model, &self.data, f, rf).py()?;
        Ok(vector(py, d.as_slice()))
    }

    /// Centre of mass in the world (3).
    fn com<'py>(&mut self, py: Python<'py>, q: Vector<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        fill("q", &q, &mut self.q)?;
        let c = rbd::center_of_mass(&self.model, &mut self.data, &self.q).py()?;
        Ok(vector(py, c.as_slice()))
    }

    /// COM Jacobian (3 × nv, world axes).
    fn com_jacobian<'py>(&mut self, py: Python<'py>, q: Vector<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        fill("q", &q, &mut self.q)?;
        let j = rbd::jacobian_center_of_mass(&self.model, &mut self.data, &self.q).py()?;
        Ok(convert::matrix(py, j))
    }

    /// Centroidal momentum matrix Ag (6 × nv): ``Ag @ v`` is the [linear; angular]
    /// momentum about the COM in world axes (Pinocchio ``computeCentroidalMap``).
    fn centroidal_map<'py>(&mut self, py: Python<'py>, q: Vector<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        fill("q", &q, &mut self.q)?;
        let ag = rbd::centroidal_map(&self.model, &mut self.data, &self.q).py()?;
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
