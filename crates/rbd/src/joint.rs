//! Joint kinds, their transforms and motion subspaces, and the configuration-space
//! helpers (`neutral`, `integrate`, `random_configuration`) that hide the
//! quaternion in q (Pinocchio `joint-configuration.hpp`).
//!
//! Layouts follow Pinocchio exactly: the free-flyer has q = [p (3), quat xyzw (4)]
//! and v = [linear, angular] in the joint (base) frame; a continuous joint is
//! Pinocchio's unbounded revolute, q = [cos θ, sin θ], v = [θ̇].

use nalgebra::{DVector, Matrix3, Quaternion, Rotation3, Unit, UnitQuaternion, Vector3};

use crate::error::{check_configuration, check_vec, DynamicsError};
use crate::spatial::{join, Motion, Se3};
use crate::Model;

/// The closed set of joint kinds (STYLE: closed sets are enums).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointKind {
    /// Joint 0 only: the fixed world.
    Universe,
    /// 6-dof floating base (URDF root on request).
    FreeFlyer,
    /// URDF `revolute`: rotation about a unit axis, q = \[θ\].
    Revolute { axis: Vector3<f64> },
    /// URDF `continuous`: q = [cos θ, sin θ].
    RevoluteUnbounded { axis: Vector3<f64> },
    /// URDF `prismatic`: translation along a unit axis.
    Prismatic { axis: Vector3<f64> },
}

impl JointKind {
    pub fn nq(&self) -> usize {
        match self {
            JointKind::Universe => 0,
            JointKind::FreeFlyer => 7,
            JointKind::Revolute { .. } | JointKind::Prismatic { .. } => 1,
            JointKind::RevoluteUnbounded { .. } => 2,
        }
    }
    pub fn nv(&self) -> usize {
        match self {
            JointKind::Universe => 0,
            JointKind::FreeFlyer => 6,
            _ => 1,
        }
    }

    /// Joint transform `M_J(q)` (child joint frame in its placement frame); `q` is
    /// this joint's slice.
    #[inline]
    pub fn transform(&self, q: &[f64]) -> Se3 {
        match self {
            JointKind::Universe => Se3::identity(),
            JointKind::FreeFlyer => {
                let quat = Quaternion::new(q[6], q[3], q[4], q[5]);
                let r = UnitQuaternion::new_unchecked(quat).to_rotation_matrix();
                Se3::new(*r.matrix(), Vector3::new(q[0], q[1], q[2]))
            }
            JointKind::Revolute { axis } => Se3::new(rot(axis, q[0].sin(), q[0].cos()), Vector3::zeros()),
            JointKind::RevoluteUnbounded { axis } => Se3::new(rot(axis, q[1], q[0]), Vector3::zeros()),
            JointKind::Prismatic { axis } => Se3::new(Matrix3::identity(), axis * q[0]),
        }
    }

    /// Column k of the motion subspace S (constant in the joint frame for all kinds).
    #[inline]
    pub fn subspace_col(&self, k: usize) -> Motion {
        match self {
            JointKind::Universe => Motion::zeros(),
            JointKind::FreeFlyer => {
                let mut m = Motion::zeros();
                m[k] = 1.0;
                m
            }
            JointKind::Revolute { axis } | JointKind::RevoluteUnbounded { axis } => join(&Vector3::zeros(), axis),
            JointKind::Prismatic { axis } => join(axis, &Vector3::zeros()),
        }
    }

    /// Joint velocity `S v_J` from this joint's slice of v.
    #[inline]
    pub fn motion(&self, v: &[f64]) -> Motion {
        match self {
            JointKind::Universe => Motion::zeros(),
            JointKind::FreeFlyer => Motion::from_column_slice(&v[..6]),
            _ => self.subspace_col(0) * v[0],
        }
    }
}

/// Rotation about a unit axis given sin and cos of the angle (Rodrigues).
fn rot(axis: &Vector3<f64>, s: f64, c: f64) -> Matrix3<f64> {
    let k = crate::spatial::skew(axis);
    Matrix3::identity() + k * s + k * k * (1.0 - c)
}

/// Pinocchio's `neutral`: zero joints, identity base quaternion, cos = 1.
pub fn neutral(model: &Model) -> DVector<f64> {
    let mut q = DVector::zeros(model.nq);
    for j in &model.joints {
        match j.kind {
            JointKind::FreeFlyer => q[j.idx_q + 6] = 1.0,
            JointKind::RevoluteUnbounded { .. } => q[j.idx_q] = 1.0,
            _ => {}
        }
    }
    q
}

/// `q_out = q ⊕ v dt` on the configuration manifold (Pinocchio `integrate(q, v*dt)`):
/// the free-flyer moves by the SE3 exponential of its body twist, unbounded joints
/// rotate their (cos, sin). Allocation-free.
pub fn integrate(
    model: &Model,
    q: &DVector<f64>,
    v: &DVector<f64>,
    dt: f64,
    q_out: &mut DVector<f64>,
) -> Result<(), DynamicsError> {
    check_configuration(model, q)?;
    check_vec("v", model.nv, v)?;
    crate::error::check_len("q_out", model.nq, q_out.len())?;
    if !dt.is_finite() {
        return Err(DynamicsError::NonFinite("dt"));
    }
    for j in &model.joints {
        let (iq, iv) = (j.idx_q, j.idx_v);
        match j.kind {
            JointKind::Universe => {}
            JointKind::FreeFlyer => {
                let vl = Vector3::new(v[iv], v[iv + 1], v[iv + 2]) * dt;
                let w = Vector3::new(v[iv + 3], v[iv + 4], v[iv + 5]) * dt;
                let q0 = UnitQuaternion::new_unchecked(Quaternion::new(q[iq + 6], q[iq + 3], q[iq + 4], q[iq + 5]));
                let t = w.norm();
                let k = crate::spatial::skew(&w);
                // Left Jacobian of SO(3): translation part of exp6.
                let (a, b) = if t < 1e-6 {
                    (0.5 - t * t / 24.0, 1.0 / 6.0 - t * t / 120.0)
                } else {
                    ((1.0 - t.cos()) / (t * t), (t - t.sin()) / (t * t * t))
                };
                let vjac = Matrix3::identity() + k * a + k * k * b;
                let dp = q0.to_rotation_matrix() * (vjac * vl);
                let dq = UnitQuaternion::from_scaled_axis(w);
                let mut q1 = q0 * dq;
                if q1.coords.dot(&q0.coords) < 0.0 {
                    q1 = UnitQuaternion::new_unchecked(-q1.into_inner());
                }
                for r in 0..3 {
                    q_out[iq + r] = q[iq + r] + dp[r];
                }
                q_out[iq + 3] = q1.i;
                q_out[iq + 4] = q1.j;
                q_out[iq + 5] = q1.k;
                q_out[iq + 6] = q1.w;
            }
            JointKind::RevoluteUnbounded { .. } => {
                let (c0, s0) = (q[iq], q[iq + 1]);
                let (s, c) = (v[iv] * dt).sin_cos();
                q_out[iq] = c0 * c - s0 * s;
                q_out[iq + 1] = s0 * c + c0 * s;
            }
            _ => q_out[iq] = q[iq] + v[iv] * dt,
        }
    }
    Ok(())
}

/// A random configuration inside the position limits, from a seed (SplitMix64).
/// Joints whose limits are infinite draw from [-π, π]; a free-flyer draws its
/// position in [-1, 1]³ and a uniform unit quaternion.
pub fn random_configuration(model: &Model, seed: u64, q: &mut DVector<f64>) -> Result<(), DynamicsError> {
    crate::error::check_len("q", model.nq, q.len())?;
    let mut state = seed;
    let mut uniform = move || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    };
    for j in &model.joints {
        let iq = j.idx_q;
        match j.kind {
            JointKind::Universe => {}
            JointKind::FreeFlyer => {
                for r in 0..3 {
                    q[iq + r] = 2.0 * uniform() - 1.0;
                }
                let axis = Vector3::new(uniform() - 0.5, uniform() - 0.5, uniform() - 0.5);
                let axis = Unit::try_new(axis, 1e-9).unwrap_or(Vector3::z_axis());
                let r = UnitQuaternion::from_rotation_matrix(&Rotation3::from_axis_angle(
                    &axis,
                    std::f64::consts::PI * (2.0 * uniform() - 1.0),
                ));
                q[iq + 3] = r.i;
                q[iq + 4] = r.j;
                q[iq + 5] = r.k;
                q[iq + 6] = r.w;
            }
            JointKind::RevoluteUnbounded { .. } => {
                let t = std::f64::consts::PI * (2.0 * uniform() - 1.0);
                q[iq] = t.cos();
                q[iq + 1] = t.sin();
            }
            _ => {
                let (lo, hi) = (model.lower_position_limit[iq], model.upper_position_limit[iq]);
                let (lo, hi) = if lo.is_finite() && hi.is_finite() && lo < hi && hi - lo < 1e6 {
                    (lo, hi)
                } else {
                    (-std::f64::consts::PI, std::f64::consts::PI)
                };
                q[iq] = lo + (hi - lo) * uniform();
            }
        }
    }
    Ok(())
}
