//! Forward kinematics (Pinocchio `forwardKinematics`, `updateFramePlacements`):
//! one pass over `parents`, first order (placements), second order (velocities),
//! third (accelerations, without gravity). Frame velocities and accelerations in a
//! [`ReferenceFrame`]. Allocation-free.

use nalgebra::{DVector, Vector3};

use crate::error::{check_configuration, check_vec, DynamicsError};
use crate::model::ReferenceFrame;
use crate::spatial::{ang, cross_motion, join, lin, Motion, Se3};
use crate::{Data, Model};

/// Placements `liMi`, `oMi` for configuration q.
pub fn forward_kinematics(model: &Model, data: &mut Data, q: &DVector<f64>) -> Result<(), DynamicsError> {
    check_configuration(model, q)?;
    placements(model, data, q);
    Ok(())
}

pub(crate) fn placements(model: &Model, data: &mut Data, q: &DVector<f64>) {
    for i in 1..model.njoints() {
        let j = &model.joints[i];
        let mj = j.kind.transform(&q.as_slice()[j.idx_q..j.idx_q + j.nq()]);
        data.li_m_i[i] = j.placement.compose(&mj);
        data.o_m_i[i] = data.o_m_i[j.parent].compose(&data.li_m_i[i]);
    }
}

/// Placements, joint velocities and joint accelerations (gravity-free) for (q, v, a).
/// With `a = 0` the frame accelerations are the drift `J̇ v` (see
/// [`frame_acceleration`]).
pub fn forward_kinematics_acc(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
    a: &DVector<f64>,
) -> Result<(), DynamicsError> {
    check_configuration(model, q)?;
    check_vec("v", model.nv, v)?;
    check_vec("a", model.nv, a)?;
    motion_pass(model, data, q, v, Some(a));
    Ok(())
}

/// Placements and velocities for (q, v) with zero joint acceleration, and the frame
/// placements: afterwards [`frame_acceleration`] returns the drift `J̇ v`.
pub fn compute_drift_kinematics(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
) -> Result<(), DynamicsError> {
    check_configuration(model, q)?;
    check_vec("v", model.nv, v)?;
    motion_pass(model, data, q, v, None);
    frame_placements(model, data);
    Ok(())
}

pub(crate) fn motion_pass(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
    a: Option<&DVector<f64>>,
) {
    placements(model, data, q);
    for i in 1..model.njoints() {
        let j = &model.joints[i];
        let vj = j.kind.motion(&v.as_slice()[j.idx_v..j.idx_v + j.nv()]);
        let m = &data.li_m_i[i];
        let vi = m.act_inv_motion(&data.v[j.parent]) + vj;
        let mut ai = m.act_inv_motion(&data.a[j.parent]) + cross_motion(&vi, &vj);
        if let Some(a) = a {
            ai += j.kind.motion(&a.as_slice()[j.idx_v..j.idx_v + j.nv()]);
        }
        data.v[i] = vi;
        data.a[i] = ai;
    }
}

/// `oMf` for every frame from the current `oMi`.
pub fn frame_placements(model: &Model, data: &mut Data) {
    for (k, f) in model.frames.iter().enumerate() {
        data.o_m_f[k] = data.o_m_i[f.parent_joint].compose(&f.placement);
    }
}

/// Placement of frame `frame` after `forward_kinematics` (computes it from `oMi`).
pub fn frame_placement(model: &Model, data: &Data, frame: usize) -> Result<Se3, DynamicsError> {
    let f = model.frames.get(frame).ok_or(DynamicsError::UnknownFrame(frame))?;
    Ok(data.o_m_i[f.parent_joint].compose(&f.placement))
}

/// Frame velocity `J_rf v` (after a velocity pass).
pub fn frame_velocity(model: &Model, data: &Data, frame: usize, rf: ReferenceFrame) -> Result<Motion, DynamicsError> {
    let f = model.frames.get(frame).ok_or(DynamicsError::UnknownFrame(frame))?;
    let o_m_f = data.o_m_i[f.parent_joint].compose(&f.placement);
    let vl = f.placement.act_inv_motion(&data.v[f.parent_joint]);
    Ok(express(&o_m_f, &vl, rf))
}

/// Frame acceleration defined as `d/dt (J_rf v) = J_rf a + J̇_rf v`, where `J_rf`
/// is the frame Jacobian in `rf` (Pinocchio `getFrameJacobianTimeVariation(rf) v`
/// for a = 0). So LOCAL is the spatial acceleration of the frame (Pinocchio
/// `getFrameAcceleration(LOCAL)`), LOCAL_WORLD_ALIGNED the classical acceleration
/// of the origin and the angular acceleration in world axes
/// (`getFrameClassicalAcceleration(LOCAL_WORLD_ALIGNED)`), WORLD the spatial
/// acceleration in world coordinates. The rigid-contact constraint of DESIGN §7 is
/// `J_rf qdd + drift = 0` in any of them.
pub fn frame_acceleration(
    model: &Model,
    data: &Data,
    frame: usize,
    rf: ReferenceFrame,
) -> Result<Motion, DynamicsError> {
    let f = model.frames.get(frame).ok_or(DynamicsError::UnknownFrame(frame))?;
    let o_m_f = data.o_m_i[f.parent_joint].compose(&f.placement);
    let al = f.placement.act_inv_motion(&data.a[f.parent_joint]);
    Ok(match rf {
        ReferenceFrame::LocalWorldAligned => {
            let vl = f.placement.act_inv_motion(&data.v[f.parent_joint]);
            let r = &o_m_f.rotation;
            let classical: Vector3<f64> = lin(&al) + ang(&vl).cross(&lin(&vl));
            join(&(r * classical), &(r * ang(&al)))
        }
        _ => express(&o_m_f, &al, rf),
    })
}

/// A local spatial motion of a frame at `oMf`, expressed in `rf`.
pub(crate) fn express(o_m_f: &Se3, m: &Motion, rf: ReferenceFrame) -> Motion {
    match rf {
        ReferenceFrame::Local => *m,
        ReferenceFrame::World => o_m_f.act_motion(m),
        ReferenceFrame::LocalWorldAligned => join(&(o_m_f.rotation * lin(m)), &(o_m_f.rotation * ang(m))),
    }
}
