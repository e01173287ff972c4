//! Composite rigid-body algorithm (Featherstone's CRBA; Pinocchio `crba.hxx`):
//! the joint-space inertia matrix M(q), written in full (both triangles) to
//! `data.mass_matrix`. Backward pass: composite inertias `Ycrb` accumulate toward
//! the root; each joint's force columns `Ycrb S` are carried up its support to
//! fill its row of M. Allocation-free (fixed-size 6×6 blocks).

use nalgebra::{DMatrix, DVector, Matrix6};

use crate::error::{check_vec, DynamicsError};
use crate::{Data, Model};

/// M(q); writes and returns `data.mass_matrix`.
pub fn crba<'d>(model: &Model, data: &'d mut Data, q: &DVector<f64>) -> Result<&'d DMatrix<f64>, DynamicsError> {
    check_vec("q", model.nq, q)?;
    crate::kinematics::placements(model, data, q);
    for i in 1..model.njoints() {
        data.ycrb[i] = model.inertias[i].matrix();
    }
    for i in (1..model.njoints()).rev() {
        let ji = &model.joints[i];
        let ni = ji.nv();
        let mut f = Matrix6::zeros();
        for k in 0..ni {
            f.set_column(k, &(data.ycrb[i] * ji.kind.subspace_col(k)));
        }
        let mut j = i;
        loop {
            let jj = &model.joints[j];
            for r in 0..jj.nv() {
                let s = jj.kind.subspace_col(r);
                for k in 0..ni {
                    let val = s.dot(&f.column(k));
                    data.mass_matrix[(jj.idx_v + r, ji.idx_v + k)] = val;
                    data.mass_matrix[(ji.idx_v + k, jj.idx_v + r)] = val;
                }
            }
            if jj.parent == 0 {
                break;
            }
            let x = data.li_m_i[j].force_matrix();
            f = x * f;
            j = jj.parent;
        }
        if ji.parent > 0 {
            let x = data.li_m_i[i].force_matrix();
            let y = x * data.ycrb[i] * x.transpose();
            data.ycrb[ji.parent] += y;
        }
    }
    Ok(&data.mass_matrix)
}
