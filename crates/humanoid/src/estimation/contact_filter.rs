//! The floating base's position and velocity from the IMU's acceleration and the
//! stance legs' kinematics (DESIGN §13): the contact-aided Kalman filter of
//! Bloesch et al. (RSS 2012), linear once the attitude is known.
//!
//! State: base position p, base velocity v, each foot's contact point f₀, f₁
//! (world), and the accelerometer's bias b (IMU frame): 15 entries. Prediction: p
//! and v integrate the IMU's specific force less its bias, rotated into the
//! world, plus gravity; a stance foot stays where it is up to a
//! small slip noise, a swing foot may go anywhere (a large noise), so that the
//! next touch-down re-anchors it. Per stance foot, two measurements: the leg's
//! kinematics put the foot at `f − p = R r` (r the foot point from the base in the
//! base frame, from the encoders), and a still foot makes the base move at
//! `v = −R (ω × r + J q̇)` (the leg odometry). Fixed-size matrices: nothing
//! allocates.

use nalgebra::{SMatrix, SVector, Vector3};

use nalgebra::Matrix3;

const N: usize = 15;
type State = SVector<f64, N>;
type Cov = SMatrix<f64, N, N>;

/// What one stance foot tells the filter this tick (world axes).
#[derive(Debug, Clone, Copy)]
pub struct LegMeasurement {
    /// The foot point from the base, world axes: R r.
    pub offset: Vector3<f64>,
    /// The base velocity the still foot implies: −R (ω × r + J q̇).
    pub base_velocity: Vector3<f64>,
}

/// Noise densities of the filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactNoise {
    /// Accelerometer (after rotation), m/s²: the process noise on v.
    pub acceleration: f64,
    /// The accelerometer bias's random walk, m/s²/√s.
    pub acceleration_bias: f64,
    /// The accelerometer bias's uncertainty at a reset (its turn-on spread), m/s².
    pub initial_acceleration_bias: f64,
    /// A stance foot's slip, m/√s.
    pub foot_slip: f64,
    /// A swing foot's motion, m/√s (large: the foot is free).
    pub foot_swing: f64,
    /// The leg kinematics' position error, m.
    pub kinematics_position: f64,
    /// The leg odometry's velocity error for a foot flat on the ground, m/s.
    pub kinematics_velocity: f64,
    /// A foot that turns at ω (world) adds ω times this lever to its odometry's
    /// error, m: a foot rocking on an edge moves its sole centre.
    pub rocking_lever: f64,
    /// A foot's update is skipped when its normalised innovation squared (6
    /// dof) exceeds this: a foot that slides, rocks or chatters is not still.
    pub gate: f64,
}

/// The filter; see the module docs.
#[derive(Debug, Clone)]
pub struct ContactFilter {
    x: State,
    p: Cov,
    /// The normalised innovation squared of the last update of each foot (6 dof;
    /// None: the foot was not in stance).
    nis: [Option<f64>; 2],
}

impl Default for ContactFilter {
    fn default() -> Self {
        Self {
            x: State::zeros(),
            p: Cov::identity(),
            nis: [None; 2],
        }
    }
}

fn block3(x: &State, i: usize) -> Vector3<f64> {
    Vector3::new(x[3 * i], x[3 * i + 1], x[3 * i + 2])
}

impl ContactFilter {
    /// Starts at base position `position` and velocity `velocity`, the feet at
    /// `position + offset_k`, the accelerometer's bias unknown to `noise`'s
    /// initial spread.
    pub fn reset(
        &mut self,
        position: &Vector3<f64>,
        velocity: &Vector3<f64>,
        offsets: &[Vector3<f64>; 2],
        noise: &ContactNoise,
    ) {
        self.x = State::zeros();
        self.x.fixed_rows_mut::<3>(0).copy_from(position);
        self.x.fixed_rows_mut::<3>(3).copy_from(velocity);
        for (k, o) in offsets.iter().enumerate() {
            self.x.fixed_rows_mut::<3>(6 + 3 * k).copy_from(&(position + o));
        }
        self.p = Cov::zeros();
        for i in 0..N {
            self.p[(i, i)] = match i {
                3..=5 => 1e-4,
                12.. => noise.initial_acceleration_bias.powi(2),
                _ => 1e-8,
            };
        }
        self.nis = [None; 2];
    }

    pub fn position(&self) -> Vector3<f64> {
        block3(&self.x, 0)
    }

    pub fn velocity(&self) -> Vector3<f64> {
        block3(&self.x, 1)
    }

    pub fn foot(&self, k: usize) -> Vector3<f64> {
        block3(&self.x, 2 + k)
    }

    /// The accelerometer's bias, IMU frame, m/s².
    pub fn acceleration_bias(&self) -> Vector3<f64> {
        block3(&self.x, 4)
    }

    /// The covariance (p, v, f₀, f₁ blocks).
    pub fn covariance(&self) -> &Cov {
        &self.p
    }

    /// The normalised innovation squared of each foot's last update (6 dof).
    pub fn nis(&self) -> [Option<f64>; 2] {
        self.nis
    }

    /// Integrates over `dt` the IMU's specific force `specific_force` (IMU frame)
    /// less the bias, rotated into the world by `rotation`, plus `gravity`, with
    /// `stance` the feet on the ground.
    pub fn predict(
        &mut self,
        dt: f64,
        rotation: &Matrix3<f64>,
        specific_force: &Vector3<f64>,
        gravity: &Vector3<f64>,
        stance: [bool; 2],
        noise: &ContactNoise,
    ) {
        let acc = rotation * (specific_force - self.acceleration_bias()) + gravity;
        let (p, v) = (self.position(), self.velocity());
        let p_new = p + v * dt + acc * (0.5 * dt * dt);
        let v_new = v + acc * dt;
        self.x.fixed_rows_mut::<3>(0).copy_from(&p_new);
        self.x.fixed_rows_mut::<3>(3).copy_from(&v_new);
        // F = I + the blocks p ← v dt, p ← −½ R dt² b, v ← −R dt b.
        let mut f = Cov::identity();
        for i in 0..3 {
            f[(i, 3 + i)] = dt;
        }
        f.fixed_view_mut::<3, 3>(0, 12)
            .copy_from(&(rotation * (-0.5 * dt * dt)));
        f.fixed_view_mut::<3, 3>(3, 12).copy_from(&(rotation * -dt));
        self.p = f * self.p * f.transpose();
        let qa = noise.acceleration * noise.acceleration;
        for i in 0..3 {
            self.p[(i, i)] += 0.25 * dt.powi(4) * qa;
            self.p[(i, 3 + i)] += 0.5 * dt.powi(3) * qa;
            self.p[(3 + i, i)] += 0.5 * dt.powi(3) * qa;
            self.p[(3 + i, 3 + i)] += dt * dt * qa;
            self.p[(12 + i, 12 + i)] += noise.acceleration_bias.powi(2) * dt;
        }
        for (k, &on) in stance.iter().enumerate() {
            let density = if on { noise.foot_slip } else { noise.foot_swing };
            for i in 0..3 {
                self.p[(6 + 3 * k + i, 6 + 3 * k + i)] += density * density * dt;
            }
        }
    }

    /// Corrects with stance foot `k`'s leg measurement, its odometry trusted to
    /// `velocity_noise` (m/s), unless it fails the gate. Returns its normalised
    /// innovation squared (6 dof).
    pub fn correct(&mut self, k: usize, leg: &LegMeasurement, velocity_noise: f64, noise: &ContactNoise) -> f64 {
        // Rows 0-2: f_k − p = offset; rows 3-5: v = base_velocity.
        let mut h = SMatrix::<f64, 6, N>::zeros();
        for i in 0..3 {
            h[(i, i)] = -1.0;
            h[(i, 6 + 3 * k + i)] = 1.0;
            h[(3 + i, 3 + i)] = 1.0;
        }
        let mut z = SVector::<f64, 6>::zeros();
        z.fixed_rows_mut::<3>(0).copy_from(&leg.offset);
        z.fixed_rows_mut::<3>(3).copy_from(&leg.base_velocity);
        let mut r = SMatrix::<f64, 6, 6>::zeros();
        for i in 0..3 {
            r[(i, i)] = noise.kinematics_position.powi(2);
            r[(3 + i, 3 + i)] = velocity_noise.powi(2);
        }
        let y = z - h * self.x;
        let ph = self.p * h.transpose();
        let s = h * ph + r;
        let Some(chol) = s.cholesky() else {
            return f64::INFINITY;
        };
        let s_inv_y = chol.solve(&y);
        let nis = y.dot(&s_inv_y);
        self.nis[k] = Some(nis);
        if nis > noise.gate {
            return nis;
        }
        // K = P Hᵀ S⁻¹; Joseph form keeps P symmetric and positive.
        let k_gain = ph * chol.inverse();
        self.x += k_gain * y;
        let i_kh = Cov::identity() - k_gain * h;
        self.p = i_kh * self.p * i_kh.transpose() + k_gain * r * k_gain.transpose();
        nis
    }

    /// Marks foot `k` as not measured this tick.
    pub fn skip(&mut self, k: usize) {
        self.nis[k] = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NOISE: ContactNoise = ContactNoise {
        acceleration: 0.1,
        acceleration_bias: 1e-3,
        initial_acceleration_bias: 0.02,
        foot_slip: 1e-3,
        foot_swing: 10.0,
        kinematics_position: 1e-3,
        kinematics_velocity: 1e-2,
        rocking_lever: 0.0,
        gate: f64::INFINITY,
    };

    /// A base gliding at 0.3 m/s over a still foot, its accelerometer biased by
    /// 0.05 m/s²: the leg odometry holds the velocity on the truth, not on the
    /// drifting integral, and the bias is found.
    #[test]
    fn a_still_foot_keeps_the_velocity_on_the_truth_against_a_biased_accelerometer() {
        let mut f = ContactFilter::default();
        let foot = Vector3::new(0.0, 0.1, 0.0);
        let mut p = Vector3::new(0.0, 0.0, 0.7);
        let v = Vector3::new(0.3, 0.0, 0.0);
        f.reset(&p, &v, &[foot - p, foot - p], &NOISE);
        let dt = 1e-3;
        let (rotation, gravity) = (Matrix3::identity(), Vector3::new(0.0, 0.0, -9.81));
        let bias = Vector3::new(0.05, 0.0, 0.0);
        for _ in 0..5000 {
            p += v * dt;
            f.predict(dt, &rotation, &(bias - gravity), &gravity, [true, false], &NOISE);
            let leg = LegMeasurement {
                offset: foot - p,
                base_velocity: v,
            };
            let nis = f.correct(0, &leg, NOISE.kinematics_velocity, &NOISE);
            assert!(nis.is_finite());
        }
        assert!((f.velocity() - v).norm() < 1e-3, "velocity {:?}", f.velocity());
        assert!(
            (f.acceleration_bias() - bias).norm() < 5e-3,
            "bias {:?}",
            f.acceleration_bias()
        );
        assert!((f.position() - p).norm() < 2e-3, "position {:?}", f.position());
    }

    /// Gaussian draws for the consistency check (SplitMix64, Box–Muller).
    struct Normal(u64);

    impl Normal {
        fn uniform(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64 + 0.5 / (1u64 << 53) as f64
        }
        fn vec3(&mut self, sigma: f64) -> Vector3<f64> {
            Vector3::from_fn(|_, _| {
                let (u1, u2) = (self.uniform(), self.uniform());
                sigma * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
            })
        }
    }

    /// The filter is consistent (Bar-Shalom's NIS test): on a world that is its
    /// own model — the accelerometer's error white with the filter's σ, its bias
    /// drawn from the initial spread and walking at the filter's rate, the stance
    /// feet slipping at the filter's rate, the legs' measurements noisy to the
    /// filter's σ — the feet's normalised innovations squared average the 6
    /// degrees of freedom of each update (χ²(6)), here over 2 × 20 000 updates.
    /// A filter whose covariance is off by a factor of 2 either way averages
    /// 3 or 12.
    #[test]
    fn on_its_own_model_the_normalised_innovation_averages_its_dof() {
        let noise = ContactNoise {
            acceleration: 0.2,
            acceleration_bias: 2e-3,
            initial_acceleration_bias: 0.02,
            foot_slip: 2e-3,
            foot_swing: 10.0,
            kinematics_position: 2e-3,
            kinematics_velocity: 0.02,
            rocking_lever: 0.0,
            gate: f64::INFINITY,
        };
        let mut rng = Normal(11);
        let dt = 1e-3;
        let (rotation, gravity) = (Matrix3::identity(), Vector3::new(0.0, 0.0, -9.81));
        let mut p = Vector3::new(0.0, 0.0, 0.7);
        let mut v = Vector3::new(0.2, -0.1, 0.0);
        let mut feet = [Vector3::new(0.0, 0.1, 0.0), Vector3::new(0.0, -0.1, 0.0)];
        let mut bias = rng.vec3(noise.initial_acceleration_bias);
        let mut f = ContactFilter::default();
        f.reset(&p, &v, &[feet[0] - p, feet[1] - p], &noise);
        let (mut sum, mut count) = (0.0, 0usize);
        for k in 0..20_000 {
            // The truth: a swaying base, its accelerometer reading the specific
            // force with the bias and the white error.
            let t = k as f64 * dt;
            let acceleration = Vector3::new(0.5 * (3.0 * t).sin(), 0.3 * (2.0 * t).cos(), 0.0);
            let reading = acceleration - gravity + bias + rng.vec3(noise.acceleration);
            f.predict(dt, &rotation, &reading, &gravity, [true, true], &noise);
            p += v * dt + acceleration * (0.5 * dt * dt);
            v += acceleration * dt;
            bias += rng.vec3(noise.acceleration_bias * dt.sqrt());
            for foot in &mut feet {
                *foot += rng.vec3(noise.foot_slip * dt.sqrt());
            }
            for (i, foot) in feet.iter().enumerate() {
                let leg = LegMeasurement {
                    offset: foot - p + rng.vec3(noise.kinematics_position),
                    base_velocity: v + rng.vec3(noise.kinematics_velocity),
                };
                sum += f.correct(i, &leg, noise.kinematics_velocity, &noise);
                count += 1;
            }
        }
        let mean = sum / count as f64;
        eprintln!("mean NIS {mean:.3} over {count} updates");
        assert!(
            (mean - 6.0).abs() < 0.3,
            "mean NIS {mean:.3} over {count} updates (χ²(6): 6)"
        );
    }
}
