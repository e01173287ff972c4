//! MuJoCo's floating-base layout and Pinocchio's (poise's), converted in place.
//!
//! | | MuJoCo free joint | Pinocchio free flyer |
//! |---|---|---|
//! | position | qpos[0..3], world | q[0..3], world |
//! | orientation | qpos[3..7] = (w, x, y, z) | q[3..7] = (x, y, z, w) |
//! | linear velocity | qvel[0..3], world frame | v[0..3], base frame |
//! | angular velocity | qvel[3..6], base frame | v[3..6], base frame |
//!
//! The joints follow unchanged (a model loaded from the same URDF by both keeps the
//! URDF's joint order; check it by name). Allocation-free.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// Why a layout conversion was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LayoutError {
    #[error("{what} has {got} entries; a floating base needs at least {min} and qpos/q one more than qvel/v")]
    Size { what: &'static str, got: usize, min: usize },
    #[error("the base quaternion has zero or non-finite norm")]
    Quaternion,
}

fn check(q: usize, v: usize, what: &'static str) -> Result<(), LayoutError> {
    if q < 7 || v < 6 || q != v + 1 {
        return Err(LayoutError::Size { what, got: q, min: 7 });
    }
    Ok(())
}

fn rotation(x: f64, y: f64, z: f64, w: f64) -> Result<UnitQuaternion<f64>, LayoutError> {
    let q = Quaternion::new(w, x, y, z);
    let n = q.norm();
    if !(n.is_finite() && n > 0.0) {
        return Err(LayoutError::Quaternion);
    }
    Ok(UnitQuaternion::new_unchecked(q / n))
}

/// MuJoCo (qpos, qvel) → Pinocchio (q, v); the quaternion is normalised.
pub fn from_mujoco(qpos: &[f64], qvel: &[f64], q: &mut [f64], v: &mut [f64]) -> Result<(), LayoutError> {
    check(qpos.len(), qvel.len(), "qpos")?;
    check(q.len(), v.len(), "q")?;
    if q.len() != qpos.len() {
        return Err(LayoutError::Size {
            what: "q",
            got: q.len(),
            min: qpos.len(),
        });
    }
    let r = rotation(qpos[4], qpos[5], qpos[6], qpos[3])?;
    q[..3].copy_from_slice(&qpos[..3]);
    let c = r.quaternion().coords; // (x, y, z, w)
    q[3..7].copy_from_slice(c.as_slice());
    q[7..].copy_from_slice(&qpos[7..]);
    let local = r.inverse_transform_vector(&Vector3::new(qvel[0], qvel[1], qvel[2]));
    v[..3].copy_from_slice(local.as_slice());
    v[3..].copy_from_slice(&qvel[3..]);
    Ok(())
}

/// Pinocchio (q, v) → MuJoCo (qpos, qvel); the quaternion is normalised.
pub fn to_mujoco(q: &[f64], v: &[f64], qpos: &mut [f64], qvel: &mut [f64]) -> Result<(), LayoutError> {
    check(q.len(), v.len(), "q")?;
    check(qpos.len(), qvel.len(), "qpos")?;
    if q.len() != qpos.len() {
        return Err(LayoutError::Size {
            what: "qpos",
            got: qpos.len(),
            min: q.len(),
        });
    }
    let r = rotation(q[3], q[4], q[5], q[6])?;
    qpos[..3].copy_from_slice(&q[..3]);
    let c = r.quaternion().coords;
    qpos[3] = c.w;
    qpos[4..7].copy_from_slice(&[c.x, c.y, c.z]);
    qpos[7..].copy_from_slice(&q[7..]);
    let world = r.transform_vector(&Vector3::new(v[0], v[1], v[2]));
    qvel[..3].copy_from_slice(world.as_slice());
    qvel[3..].copy_from_slice(&v[3..]);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_round_trip_is_the_identity_and_the_linear_velocity_turns_with_the_base() {
        // Base yawed 90° about z: MuJoCo's world +y velocity is the base's +x.
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let qpos = [1.0, 2.0, 0.7, h, 0.0, 0.0, h, 0.3];
        let qvel = [0.0, 1.5, 0.0, 0.1, 0.2, 0.3, -0.4];
        let (mut q, mut v) = ([0.0; 8], [0.0; 7]);
        from_mujoco(&qpos, &qvel, &mut q, &mut v).unwrap();
        assert_eq!(&q[..3], &qpos[..3]);
        assert_eq!([q[3], q[4], q[5], q[6]], [0.0, 0.0, h, h]);
        assert!((v[0] - 1.5).abs() < 1e-15 && v[1].abs() < 1e-15 && v[2] == 0.0);
        assert_eq!(&v[3..], &qvel[3..]);
        assert_eq!(q[7], 0.3);
        let (mut qpos2, mut qvel2) = ([0.0; 8], [0.0; 7]);
        to_mujoco(&q, &v, &mut qpos2, &mut qvel2).unwrap();
        for (a, b) in qpos.iter().zip(&qpos2).chain(qvel.iter().zip(&qvel2)) {
            assert!((a - b).abs() < 1e-15, "{a} vs {b}");
        }
    }

    #[test]
    fn bad_layouts_are_refused() {
        let (mut q, mut v) = ([0.0; 8], [0.0; 7]);
        assert!(matches!(
            from_mujoco(&[0.0; 6], &[0.0; 5], &mut q, &mut v),
            Err(LayoutError::Size { .. })
        ));
        assert!(matches!(
            from_mujoco(&[0.0; 8], &[0.0; 8], &mut q, &mut v),
            Err(LayoutError::Size { .. })
        ));
        assert_eq!(
            from_mujoco(&[0.0; 8], &[0.0; 7], &mut q, &mut v),
            Err(LayoutError::Quaternion)
        );
    }
}
