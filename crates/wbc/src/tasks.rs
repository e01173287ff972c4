//! Task kernels of the whole-body QP (DESIGN §7, paper eqs 22–25): the COM drift
//! `J̇_com v`, the PD laws that turn a reference into a desired acceleration (COM,
//! swing foot, posture), corner Jacobians of a sole and the SO(3) logarithm. Each
//! kernel writes into caller buffers and allocates nothing (DESIGN §9).

use nalgebra::{DMatrix, DVector, Quaternion, Rotation3, UnitQuaternion, Vector3};

use poise_rbd::spatial::{ang, join, lin, skew, Motion, Se3};
use poise_rbd::{Data, JointKind, Model};

/// COM drift acceleration `J̇_com v` (world), after
/// [`poise_rbd::compute_drift_kinematics`] (zero joint acceleration): the mass-weighted
/// classical acceleration of every body's COM, `a_c = a + α × c + ω × (v + ω × c)`
/// in the body frame, rotated to the world. `inertias[0]` is excluded as in
/// [`poise_rbd::center_of_mass`].
pub fn com_drift(model: &Model, data: &Data) -> Vector3<f64> {
    let mut acc = Vector3::zeros();
    let mut mass = 0.0;
    for i in 1..model.njoints() {
        let b = &model.inertias[i];
        if b.mass == 0.0 {
            continue;
        }
        let (v, w) = (lin(&data.v[i]), ang(&data.v[i]));
        let (a, al) = (lin(&data.a[i]), ang(&data.a[i]));
        let c = b.lever;
        let vc = v + w.cross(&c);
        let ac = a + al.cross(&c) + w.cross(&vc);
        acc += data.o_m_i[i].rotation * ac * b.mass;
        mass += b.mass;
    }
    if mass > 0.0 {
        acc / mass
    } else {
        acc
    }
}

/// SO(3) logarithm as a rotation vector (angle × axis), allocation-free.
pub fn log3(r: &nalgebra::Matrix3<f64>) -> Vector3<f64> {
    Rotation3::from_matrix_unchecked(*r).scaled_axis()
}

/// Placement error of `current` toward `target` in LOCAL_WORLD_ALIGNED axes:
/// `[p* − p; log3(R* Rᵀ)]` (the world-axes rotation that takes R to R*).
pub fn placement_error(target: &Se3, current: &Se3) -> Motion {
    let dp = target.translation - current.translation;
    let dr = log3(&(target.rotation * current.rotation.transpose()));
    join(&dp, &dr)
}

/// Desired acceleration of a PD tracking law, `a* + kp e + kd (v* − v)`.
pub fn pd(acc_ref: &Motion, err: &Motion, vel_err: &Motion, kp: f64, kd: f64) -> Motion {
    acc_ref + err * kp + vel_err * kd
}

/// Linear rows (3 × nv) of the LOCAL_WORLD_ALIGNED Jacobian of a point rigidly
/// attached to a frame, from that frame's LWA Jacobian `j_frame` (6 × nv) and the
/// point's offset `r` from the frame origin (world axes): `J_p = J_v − [r]× J_ω`.
pub fn point_jacobian(j_frame: &DMatrix<f64>, r: &Vector3<f64>, out: &mut DMatrix<f64>) {
    let s = skew(r);
    for c in 0..j_frame.ncols() {
        let jv = Vector3::new(j_frame[(0, c)], j_frame[(1, c)], j_frame[(2, c)]);
        let jw = Vector3::new(j_frame[(3, c)], j_frame[(4, c)], j_frame[(5, c)]);
        let col = jv - s * jw;
        for k in 0..3 {
            out[(k, c)] = col[k];
        }
    }
}

/// Posture PD: `out[idx_v] = kp (q* − q) − kd v` for every joint with nq = nv = 1,
/// and on a free-flyer's angular dofs the orientation PD `kp log(Rᵀ R*) − kd ω`
/// (both in the base frame, where v keeps the base's angular velocity), R and R*
/// from the quaternions of q and q*. Other dofs (the base's translation, continuous
/// joints) are left untouched.
pub fn posture_acceleration(
    model: &Model,
    q_ref: &DVector<f64>,
    q: &DVector<f64>,
    v: &DVector<f64>,
    kp: f64,
    kd: f64,
    out: &mut DVector<f64>,
) {
    for j in model.joints.iter().skip(1) {
        if j.nq() == 1 && j.nv() == 1 {
            out[j.idx_v] = kp * (q_ref[j.idx_q] - q[j.idx_q]) - kd * v[j.idx_v];
        } else if j.kind == JointKind::FreeFlyer {
            let rotation = |x: &DVector<f64>| {
                let i = j.idx_q + 3;
                UnitQuaternion::from_quaternion(Quaternion::new(x[i + 3], x[i], x[i + 1], x[i + 2]))
            };
            let error = (rotation(q).inverse() * rotation(q_ref)).scaled_axis();
            for a in 0..3 {
                let i = j.idx_v + 3 + a;
                out[i] = kp * error[a] - kd * v[i];
            }
        }
    }
}
