//! Composite rigid-body algorithm (Featherstone's CRBA; Pinocchio `crba.hxx`):
//! the joint-space inertia matrix M(q), written in full (both triangles) to
//! `data.mass_matrix`. Backward pass over world-frame composite inertias (see
//! [`crba`]). Allocation-free (fixed-size 6×6 blocks).

use nalgebra::{DMatrix, DVector, Vector6};

use crate::error::{check_configuration, DynamicsError};
use crate::{Data, Model};

/// M(q); writes and returns `data.mass_matrix` (and the world joint Jacobian
/// columns into `data.jacobian`, as Pinocchio's `crba` fills `data.J`).
///
/// Pinocchio's world-frame variant: composite inertias `oYcrb` in world
/// coordinates accumulate toward the root; for each motion-subspace column
/// `S_ik` (world) the force `F = oYcrb_i S_ik` pairs with the world columns of
/// every supporting joint, `M[jr, ik] = S_jr · F`. No 6×6 products per ancestor.
pub fn crba<'d>(model: &Model, data: &'d mut Data, q: &DVector<f64>) -> Result<&'d DMatrix<f64>, DynamicsError> {
    check_configuration(model, q)?;
    crate::kinematics::placements(model, data, q);
    crate::jacobian::fill_world_columns(model, data);
    for i in 1..model.njoints() {
        data.ycrb[i] = model.inertias[i].transformed(&data.o_m_i[i]).matrix();
    }
    for i in (1..model.njoints()).rev() {
        let ji = &model.joints[i];
        for k in 0..ji.nv() {
            let col = ji.idx_v + k;
            let f: Vector6<f64> = data.ycrb[i] * data.jacobian.fixed_view::<6, 1>(0, col);
            for j in model.support(i) {
                let jj = &model.joints[j];
                for r in 0..jj.nv() {
                    let row = jj.idx_v + r;
                    let val = data.jacobian.fixed_view::<6, 1>(0, row).dot(&f);
                    data.mass_matrix[(row, col)] = val;
                    data.mass_matrix[(col, row)] = val;
                }
            }
        }
        if ji.parent > 0 {
            let y = data.ycrb[i];
            data.ycrb[ji.parent] += y;
        }
    }
    Ok(&data.mass_matrix)
}

/// The inertia each dof sees when every other dof is free, `1 / (M⁻¹)_ii` at q:
/// the smallest inertia an explicit joint spring or damper acts on (smaller than
/// `M_ii`, which locks the other joints), so gains sized on it stay stable.
/// Allocates (a Cholesky factor and M⁻¹): for setting gains, not for a tick.
pub fn effective_joint_inertia(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
) -> Result<DVector<f64>, DynamicsError> {
    let m = crba(model, data, q)?.clone();
    let inv = m.cholesky().ok_or(DynamicsError::Singular(0))?.inverse();
    Ok(inv.diagonal().map(|d| if d > 0.0 { 1.0 / d } else { f64::INFINITY }))
}
