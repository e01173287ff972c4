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
//!
//! **Re-targeting mid-swing** ([`SwingTrajectory::retarget`], DESIGN §14): when the
//! MPC moves the footstep, the horizontal motion is re-planned from the foot's
//! current position, velocity and acceleration to rest at the new place at the same
//! instant the nominal motion ends (τ = 1 − h), by the quintic that matches those six
//! conditions; the vertical motion and the touch-down time are unchanged. So the
//! reference stays C² through a re-target, and a re-target is refused when less
//! than a minimum of horizontal motion time remains (the last-moment swerve the leg
//! cannot follow).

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
    /// The horizontal motion since the last re-target (`None`: the nominal motion
    /// from `liftoff` to `touchdown`).
    pub replanned: Option<HorizontalReplan>,
}

/// A horizontal motion re-planned mid-swing: x(t) = Σ cᵢ sⁱ per axis with
/// s = (t − t_start) / (t_end − t_start), at rest at s = 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HorizontalReplan {
    pub t_start: f64,
    pub t_end: f64,
    /// c₀ … c₅ of x and of y.
    pub coefficients: [[f64; 6]; 2],
}

impl HorizontalReplan {
    /// The quintic from position p0, velocity v0 and acceleration a0 at `t_start` to
    /// rest at p1 at `t_end`.
    fn new(t_start: f64, t_end: f64, p0: [f64; 2], v0: [f64; 2], a0: [f64; 2], p1: [f64; 2]) -> Self {
        let d = t_end - t_start;
        let coefficients = [0, 1].map(|i| {
            let (c0, c1, c2) = (p0[i], v0[i] * d, 0.5 * a0[i] * d * d);
            let h = p1[i] - p0[i];
            [
                c0,
                c1,
                c2,
                10.0 * h - 6.0 * c1 - 3.0 * c2,
                -15.0 * h + 8.0 * c1 + 3.0 * c2,
                6.0 * h - 3.0 * c1 - c2,
            ]
        });
        Self {
            t_start,
            t_end,
            coefficients,
        }
    }

    /// Position, velocity and acceleration of x and y at `t` (clamped to the interval).
    fn sample(&self, t: f64) -> [(f64, f64, f64); 2] {
        let d = self.t_end - self.t_start;
        let s = ((t - self.t_start) / d).clamp(0.0, 1.0);
        self.coefficients.map(|c| {
            let x = c[0] + s * (c[1] + s * (c[2] + s * (c[3] + s * (c[4] + s * c[5]))));
            let dx = c[1] + s * (2.0 * c[2] + s * (3.0 * c[3] + s * (4.0 * c[4] + s * 5.0 * c[5])));
            let ddx = 2.0 * c[2] + s * (6.0 * c[3] + s * (12.0 * c[4] + s * 20.0 * c[5]));
            (x, dx / d, ddx / (d * d))
        })
    }
}

/// Why [`SwingTrajectory::retarget`] kept the old touch-down place.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RetargetRefused {
    /// Less than the minimum horizontal motion time is left.
    TooLate,
    /// A non-finite place.
    NonFinite,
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
        let mut position = self.liftoff + along(h, l, b);
        if !moving {
            let zero = Vector3::zeros();
            return SwingSample {
                position,
                velocity: zero,
                acceleration: zero,
            };
        }
        // d/dt = (1/d) d/dτ.
        let mut velocity = along(dh, dl, db) / d;
        let mut acceleration = along(ddh, ddl, ddb) / (d * d);
        if let Some(r) = &self.replanned {
            if t >= r.t_start {
                for (i, (x, dx, ddx)) in r.sample(t).into_iter().enumerate() {
                    (position[i], velocity[i], acceleration[i]) = (x, dx, ddx);
                }
            }
        }
        SwingSample {
            position,
            velocity,
            acceleration,
        }
    }

    /// When the horizontal motion ends (τ = 1 − h), s.
    pub fn horizontal_end(&self) -> f64 {
        self.t0 + (1.0 - self.hold.clamp(0.0, 0.49)) * self.duration
    }

    /// Moves the touch-down place to `target` (x, y) at time `t` (module docs): before
    /// the foot moves horizontally the nominal motion simply aims there; once it
    /// moves, the horizontal motion is re-planned from the sample at `t`, provided at
    /// least `min_remaining` seconds of it are left. The touch-down height and time
    /// are unchanged. A target within 1 µm of the current one changes nothing.
    pub fn retarget(&mut self, t: f64, target: [f64; 2], min_remaining: f64) -> Result<(), RetargetRefused> {
        if !(target[0].is_finite() && target[1].is_finite() && t.is_finite()) {
            return Err(RetargetRefused::NonFinite);
        }
        if (target[0] - self.touchdown.x).abs() < 1e-6 && (target[1] - self.touchdown.y).abs() < 1e-6 {
            return Ok(());
        }
        let hold = self.hold.clamp(0.0, 0.49);
        let t_end = self.horizontal_end();
        if t <= self.t0 + hold * self.duration && self.replanned.is_none() {
            // Not moving horizontally yet: the nominal motion starts from lift-off.
            (self.touchdown.x, self.touchdown.y) = (target[0], target[1]);
            return Ok(());
        }
        if t_end - t < min_remaining.max(1e-3) {
            return Err(RetargetRefused::TooLate);
        }
        let now = self.sample(t);
        self.replanned = Some(HorizontalReplan::new(
            t,
            t_end,
            [now.position.x, now.position.y],
            [now.velocity.x, now.velocity.y],
            [now.acceleration.x, now.acceleration.y],
            target,
        ));
        (self.touchdown.x, self.touchdown.y) = (target[0], target[1]);
        Ok(())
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
            replanned: None,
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
    fn a_retarget_mid_swing_is_continuous_and_lands_at_the_new_place_on_time() {
        let mut w = swing();
        let before = w.sample(1.25);
        w.retarget(1.25, [0.5, 0.2], 0.1).unwrap();
        let after = w.sample(1.25);
        assert!((after.position - before.position).norm() < 1e-12);
        assert!((after.velocity - before.velocity).norm() < 1e-9);
        assert!((after.acceleration - before.acceleration).norm() < 1e-6);
        // At rest at the new place when the horizontal motion ends, and still there
        // (at the unchanged height) at touch-down.
        let end = w.sample(w.horizontal_end());
        assert!((end.position.xy() - nalgebra::Vector2::new(0.5, 0.2)).norm() < 1e-12);
        assert!(end.velocity.xy().norm() < 1e-9 && end.acceleration.xy().norm() < 1e-6);
        let land = w.sample(1.6);
        assert!((land.position - Vector3::new(0.5, 0.2, 0.03)).norm() < 1e-12);
        // The re-planned motion is C² too (finite differences of the sample).
        let h = 1e-5;
        for k in 1..30 {
            let t = 1.26 + 0.007 * k as f64;
            let (a, b, c) = (w.sample(t - h), w.sample(t), w.sample(t + h));
            assert!(
                ((c.position - a.position) / (2.0 * h) - b.velocity).norm() < 1e-6,
                "velocity at {t}"
            );
            let acc = (c.position - 2.0 * b.position + a.position) / (h * h);
            assert!((acc - b.acceleration).norm() < 1e-2, "acceleration at {t}");
        }
    }

    #[test]
    fn a_retarget_too_close_to_touchdown_is_refused_and_one_before_the_motion_just_aims() {
        let mut w = swing();
        // Horizontal motion ends at 1.48 s: 0.05 s left at 1.43 s.
        assert_eq!(w.retarget(1.43, [0.5, 0.2], 0.1), Err(RetargetRefused::TooLate));
        assert_eq!(w.touchdown.x, 0.4);
        assert_eq!(w.retarget(1.3, [f64::NAN, 0.2], 0.1), Err(RetargetRefused::NonFinite));
        // Before the foot moves horizontally (τ < 0.2): the nominal motion re-aims.
        let mut w = swing();
        w.retarget(1.05, [0.3, 0.1], 0.1).unwrap();
        assert!(w.replanned.is_none());
        assert!((w.sample(1.3).position.x - 0.15).abs() < 1e-15);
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
