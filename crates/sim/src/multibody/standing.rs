//! A vendored robot standing on the plant's terrain ([`poise_rbd::Robot`] holds the
//! robots themselves).

use nalgebra::DVector;
use poise_rbd::Robot;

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
