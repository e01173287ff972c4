//! Swing-foot trajectories (DESIGN §11): smooth, with a configurable apex height,
//! landing at the planned time and place.
//!
//! The horizontal path is a straight line from lift-off to touch-down timed by the
//! quintic s(τ) = 10τ³ − 15τ⁴ + 6τ⁵, whose velocity and acceleration vanish at both
//! ends, so the foot leaves and meets the ground with zero velocity and acceleration
//! (the WBC's swing task then needs no impulsive acceleration at a contact switch).
//! The height adds `apex` · 64 s³(1 − s)³ to the straight line between the two
//! heights: a bell that peaks at exactly `apex` mid-swing and whose first two
//! derivatives in s vanish at the ends too.

use nalgebra::Vector3;

/// Position, velocity and acceleration of the swing foot at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingSample {
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
    pub acceleration: Vector3<f64>,
}

/// One swing from `liftoff` (at `t0`) to `touchdown` (at `t0 + duration`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingTrajectory {
    pub liftoff: Vector3<f64>,
    pub touchdown: Vector3<f64>,
    pub t0: f64,
    pub duration: f64,
    /// Height of the bell above the straight line between the two heights, m.
    pub apex: f64,
}

impl SwingTrajectory {
    /// The sample at time `t`, clamped to the swing's interval (before it the foot is
    /// at rest at lift-off, after it at rest at touch-down).
    pub fn sample(&self, t: f64) -> SwingSample {
        let d = self.duration.max(f64::MIN_POSITIVE);
        let tau = ((t - self.t0) / d).clamp(0.0, 1.0);
        let moving = (0.0..1.0).contains(&tau) && tau > 0.0;
        // s(τ) and its τ-derivatives.
        let (s, ds, dds) = (
            tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau),
            30.0 * tau * tau * (1.0 - tau) * (1.0 - tau),
            60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau),
        );
        // b(s) = 64 s³ (1 − s)³ and its s-derivatives.
        let (b, db, ddb) = (
            64.0 * s.powi(3) * (1.0 - s).powi(3),
            192.0 * s * s * (1.0 - s) * (1.0 - s) * (1.0 - 2.0 * s),
            384.0 * s * (1.0 - s) * (1.0 - 5.0 * s + 5.0 * s * s),
        );
        let delta = self.touchdown - self.liftoff;
        let mut position = self.liftoff + delta * s;
        position.z += self.apex * b;
        if !moving {
            let zero = Vector3::zeros();
            return SwingSample {
                position,
                velocity: zero,
                acceleration: zero,
            };
        }
        // Chain rule: d/dt = (1/d) d/dτ, and for b(s(τ)): b' s', b'' s'² + b' s''.
        let (sd, sdd) = (ds / d, dds / (d * d));
        let mut velocity = delta * sd;
        velocity.z += self.apex * db * sd;
        let mut acceleration = delta * sdd;
        acceleration.z += self.apex * (ddb * sd * sd + db * sdd);
        SwingSample {
            position,
            velocity,
            acceleration,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn swing() -> SwingTrajectory {
        SwingTrajectory {
            liftoff: Vector3::new(0.0, 0.1, 0.0),
            touchdown: Vector3::new(0.4, 0.12, 0.03),
            t0: 1.0,
            duration: 0.6,
            apex: 0.05,
        }
    }

    #[test]
    fn lands_at_the_planned_place_and_time_at_rest() {
        let w = swing();
        let start = w.sample(1.0);
        let end = w.sample(1.6);
        assert!((start.position - w.liftoff).norm() < 1e-15);
        assert!((end.position - w.touchdown).norm() < 1e-15);
        for s in [start, end, w.sample(0.5), w.sample(2.0)] {
            assert!(s.velocity.norm() < 1e-12 && s.acceleration.norm() < 1e-12);
        }
        // Just inside the interval the velocity and acceleration are still ~0 (C²).
        let near = w.sample(1.0 + 1e-6);
        assert!(near.velocity.norm() < 1e-9 && near.acceleration.norm() < 1e-3);
    }

    #[test]
    fn apex_is_reached_mid_swing() {
        let w = swing();
        let mid = w.sample(1.3);
        let line = 0.5 * (w.liftoff.z + w.touchdown.z);
        assert!((mid.position.z - line - w.apex).abs() < 1e-15);
        assert!((mid.position.x - 0.2).abs() < 1e-15);
    }

    #[test]
    fn velocity_and_acceleration_are_the_derivatives_of_position() {
        let w = swing();
        let h = 1e-5;
        for k in 1..60 {
            let t = 1.0 + 0.01 * k as f64;
            let (a, b, c) = (w.sample(t - h), w.sample(t), w.sample(t + h));
            let v = (c.position - a.position) / (2.0 * h);
            let acc = (c.position - 2.0 * b.position + a.position) / (h * h);
            assert!((v - b.velocity).norm() < 1e-7, "velocity at {t}");
            assert!((acc - b.acceleration).norm() < 1e-3, "acceleration at {t}");
        }
    }
}
