//! Articulated-body algorithm (Featherstone's ABA; Pinocchio `aba.hxx`): forward
//! dynamics `ddq = M⁻¹ (tau - h)` in O(n), three passes: velocities and bias
//! forces; articulated inertias toward the root; accelerations from the root
//! (gravity as the universe acceleration `-g`). The free-flyer root solves its
//! 6×6 articulated inertia by a stack Cholesky. Allocation-free. This is the
//! forward dynamics of the multibody plant (DESIGN §10), which passes the contact
//! and push forces as external forces ([`aba_with_forces`]).

use nalgebra::{DVector, Vector6};

use crate::error::{check_configuration, check_len, check_vec, DynamicsError};
use crate::joint::JointKind;
use crate::spatial::{cross_force, cross_motion, Force};
use crate::{Data, Model};

/// Joint accelerations for (q, v, tau); writes and returns `data.ddq`.
pub fn aba<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
    tau: &DVector<f64>,
) -> Result<&'d DVector<f64>, DynamicsError> {
    check_configuration(model, q)?;
    check_vec("v", model.nv, v)?;
    check_vec("tau", model.nv, tau)?;
    run(model, data, q, v, tau, None)
}

/// Joint accelerations for (q, v, tau) under external forces (Pinocchio
/// `aba(model, data, q, v, tau, fext)`): `fext[i]` acts on the body of joint i,
/// expressed in that joint's LOCAL frame, `[force; torque about the joint origin]`,
/// one per joint including the universe (`fext[0]` is ignored). Solves
/// `M ddq + h = tau + Σ_i J_iᵀ fext_i` with `J_i` the LOCAL Jacobian of joint i.
/// Writes and returns `data.ddq`.
pub fn aba_with_forces<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
    tau: &DVector<f64>,
    fext: &[Force],
) -> Result<&'d DVector<f64>, DynamicsError> {
    check_configuration(model, q)?;
    check_vec("v", model.nv, v)?;
    check_vec("tau", model.nv, tau)?;
    check_len("fext", model.njoints(), fext.len())?;
    if !fext.iter().all(|f| f.iter().all(|x| x.is_finite())) {
        return Err(DynamicsError::NonFinite("fext"));
    }
    run(model, data, q, v, tau, Some(fext))
}

fn run<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
    tau: &DVector<f64>,
    fext: Option<&[Force]>,
) -> Result<&'d DVector<f64>, DynamicsError> {
    crate::kinematics::placements(model, data, q);
    let nj = model.njoints();
    for i in 1..nj {
        let j = &model.joints[i];
        let vj = j.kind.motion(&v.as_slice()[j.idx_v..j.idx_v + j.nv()]);
        let vi = data.li_m_i[i].act_inv_motion(&data.v[j.parent]) + vj;
        data.v[i] = vi;
        data.c[i] = cross_motion(&vi, &vj);
        let inertia = &model.inertias[i];
        data.ycrb[i] = inertia.matrix();
        data.pa[i] = cross_force(&vi, &inertia.mul_motion(&vi));
        if let Some(f) = fext {
            // An applied force enters the bias force with the opposite sign.
            data.pa[i] -= f[i];
        }
    }
    for i in (1..nj).rev() {
        let j = &model.joints[i];
        match j.kind {
            JointKind::FreeFlyer => {
                // Root only (the URDF builder guarantees it): keep u = tau - pA.
                let t = Vector6::from_column_slice(&tau.as_slice()[j.idx_v..j.idx_v + 6]);
                data.u_scalar[i] = t - data.pa[i];
            }
            _ => {
                let s = j.kind.subspace_col(0);
                let u = data.ycrb[i] * s;
                let d = s.dot(&u);
                if d <= 0.0 || !d.is_finite() {
                    return Err(DynamicsError::Singular(i));
                }
                let dinv = 1.0 / d;
                let uu = tau[j.idx_v] - s.dot(&data.pa[i]);
                data.u_vec[i] = u;
                data.d_inv[i] = dinv;
                data.u_scalar[i][0] = uu;
                if j.parent > 0 {
                    let ia = data.ycrb[i] - u * u.transpose() * dinv;
                    let pa = data.pa[i] + ia * data.c[i] + u * (uu * dinv);
                    let x = data.li_m_i[i].force_matrix();
                    let y = x * ia * x.transpose();
                    data.ycrb[j.parent] += y;
                    data.pa[j.parent] += x * pa;
                }
            }
        }
    }
    data.a_gf[0] = crate::rnea::minus_gravity(model);
    for i in 1..nj {
        let j = &model.joints[i];
        let ap = data.li_m_i[i].act_inv_motion(&data.a_gf[j.parent]) + data.c[i];
        match j.kind {
            JointKind::FreeFlyer => {
                let chol = data.ycrb[i].cholesky().ok_or(DynamicsError::Singular(i))?;
                let rhs = data.u_scalar[i] - data.ycrb[i] * ap;
                let qdd = chol.solve(&rhs);
                for k in 0..6 {
                    data.ddq[j.idx_v + k] = qdd[k];
                }
                data.a_gf[i] = ap + qdd;
            }
            _ => {
                let qdd = (data.u_scalar[i][0] - data.u_vec[i].dot(&ap)) * data.d_inv[i];
                data.ddq[j.idx_v] = qdd;
                data.a_gf[i] = ap + j.kind.subspace_col(0) * qdd;
            }
        }
    }
    Ok(&data.ddq)
}
