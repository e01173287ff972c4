//! Centre of mass and its Jacobian (Pinocchio `centerOfMass`,
//! `jacobianCenterOfMass`): the COM task and the MPC's COM measurement (DESIGN §7,
//! §11). Subtree masses and COMs accumulate toward the root; column k of the COM
//! Jacobian is the velocity, due to joint k, of the COM of the subtree it moves,
//! weighted by that subtree's mass fraction. `inertias[0]` (links welded to the
//! world) is excluded, as in Pinocchio. Allocation-free.

use nalgebra::{DMatrix, DVector, Vector3};

use crate::error::{check_configuration, DynamicsError};
use crate::spatial::{ang, lin};
use crate::{Data, Model};

/// COM (world) for q; writes `data.com`.
pub fn center_of_mass<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &DVector<f64>,
) -> Result<&'d Vector3<f64>, DynamicsError> {
    subtrees_at(model, data, q)?;
    Ok(&data.com)
}

/// Checks q, then the joint placements and the subtree masses and COMs for it
/// (`data.com` included).
fn subtrees_at(model: &Model, data: &mut Data, q: &DVector<f64>) -> Result<(), DynamicsError> {
    check_configuration(model, q)?;
    crate::kinematics::placements(model, data, q);
    subtrees(model, data);
    Ok(())
}

/// COM position and velocity (world) from the placements and joint velocities of the
/// last velocity pass ([`crate::compute_drift_kinematics`],
/// [`crate::forward_kinematics_acc`], or a dynamics algorithm that runs one): the
/// mass-weighted sum over the bodies, each body's COM velocity being its spatial
/// velocity at its lever, rotated into the world. Body 0 (welded to the world) is
/// left out. Allocation-free.
pub fn center_of_mass_and_velocity(model: &Model, data: &Data) -> (Vector3<f64>, Vector3<f64>) {
    let (mut c, mut cv, mut mass) = (Vector3::zeros(), Vector3::zeros(), 0.0);
    for i in 1..model.njoints() {
        let b = &model.inertias[i];
        let m = &data.o_m_i[i];
        let vl = data.v[i];
        c += m.act_point(&b.lever) * b.mass;
        cv += m.rotation * (lin(&vl) + ang(&vl).cross(&b.lever)) * b.mass;
        mass += b.mass;
    }
    if mass > 0.0 {
        (c / mass, cv / mass)
    } else {
        (c, cv)
    }
}

fn subtrees(model: &Model, data: &mut Data) {
    for i in 0..model.njoints() {
        data.subtree_mass[i] = 0.0;
        data.subtree_com[i] = Vector3::zeros();
    }
    for i in (1..model.njoints()).rev() {
        let b = &model.inertias[i];
        data.subtree_mass[i] += b.mass;
        data.subtree_com[i] += data.o_m_i[i].act_point(&b.lever) * b.mass;
        let p = model.joints[i].parent;
        let (m, c) = (data.subtree_mass[i], data.subtree_com[i]);
        data.subtree_mass[p] += m;
        data.subtree_com[p] += c;
    }
    for i in 0..model.njoints() {
        let m = data.subtree_mass[i];
        if m > 0.0 {
            data.subtree_com[i] /= m;
        }
    }
    data.com = data.subtree_com[0];
}

/// COM Jacobian (3 × nv) for q; also updates `data.com` and the world joint
/// Jacobians. Writes and returns `data.jacobian_com`.
pub fn jacobian_center_of_mass<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &DVector<f64>,
) -> Result<&'d DMatrix<f64>, DynamicsError> {
    subtrees_at(model, data, q)?;
    crate::jacobian::fill_world_columns(model, data);
    let total = data.subtree_mass[0];
    let scale = if total > 0.0 { 1.0 / total } else { 0.0 };
    for i in 1..model.njoints() {
        let j = &model.joints[i];
        let (m, c) = (data.subtree_mass[i], data.subtree_com[i]);
        for k in 0..j.nv() {
            let col = j.idx_v + k;
            let w = nalgebra::Vector6::from_iterator(data.jacobian.column(col).iter().copied());
            let vel = lin(&w) + ang(&w).cross(&c);
            for r in 0..3 {
                data.jacobian_com[(r, col)] = vel[r] * m * scale;
            }
        }
    }
    Ok(&data.jacobian_com)
}

/// Centroidal momentum matrix Ag (Orin & Goswami; Pinocchio `computeCentroidalMap`):
/// `Ag v = [linear momentum; angular momentum about the COM]`, world axes. Composite
/// inertias of each subtree in world coordinates times the world joint columns,
/// shifted from the world origin to the COM. Also updates `data.com`. Writes and
/// returns `data.centroidal_map`.
pub fn centroidal_map<'d>(
    model: &Model,
    data: &'d mut Data,
    q: &DVector<f64>,
) -> Result<&'d DMatrix<f64>, DynamicsError> {
    subtrees_at(model, data, q)?;
    crate::jacobian::fill_world_columns(model, data);
    for i in 1..model.njoints() {
        data.ycrb[i] = model.inertias[i].transformed(&data.o_m_i[i]).matrix();
    }
    for i in (1..model.njoints()).rev() {
        let p = model.joints[i].parent;
        if p > 0 {
            let y = data.ycrb[i];
            data.ycrb[p] += y;
        }
    }
    let c = data.com;
    for i in 1..model.njoints() {
        let j = &model.joints[i];
        for k in 0..j.nv() {
            let col = j.idx_v + k;
            let w = nalgebra::Vector6::from_iterator(data.jacobian.column(col).iter().copied());
            let h = data.ycrb[i] * w;
            let (f, n) = (lin(&h), ang(&h));
            let n_g = n - c.cross(&f);
            for r in 0..3 {
                data.centroidal_map[(r, col)] = f[r];
                data.centroidal_map[(3 + r, col)] = n_g[r];
            }
        }
    }
    Ok(&data.centroidal_map)
}

/// Centroidal angular momentum: the angular momentum of every body about the whole
/// robot's COM, world axes, from the body velocities `data.v` and placements of a
/// preceding [`crate::compute_drift_kinematics`] (or any pass that fills them) and
/// `data.com`. Per body: `R (I_c ω) + m (c_i − c) × (R (v + ω × l))`, with `l` the
/// body's COM lever. The bottom rows of [`centroidal_map`] times v, without building
/// the map (the WBC's angular-momentum task needs only this vector per tick).
pub fn centroidal_angular_momentum(model: &Model, data: &Data) -> Vector3<f64> {
    let c = data.com;
    let mut k = Vector3::zeros();
    for i in 1..model.njoints() {
        let b = &model.inertias[i];
        if b.mass == 0.0 && b.inertia == nalgebra::Matrix3::zeros() {
            continue;
        }
        let (v, w) = (lin(&data.v[i]), ang(&data.v[i]));
        let rotation = data.o_m_i[i].rotation;
        let velocity = rotation * (v + w.cross(&b.lever));
        let ci = data.o_m_i[i].act_point(&b.lever);
        k += rotation * (b.inertia * w) + (ci - c).cross(&velocity) * b.mass;
    }
    k
}
