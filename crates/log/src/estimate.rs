//! The `/estimate` channel (`poise.StateEstimate`) of a [`super::RobotLogger`]: the
//! state estimator's view of the robot beside the plant's truth and their
//! difference (DESIGN §13), so that Foxglove's plot panel shows the estimation
//! error of a run from sensors (`/estimate.error.com_velocity[1]`, ...). Written
//! only in records that carry an estimate.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde_json::{json, Value};

/// The floating base and the COM as one side (estimate or truth) sees them.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StateSummary {
    /// Base position, world, m.
    pub base_position: [f64; 3],
    /// Base orientation, base to world, quaternion (x, y, z, w).
    pub base_orientation: [f64; 4],
    /// Base linear velocity, world, m/s.
    pub base_velocity: [f64; 3],
    /// COM and its velocity, world.
    pub com: [f64; 3],
    pub com_velocity: [f64; 3],
}

/// One record's estimate and truth.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EstimateSample {
    pub estimated: StateSummary,
    pub truth: StateSummary,
    /// The feet the estimator has in stance (left, right).
    pub stance: [bool; 2],
    /// The unexplained COM acceleration the controller hands its MPC (x, y), m/s².
    pub offset: [f64; 2],
}

fn orientation(q: &[f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2]))
}

fn difference(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn summary(s: &StateSummary) -> Value {
    json!({
        "base_position": s.base_position,
        "base_orientation": s.base_orientation,
        "base_velocity": s.base_velocity,
        "com": s.com,
        "com_velocity": s.com_velocity,
    })
}

impl EstimateSample {
    /// The message at time `t`: both sides, and the error (estimate − truth; the
    /// tilt is the angle between the two base z axes, the heading the yaw between
    /// them).
    pub(crate) fn message(&self, t: f64) -> Value {
        let (e, r) = (&self.estimated, &self.truth);
        let (qe, qr) = (orientation(&e.base_orientation), orientation(&r.base_orientation));
        let z = Vector3::z();
        let tilt = (qe * z).angle(&(qr * z));
        let x = |q: &UnitQuaternion<f64>| {
            let x = q * Vector3::x();
            x.y.atan2(x.x)
        };
        let heading = (x(&qe) - x(&qr) + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        json!({
            "t": t,
            "estimated": summary(e),
            "truth": summary(r),
            "error": {
                "base_position": difference(&e.base_position, &r.base_position),
                "base_velocity": difference(&e.base_velocity, &r.base_velocity),
                "com": difference(&e.com, &r.com),
                "com_velocity": difference(&e.com_velocity, &r.com_velocity),
                "tilt_deg": tilt.to_degrees(),
                "heading_deg": heading.to_degrees(),
            },
            "stance": self.stance,
            "offset": self.offset,
        })
    }
}

pub(crate) fn schema() -> Value {
    let numbers = json!({ "type": "array", "items": { "type": ["number", "null"] } });
    let side = json!({ "type": "object", "properties": {
        "base_position": numbers, "base_orientation": numbers, "base_velocity": numbers,
        "com": numbers, "com_velocity": numbers,
    }});
    json!({ "type": "object", "properties": {
        "t": { "type": "number", "description": "time, s" },
        "estimated": side,
        "truth": side,
        "error": { "type": "object", "properties": {
            "base_position": numbers, "base_velocity": numbers, "com": numbers, "com_velocity": numbers,
            "tilt_deg": { "type": "number" }, "heading_deg": { "type": "number" },
        }},
        "stance": { "type": "array", "items": { "type": "boolean" } },
        "offset": numbers,
    }})
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_error_is_the_estimate_less_the_truth() {
        let truth = StateSummary {
            base_position: [1.0, 2.0, 0.7],
            base_orientation: [0.0, 0.0, 0.0, 1.0],
            base_velocity: [0.3, 0.0, 0.0],
            com: [1.0, 2.0, 0.6],
            com_velocity: [0.3, 0.1, 0.0],
        };
        let tilted = UnitQuaternion::from_euler_angles(0.0, 0.01, 0.02);
        let c = tilted.quaternion().coords;
        let estimated = StateSummary {
            base_position: [1.01, 2.0, 0.7],
            base_orientation: [c.x, c.y, c.z, c.w],
            com_velocity: [0.28, 0.1, 0.0],
            ..truth
        };
        let m = EstimateSample {
            estimated,
            truth,
            stance: [true, false],
            offset: [0.1, -0.2],
        }
        .message(1.5);
        let error = &m["error"];
        assert!((error["base_position"][0].as_f64().unwrap() - 0.01).abs() < 1e-12);
        assert!((error["com_velocity"][0].as_f64().unwrap() + 0.02).abs() < 1e-12);
        assert!((error["tilt_deg"].as_f64().unwrap() - 0.01f64.to_degrees()).abs() < 1e-6);
        assert!((error["heading_deg"].as_f64().unwrap() - 0.02f64.to_degrees()).abs() < 1e-6);
        assert_eq!(m["stance"], json!([true, false]));
    }
}
