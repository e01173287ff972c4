//! Recursive Newton-Euler (Featherstone's RNEA; Pinocchio `rnea.hxx`): inverse
//! dynamics `tau = M(q) a + h(q, v)`, plus `h` (a = 0) and `g` (v = a = 0) used by
//! the whole-body QP's equation of motion (DESIGN §7). A forward pass over
//! `parents` for velocities, accelerations (gravity as a base acceleration of
//! `-g`) and body forces, then a backward pass projecting forces onto the joints.
//! Allocation-free.

use nalgebra::DVector;

use crate::error::{check_configuration, check_vec, DynamicsError};
use crate::spatial::{cross_force, cross_motion, join, Motion};
use crate::{Data, Model};

/// Joint torques for (q, v, a); writes and returns `data.tau`.
pub fn rnea<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
    a: &DVector<f64>,
) -> Result<&'d DVector<f64>, DynamicsError> {
    check_configuration(model, q)?;
    check_vec("v", model.nv, v)?;
    check_vec("a", model.nv, a)?;
    pass(model, data, q, Some(v), Some(a), Out::Tau);
    Ok(&data.tau)
}

/// Nonlinear effects h(q, v) = C(q, v) v + g(q); writes and returns `data.nle`.
pub fn nonlinear_effects<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
) -> Result<&'d DVector<f64>, DynamicsError> {
    check_configuration(model, q)?;
    check_vec("v", model.nv, v)?;
    pass(model, data, q, Some(v), None, Out::Nle);
    Ok(&data.nle)
}

/// Generalised gravity g(q); writes and returns `data.g`.
pub fn generalized_gravity<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &DVector<f64>,
) -> Result<&'d DVector<f64>, DynamicsError> {
    check_configuration(model, q)?;
    pass(model, data, q, None, None, Out::Gravity);
    Ok(&data.g)
}

#[derive(Clone, Copy)]
enum Out {
    Tau,
    Nle,
    Gravity,
}

/// The gravity offset: the universe accelerates at `-g` (Pinocchio's `a_gf`).
pub(crate) fn minus_gravity(model: &Model) -> Motion {
    join(&(-model.gravity), &nalgebra::Vector3::zeros())
}

fn pass(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    v: Option<&DVector<f64>>,
    a: Option<&DVector<f64>>,
    out: Out,
) {
    crate::kinematics::placements(model, data, q);
    data.v[0] = Motion::zeros();
    data.a_gf[0] = minus_gravity(model);
    for i in 1..model.njoints() {
        let j = &model.joints[i];
        let (p, r) = (j.parent, j.idx_v..j.idx_v + j.nv());
        let m = data.li_m_i[i];
        let vj = v.map_or(Motion::zeros(), |v| j.kind.motion(&v.as_slice()[r.clone()]));
        let vi = m.act_inv_motion(&data.v[p]) + vj;
        let mut ai = m.act_inv_motion(&data.a_gf[p]) + cross_motion(&vi, &vj);
        if let Some(a) = a {
            ai += j.kind.motion(&a.as_slice()[r]);
        }
        let inertia = &model.inertias[i];
        data.f[i] = inertia.mul_motion(&ai) + cross_force(&vi, &inertia.mul_motion(&vi));
        data.v[i] = vi;
        data.a_gf[i] = ai;
    }
    let tau = match out {
        Out::Tau => &mut data.tau,
        Out::Nle => &mut data.nle,
        Out::Gravity => &mut data.g,
    };
    for i in (1..model.njoints()).rev() {
        let j = &model.joints[i];
        let fi = data.f[i];
        for k in 0..j.nv() {
            tau[j.idx_v + k] = j.kind.subspace_col(k).dot(&fi);
        }
        if j.parent > 0 {
            let fp = data.li_m_i[i].act_force(&fi);
            data.f[j.parent] += fp;
        }
    }
}
