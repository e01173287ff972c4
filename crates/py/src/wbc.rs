//! `poise.WholeBodyController`: the whole-body inverse-dynamics QP of DESIGN §7
//! (paper eqs 22–25) on a `Robot`'s model; one tick per `solve`, which releases the
//! GIL (a tick is hundreds of microseconds) and returns a dict of numpy arrays.

use std::sync::Mutex;

use nalgebra::{DVector, Matrix3, Vector2, Vector3};
use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray1};
use poise_rbd::{Data, Se3};
use poise_wbc::{ContactSet, FootConfig, WbcConfig, WbcReference, WbcSolver, WbcWeights, WholeBodyController};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{self, fill, vector, Matrix, Vector};
use crate::error::{config_error, model_error, ResultExt};
use crate::rbd::PyRobot;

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
fn vec3(what: &str, a: &Vector<'_>) -> PyResult<Vector3<f64>> {
    let mut out = DVector::zeros(3);
    fill(what, a, &mut out)?;
    Ok(Vector3::new(out[0], out[1], out[2]))
}

/// A 4 × 4 homogeneous transform argument (rotation part used as given).
fn placement(what: &str, a: &Matrix<'_>) -> PyResult<Se3> {
    let m = a.view(what)?;
    crate::convert::check_shape(what, m.shape(), &[4, 4])?;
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
    /// Locked per call (waiting with the GIL released), so threads may share one
    /// controller: `solve` releases the GIL while the QP runs.
    state: Mutex<WbcState>,
}

struct WbcState {
    ctl: WholeBodyController,
    data: Data,
    q: DVector<f64>,
    v: DVector<f64>,
}

impl PyWholeBodyController {
    fn locked(&self, py: Python<'_>) -> std::sync::MutexGuard<'_, WbcState> {
        convert::lock(py, &self.state)
    }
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
            cfg = cfg.feet([left, right]);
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
            state: Mutex::new(WbcState {
                ctl,
                data,
                q: DVector::zeros(nq),
                v: DVector::zeros(nv),
            }),
        })
    }

    /// Configuration and velocity dimensions of the robot.
    #[getter]
    fn nq(&self, py: Python<'_>) -> usize {
        let s = &mut *self.locked(py);
        s.ctl.model().nq
    }
    #[getter]
    fn nv(&self, py: Python<'_>) -> usize {
        let s = &mut *self.locked(py);
        s.ctl.model().nv
    }
    /// Number of actuated dofs (length of ``tau``): nv − 6.
    #[getter]
    fn na(&self, py: Python<'_>) -> usize {
        let s = &mut *self.locked(py);
        s.ctl.torque_limits().len()
    }
    /// "ipm" or "clarabel".
    #[getter]
    fn solver(&self, py: Python<'_>) -> &'static str {
        let s = &mut *self.locked(py);
        s.ctl.config().solver.label()
    }
    /// Friction coefficient μ of the cones.
    #[getter]
    fn friction(&self, py: Python<'_>) -> f64 {
        let s = &mut *self.locked(py);
        s.ctl.config().friction
    }
    /// Velocity damping k of the stance rows J q̈ + J̇v = −k J v, 1/s.
    #[getter]
    fn contact_damping(&self, py: Python<'_>) -> f64 {
        let s = &mut *self.locked(py);
        s.ctl.config().contact_damping
    }
    /// Torque limits of the actuated dofs (URDF effort × torque_limit_scale).
    #[getter]
    fn torque_limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let s = &mut *self.locked(py);
        vector(py, s.ctl.torque_limits().as_slice())
    }
    /// Left and right sole frame names.
    #[getter]
    fn foot_frames(&self, py: Python<'_>) -> (String, String) {
        let s = &mut *self.locked(py);
        let f = &s.ctl.config().feet;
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
        &self,
        py: Python<'py>,
        q: Vector<'py>,
        v: Vector<'py>,
        com_acc: Option<Vector<'py>>,
        contacts: &str,
        com_pos: Option<Vector<'py>>,
        com_vel: Option<Vector<'py>>,
        posture: Option<Vector<'py>>,
        cop: Option<CopPair>,
        left_foot: Option<Matrix<'py>>,
        right_foot: Option<Matrix<'py>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let s = &mut *self.locked(py);
        let set = contact_set(contacts)?;
        fill("q", &q, &mut s.q)?;
        fill("v", &v, &mut s.v)?;
        let mut r = WbcReference::hold(&s.ctl, &mut s.data, &s.q, &s.v).py()?;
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
        let (ctl, data, qv, vv) = (&mut s.ctl, &mut s.data, &s.q, &s.v);
        let out = py.detach(|| ctl.step(data, qv, vv, &r).cloned()).py()?;
        let d = convert::record(py, "WbcSolution")?;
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
        let e = convert::record(py, "TaskErrors")?;
        e.set_item("com_acc", vector(py, out.errors.com_acc.as_slice()))?;
        e.set_item("swing", vector(py, &out.errors.swing))?;
        let ce = Array2::from_shape_fn((2, 2), |(f, k)| out.errors.cop[f][k]);
        e.set_item("cop", ce.into_pyarray(py))?;
        e.set_item("posture", out.errors.posture)?;
        e.set_item("base_orientation", out.errors.base_orientation)?;
        d.set_item("errors", e)?;
        Ok(d)
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        let s = &mut *self.locked(py);
        format!(
            "WholeBodyController(robot={}, nv={}, solver={})",
            s.ctl.model().name,
            s.ctl.model().nv,
            s.ctl.config().solver.label()
        )
    }
}
