//! Swing-foot trajectories (DESIGN §11): smooth, with a configurable apex height,
//! landing at the planned time and place.
//!
//! With τ the swing's phase in [0, 1] and q(u) = 10u³ − 15u⁴ + 6u⁵ (velocity and
//! acceleration vanish at both ends):
//! - the foot rises and falls on the bell `apex` · 64 τ³(1 − τ)³ over the line
//!   between the two heights, timed by q(τ); it peaks at exactly `apex` at τ = ½;
//! - it moves horizontally, on a straight line, only in the middle of the swing: by
//!   q(σ) with σ = (τ − h)/(1 − 2h) for the `hold` fraction h at each end.
//!
//! So the foot leaves and meets the ground vertically, at rest and with zero
//! acceleration (C², so the WBC's swing task needs no impulsive acceleration at a
//! contact switch). Timing the lift by q and the horizontal motion from τ = 0
//! instead drags the sole along the ground for the first quarter of the swing, as
//! the bell rises like τ⁹ there.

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
    /// Fraction of the swing at each end with no horizontal motion, in [0, ½).
    pub hold: f64,
}

/// q(u) = 10u³ − 15u⁴ + 6u⁵ and its first two derivatives.
fn quintic(u: f64) -> (f64, f64, f64) {
    (
        u * u * u * (10.0 - 15.0 * u + 6.0 * u * u),
        30.0 * u * u * (1.0 - u) * (1.0 - u),
        60.0 * u * (1.0 - u) * (1.0 - 2.0 * u),
    )
}

impl SwingTrajectory {
    /// The sample at time `t`, clamped to the swing's interval (before it the foot is
    /// at rest at lift-off, after it at rest at touch-down).
    pub fn sample(&self, t: f64) -> SwingSample {
        let d = self.duration.max(f64::MIN_POSITIVE);
        let tau = ((t - self.t0) / d).clamp(0.0, 1.0);
        let moving = tau > 0.0 && tau < 1.0;
        let hold = self.hold.clamp(0.0, 0.49);
        let stretch = 1.0 / (1.0 - 2.0 * hold);
        let sigma = ((tau - hold) * stretch).clamp(0.0, 1.0);
        let (h, dh, ddh) = quintic(sigma);
        let (h, dh, ddh) = (h, dh * stretch, ddh * stretch * stretch);
        let (l, dl, ddl) = quintic(tau);
        // b(τ) = 64 τ³ (1 − τ)³ and its derivatives.
        let (b, db, ddb) = (
            64.0 * tau.powi(3) * (1.0 - tau).powi(3),
            192.0 * tau * tau * (1.0 - tau) * (1.0 - tau) * (1.0 - 2.0 * tau),
            384.0 * tau * (1.0 - tau) * (1.0 - 5.0 * tau + 5.0 * tau * tau),
        );
        let delta = self.touchdown - self.liftoff;
        let along = |x: f64, z: f64, bell: f64| Vector3::new(delta.x * x, delta.y * x, delta.z * z + self.apex * bell);
        let position = self.liftoff + along(h, l, b);
        if !moving {
            let zero = Vector3::zeros();
            return SwingSample {
                position,
                velocity: zero,
                acceleration: zero,
            };
        }
        // d/dt = (1/d) d/dτ.
        SwingSample {
            position,
            velocity: along(dh, dl, db) / d,
            acceleration: along(ddh, ddl, ddb) / (d * d),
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
            hold: 0.2,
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
    fn the_foot_moves_horizontally_only_once_it_is_off_the_ground() {
        let w = swing();
        for k in 0..=120 {
            let t = 1.0 + 0.005 * k as f64;
            let p = w.sample(t).position;
            let tau = (t - 1.0) / 0.6;
            if !(0.2..=0.8).contains(&tau) {
                let end = if tau < 0.5 { w.liftoff } else { w.touchdown };
                assert!((p.xy() - end.xy()).norm() < 1e-12, "moved horizontally at τ = {tau}");
            } else {
                let line = w.liftoff.z + (w.touchdown.z - w.liftoff.z) * quintic(tau).0;
                assert!(p.z - line > 0.25 * w.apex, "τ = {tau}: {} above the line", p.z - line);
            }
        }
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
