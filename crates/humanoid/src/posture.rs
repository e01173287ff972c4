//! Joint-space PD around a reference posture: the simplest controller that holds a
//! robot's joints, sized from its URDF and mass matrix.

use nalgebra::DVector;
use poise_rbd::{Data, JointKind, Model};

/// Joint-space PD around a reference posture, `τ = Kp (q_ref − q) − Kd v` on the
/// one-dof joints: the "PD posture" a plant is dropped with (DESIGN §10 tests,
/// `poise sim`) and the simplest controller that holds a robot up. Allocation-free
/// [`PdPosture::torque`].
#[derive(Debug, Clone)]
pub struct PdPosture {
    /// Reference configuration (nq).
    pub q_ref: DVector<f64>,
    /// Gains per actuated dof.
    pub kp: DVector<f64>,
    pub kd: DVector<f64>,
    joints: Vec<(usize, usize)>,
    v0: usize,
}

impl PdPosture {
    /// Gains per joint: `Kp = min(10 τ_max, m_i ω²)` (full torque at 0.1 rad error;
    /// the ankles then out-stiffen the m g h of the whole robot toppling over them) with ω = 400 rad/s and
    /// and `Kd = 2 √(Kp m_i)`, critical on the joint's effective inertia m_i
    /// ([`poise_rbd::effective_joint_inertia`] at `q_ref`, the smallest the joint
    /// can see). The cap keeps the explicit PD stable at 0.5 ms on light links
    /// (ω dt = 0.2, Kd dt / m_i ≤ 0.4) whatever the URDF's effort limits (Solo12's
    /// say 1000 N m).
    pub fn new(model: &Model, q_ref: DVector<f64>) -> PdPosture {
        let mut data = Data::new(model);
        let m = poise_rbd::effective_joint_inertia(model, &mut data, &q_ref)
            .unwrap_or_else(|_| DVector::from_element(model.nv, 1.0));
        let v0 = if model.joints.get(1).is_some_and(|j| j.kind == JointKind::FreeFlyer) {
            6
        } else {
            0
        };
        let na = model.nv - v0;
        let (mut kp, mut kd) = (DVector::zeros(na), DVector::zeros(na));
        let mut joints = Vec::new();
        for j in &model.joints {
            if j.nq() == 1 && j.nv() == 1 {
                let k = j.idx_v - v0;
                let mii = m[j.idx_v].max(1e-9);
                kp[k] = (10.0 * model.effort_limit[j.idx_v]).min(mii * 400.0 * 400.0);
                kd[k] = 2.0 * (kp[k] * mii).sqrt();
                joints.push((j.idx_q, j.idx_v));
            }
        }
        PdPosture {
            q_ref,
            kp,
            kd,
            joints,
            v0,
        }
    }

    /// Torques for (q, v) into `tau` (one per actuated dof; other entries zeroed).
    pub fn torque(&self, q: &DVector<f64>, v: &DVector<f64>, tau: &mut [f64]) {
        tau.fill(0.0);
        for &(iq, iv) in &self.joints {
            let k = iv - self.v0;
            if k < tau.len() && iq < q.len() && iv < v.len() {
                tau[k] = self.kp[k] * (self.q_ref[iq] - q[iq]) - self.kd[k] * v[iv];
            }
        }
    }
}
