//! Joint and frame Jacobians (Pinocchio `computeJointJacobians`,
//! `getFrameJacobian`): `data.jacobian` holds each joint's motion-subspace columns
//! in the world (spatial, 6 × nv); a frame Jacobian takes the columns of the
//! joints supporting it and expresses them in a [`ReferenceFrame`]. For the contact
//! and task rows of the whole-body QP (DESIGN §7). Allocation-free.

use nalgebra::{DMatrix, DVector};

use crate::error::{check_configuration, DynamicsError};
use crate::kinematics::express;
use crate::model::ReferenceFrame;
use crate::{Data, Model};

/// Placements, frame placements and the world joint Jacobians for q.
pub fn compute_joint_jacobians<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &DVector<f64>,
) -> Result<&'d DMatrix<f64>, DynamicsError> {
    check_configuration(model, q)?;
    crate::kinematics::placements(model, data, q);
    crate::kinematics::frame_placements(model, data);
    fill_world_columns(model, data);
    Ok(&data.jacobian)
}

pub(crate) fn fill_world_columns(model: &Model, data: &mut Data) {
    for i in 1..model.njoints() {
        let j = &model.joints[i];
        for k in 0..j.nv() {
            let col = data.o_m_i[i].act_motion(&j.kind.subspace_col(k));
            data.jacobian.set_column(j.idx_v + k, &col);
        }
    }
}

/// Jacobian of frame `frame` in `rf` into `out` (6 × nv), after
/// `compute_joint_jacobians`: `out v` is [`crate::kinematics::frame_velocity`].
pub fn frame_jacobian(
    model: &Model,
    data: &Data,
    frame: usize,
    rf: ReferenceFrame,
    out: &mut DMatrix<f64>,
) -> Result<(), DynamicsError> {
    let f = model.frames.get(frame).ok_or(DynamicsError::UnknownFrame(frame))?;
    if out.nrows() != 6 || out.ncols() != model.nv {
        return Err(DynamicsError::Shape {
            what: "frame Jacobian",
            rows: out.nrows(),
            cols: out.ncols(),
            er: 6,
            ec: model.nv,
        });
    }
    out.fill(0.0);
    let o_m_f = data.o_m_i[f.parent_joint].compose(&f.placement);
    for j in model.support(f.parent_joint) {
        let jm = &model.joints[j];
        for k in 0..jm.nv() {
            let c = jm.idx_v + k;
            let w = nalgebra::Vector6::from_iterator(data.jacobian.column(c).iter().copied());
            let local = o_m_f.act_inv_motion(&w);
            out.set_column(c, &express(&o_m_f, &local, rf));
        }
    }
    Ok(())
}
