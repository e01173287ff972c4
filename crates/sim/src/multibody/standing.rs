//! A vendored robot standing on the plant's terrain ([`poise_rbd::Robot`] holds the
//! robots themselves), and the joint-space PD posture the plant is dropped with.

use nalgebra::DVector;
use poise_rbd::{Data, JointKind, Model, Robot};

/// The standing posture of `robot` on `plant`'s terrain (the plane under the origin): for
/// G1 the ankles take the slope's pitch and roll so the soles lie on it, and on
/// a side slope the uphill (left) leg bends so that its sole sits higher by the
/// feet's lateral distance times tan(roll), keeping the pelvis level (knee by k,
/// hip and ankle pitch by −k/2 each; k by bisection on the plant's kinematics).
/// Other robots keep [`Robot::standing`]. Leaves the plant reset at that
/// posture; place it with [`super::MultibodyPlant::reset_above_terrain`].
pub fn standing_on(robot: Robot, plant: &mut super::MultibodyPlant) -> Result<DVector<f64>, super::PlantError> {
    let model = plant.model().clone();
    let mut q = robot.standing(&model);
    if robot != Robot::G1 {
        return Ok(q);
    }
    let n = plant.terrain().planes()[0].normal();
    let (pitch, roll) = ((-n.x).atan2(n.z), (-n.y).atan2(n.z));
    let idx = |name: &str| model.joint_id(name).map(|j| model.joints[j].idx_q);
    for side in ["left", "right"] {
        for (joint, angle) in [("ankle_pitch", -pitch), ("ankle_roll", roll)] {
            if let Some(i) = idx(&format!("{side}_{joint}_joint")) {
                q[i] += angle;
            }
        }
    }
    let zero = DVector::zeros(model.nv);
    let (Some(hip), Some(knee), Some(ankle)) = (
        idx("left_hip_pitch_joint"),
        idx("left_knee_joint"),
        idx("left_ankle_pitch_joint"),
    ) else {
        return Ok(q);
    };
    if roll.abs() < 1e-12 || plant.feet().len() < 2 {
        plant.reset(&q, &zero)?;
        return Ok(q);
    }
    let (lf, rf) = (plant.feet()[0].frame, plant.feet()[1].frame);
    let base = q.clone();
    let mut rise = |k: f64, q: &mut DVector<f64>| -> Result<f64, super::PlantError> {
        q.copy_from(&base);
        q[knee] += k;
        q[hip] -= k / 2.0;
        q[ankle] -= k / 2.0;
        plant.reset(q, &zero)?;
        let (l, r) = (plant.data().o_m_f[lf].translation, plant.data().o_m_f[rf].translation);
        Ok(l.z - r.z - (l.y - r.y) * roll.tan())
    };
    let (mut lo, mut hi) = (0.0, 1.5);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if rise(mid, &mut q)? < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    rise(0.5 * (lo + hi), &mut q)?;
    Ok(q)
}

/// Joint-space PD around a reference posture, `τ = Kp (q_ref − q) − Kd v` on the
/// one-dof joints: the "PD posture" the plant is dropped with (DESIGN §10 tests,
/// `poise sim`). Allocation-free [`PdPosture::torque`].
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
    /// ([`super::plant::effective_joint_inertia`] at `q_ref`, the smallest the joint
    /// can see). The cap keeps the explicit PD stable at 0.5 ms on light links
    /// (ω dt = 0.2, Kd dt / m_i ≤ 0.4) whatever the URDF's effort limits (Solo12's
    /// say 1000 N m).
    pub fn new(model: &Model, q_ref: DVector<f64>) -> PdPosture {
        let mut data = Data::new(model);
        let m = super::plant::effective_joint_inertia(model, &mut data, &q_ref)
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
