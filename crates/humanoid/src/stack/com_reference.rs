//! The WBC's COM reference on one axis between two MPC commands (DESIGN §11): the
//! MPC's predicted motion from its measurement (x₀, ẋ₀ and the ẍ₀ its model starts
//! from) to the COM it predicts one period later, x₁. Under formulation D's
//! constant jerk that motion is the cubic through (x₀, ẋ₀, ẍ₀) and x₁; for the
//! other formulations it is the same cubic, a reference whose velocity starts at
//! the measured one. The straight line from x₀ to x₁ it replaces held the
//! reference velocity at the period's mean, so it jumped at every MPC tick by the
//! change of velocity over the period (about 1 cm/s in G1's single support); the
//! COM task's damping turned that into a 3 N·m kick of the stance ankle at 100 Hz,
//! which rocked the foot on its contact springs and corrupted the legs' odometry.

/// One axis's segment: x(s) = x₀ + ẋ₀ s + ẍ₀ s²/2 + c₃ s³ for s in [0, period].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct ComSegment {
    x0: f64,
    v0: f64,
    a0: f64,
    c3: f64,
    period: f64,
}

impl ComSegment {
    /// Standing still at `x`.
    pub(crate) fn at_rest(x: f64) -> Self {
        Self {
            x0: x,
            ..Self::default()
        }
    }

    /// The constant-jerk motion from (x0, v0, a0) that reaches `x1` after `period`.
    pub(crate) fn constant_jerk(x0: f64, v0: f64, a0: f64, x1: f64, period: f64) -> Self {
        let c3 = (x1 - x0 - v0 * period - 0.5 * a0 * period * period) / period.powi(3);
        Self { x0, v0, a0, c3, period }
    }

    /// Position and velocity `since` seconds after the measurement, held at the
    /// period's end past it (the next MPC command is late).
    pub(crate) fn sample(&self, since: f64) -> (f64, f64) {
        let s = since.clamp(0.0, self.period);
        let position = self.x0 + s * (self.v0 + s * (0.5 * self.a0 + s * self.c3));
        let velocity = self.v0 + s * (self.a0 + 3.0 * s * self.c3);
        (position, velocity)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The segment is the constant-jerk motion it was built from: it starts at the
    /// measurement and ends at the predicted COM.
    #[test]
    fn the_segment_is_the_constant_jerk_motion_through_its_ends() {
        let (x0, v0, a0, jerk, t): (f64, f64, f64, f64, f64) = (0.1, -0.3, 0.8, 12.0, 0.01);
        let x1 = x0 + v0 * t + a0 * t * t / 2.0 + jerk * t.powi(3) / 6.0;
        let v1 = v0 + a0 * t + jerk * t * t / 2.0;
        let segment = ComSegment::constant_jerk(x0, v0, a0, x1, t);
        assert_eq!(segment.sample(0.0), (x0, v0));
        let (x, v) = segment.sample(t);
        assert!((x - x1).abs() < 1e-15 && (v - v1).abs() < 1e-12, "{x} {v}");
        assert_eq!(segment.sample(2.0 * t), segment.sample(t));
        assert_eq!(ComSegment::at_rest(0.2).sample(0.005), (0.2, 0.0));
    }
}
