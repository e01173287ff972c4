//! The LIPM-level COM estimator of DESIGN §13 (the paper's reference \[19\]): per
//! horizontal axis a Kalman filter on the state [c, ċ, p, d] of the linear
//! inverted pendulum with an offset,
//!
//! c̈ = ω² (c − p) + d,
//!
//! p and d random walks. It fuses the COM and COM velocity the rigid-body model
//! gives from the estimated base and the encoders with the COP the foot wrenches
//! give, and returns the COM, its velocity, the COP and the offset d: what the
//! LIPM does not explain (a push, the upper body's angular momentum, a model
//! error), the acceleration DESIGN §11 hands the MPC. The foot sensors alone cannot
//! see a push (it is not a contact force); the filter sees it in the COM velocity
//! departing from the pendulum's. Fixed-size, allocation-free.

use nalgebra::{Matrix3, Matrix3x4, Matrix4, Vector3, Vector4};

/// Noise levels of the [`ComFilter`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComFilterNoise {
    /// The measured COM's error, m.
    pub com: f64,
    /// The measured COM velocity's error, m/s.
    pub com_velocity: f64,
    /// The measured COP's error, m.
    pub cop: f64,
    /// How fast the COP may wander, m/√s (it follows the commanded rate, up to
    /// 2 m/s).
    pub cop_walk: f64,
    /// How fast the offset may change, m/s²/√s (a push starts within a tick).
    pub offset_walk: f64,
    /// The pendulum's own acceleration error, m/s²/√s.
    pub acceleration: f64,
}

impl Default for ComFilterNoise {
    fn default() -> Self {
        Self {
            com: 0.003,
            com_velocity: 0.02,
            cop: 0.003,
            cop_walk: 0.1,
            offset_walk: 20.0,
            acceleration: 0.2,
        }
    }
}

/// One axis: state [c, ċ, p, d] and its covariance.
#[derive(Debug, Clone, Copy)]
struct Axis {
    x: Vector4<f64>,
    p: Matrix4<f64>,
}

/// The filter on both horizontal axes; see the module docs.
#[derive(Debug, Clone)]
pub struct ComFilter {
    axes: [Axis; 2],
    noise: ComFilterNoise,
    started: bool,
}

/// What the [`ComFilter`] gives per tick, world x and y.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComEstimate {
    pub com: [f64; 2],
    pub com_velocity: [f64; 2],
    pub cop: [f64; 2],
    /// The offset d, m/s².
    pub offset: [f64; 2],
}

impl ComFilter {
    pub fn new(noise: ComFilterNoise) -> Self {
        Self {
            axes: [Axis {
                x: Vector4::zeros(),
                p: Matrix4::identity(),
            }; 2],
            noise,
            started: false,
        }
    }

    /// Starts over at the next update.
    pub fn reset(&mut self) {
        self.started = false;
    }

    /// One tick of `dt` (0 at the first) with ω² = g / z_c: the measured COM `com`
    /// and velocity `com_velocity`, and the measured COP `cop` (`None` without
    /// foot sensors, or in the air: the COP is then only predicted).
    pub fn update(
        &mut self,
        dt: f64,
        omega2: f64,
        com: &Vector3<f64>,
        com_velocity: &Vector3<f64>,
        cop: Option<&Vector3<f64>>,
    ) -> ComEstimate {
        let n = self.noise;
        for (i, axis) in self.axes.iter_mut().enumerate() {
            if !self.started {
                let p = cop.map_or(com[i], |c| c[i]);
                axis.x = Vector4::new(com[i], com_velocity[i], p, 0.0);
                axis.p =
                    Matrix4::from_diagonal(&Vector4::new(n.com.powi(2), n.com_velocity.powi(2), n.cop.powi(2), 1.0));
                continue;
            }
            axis.predict(dt, omega2, &n);
            axis.correct(com[i], com_velocity[i], cop.map(|c| c[i]), &n);
        }
        self.started = true;
        let [a, b] = &self.axes;
        ComEstimate {
            com: [a.x[0], b.x[0]],
            com_velocity: [a.x[1], b.x[1]],
            cop: [a.x[2], b.x[2]],
            offset: [a.x[3], b.x[3]],
        }
    }
}

impl Axis {
    fn predict(&mut self, dt: f64, omega2: f64, n: &ComFilterNoise) {
        let h = 0.5 * dt * dt;
        #[rustfmt::skip]
        let f = Matrix4::new(
            1.0 + omega2 * h, dt,  -omega2 * h, h,
            omega2 * dt,      1.0, -omega2 * dt, dt,
            0.0,              0.0, 1.0,          0.0,
            0.0,              0.0, 0.0,          1.0,
        );
        self.x = f * self.x;
        let qa = n.acceleration.powi(2) * dt;
        let mut q = Matrix4::zeros();
        q[(0, 0)] = 0.25 * dt * dt * qa;
        q[(0, 1)] = 0.5 * dt * qa;
        q[(1, 0)] = 0.5 * dt * qa;
        q[(1, 1)] = qa;
        q[(2, 2)] = n.cop_walk.powi(2) * dt;
        q[(3, 3)] = n.offset_walk.powi(2) * dt;
        self.p = f * self.p * f.transpose() + q;
    }

    /// Corrects with the COM and its velocity, and the COP when measured (an
    /// unmeasured COP's row is left out: a zero row of H).
    fn correct(&mut self, com: f64, com_velocity: f64, cop: Option<f64>, n: &ComFilterNoise) {
        let mut h = Matrix3x4::zeros();
        h[(0, 0)] = 1.0;
        h[(1, 1)] = 1.0;
        let mut y = Vector3::new(com - self.x[0], com_velocity - self.x[1], 0.0);
        if let Some(p) = cop {
            h[(2, 2)] = 1.0;
            y[2] = p - self.x[2];
        }
        let r = Matrix3::from_diagonal(&Vector3::new(n.com.powi(2), n.com_velocity.powi(2), n.cop.powi(2)));
        let ph = self.p * h.transpose();
        let Some(s_inv) = (h * ph + r).try_inverse() else {
            return;
        };
        let k = ph * s_inv;
        self.x += k * y;
        let i_kh = Matrix4::identity() - k * h;
        self.p = i_kh * self.p * i_kh.transpose() + k * r * k.transpose();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pendulum pushed by a 2 m/s² offset from t = 0.5 s, its COP held, its COM
    /// and velocity measured with the filter's noise: 50 ms on, the offset (its
    /// mean over the next 50 ms) is found to 10 %, and the filtered velocity is
    /// closer to the truth than the measurement.
    #[test]
    fn a_push_shows_up_as_the_offset() {
        let noise = ComFilterNoise::default();
        let (dt, omega2) = (1e-3, 9.81 / 0.6);
        let mut filter = ComFilter::new(noise);
        let (mut c, mut v, p) = (0.0f64, 0.0f64, 0.0);
        let mut seed = 5u64;
        let mut gaussian = move || {
            // Irwin–Hall: the sum of 12 uniforms less 6.
            (0..12)
                .map(|_| {
                    seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                    (seed >> 11) as f64 / (1u64 << 53) as f64
                })
                .sum::<f64>()
                - 6.0
        };
        let (mut raw, mut filtered, mut count) = (0.0, 0.0, 0.0);
        let mut offset_after_push = 0.0;
        for k in 0..600 {
            let t = k as f64 * dt;
            let d = if t >= 0.5 { 2.0 } else { 0.0 };
            let a = omega2 * (c - p) + d;
            c += v * dt + 0.5 * a * dt * dt;
            v += a * dt;
            let measured_v = v + noise.com_velocity * gaussian();
            let measured = Vector3::new(c + noise.com * gaussian(), 0.0, 0.0);
            let e = filter.update(
                if k == 0 { 0.0 } else { dt },
                omega2,
                &measured,
                &Vector3::new(measured_v, 0.0, 0.0),
                Some(&Vector3::new(p + noise.cop * gaussian(), 0.0, 0.0)),
            );
            if k >= 100 {
                raw += (measured_v - v).powi(2);
                filtered += (e.com_velocity[0] - v).powi(2);
                count += 1.0;
            }
            if k >= 550 {
                offset_after_push += e.offset[0] / 50.0;
            }
        }
        assert!((offset_after_push - 2.0).abs() < 0.2, "offset {offset_after_push:.3}");
        let (raw, filtered) = ((raw / count).sqrt(), (filtered / count).sqrt());
        assert!(
            filtered < 0.7 * raw,
            "velocity error {filtered:.4} RMS, measured {raw:.4}"
        );
    }
}
