//! What a real robot measures (DESIGN §10, §11): joint encoders, a base IMU
//! (orientation, angular velocity, specific force) and foot force/torque sensors,
//! read from the plant with optional Gaussian noise from a fixed seed, next to the
//! noise-free ground truth. Reading allocates nothing.

use nalgebra::{DVector, Rotation3, UnitQuaternion, Vector3};
use poise_rbd::spatial::ang;
use poise_rbd::Force;

use super::plant::MultibodyPlant;

/// One reading.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    /// Time of the plant state read (s).
    pub t: f64,
    /// Positions of the one-dof joints, in actuated order (rad or m).
    pub joint_position: DVector<f64>,
    /// Their velocities.
    pub joint_velocity: DVector<f64>,
    /// IMU frame orientation in the world.
    pub imu_orientation: UnitQuaternion<f64>,
    /// Angular velocity, IMU frame (rad/s).
    pub imu_angular_velocity: Vector3<f64>,
    /// Specific force (acceleration minus gravity), IMU frame (m/s²): +9.81 up at rest.
    pub imu_linear_acceleration: Vector3<f64>,
    /// Per foot, the ground's wrench on the foot at the foot link origin, in the foot
    /// frame, `[force; torque]`.
    pub foot_wrench: Vec<Force>,
}

/// Standard deviations of the sensor noise (zero: exact); `seed` fixes the sequence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorNoise {
    pub joint_position: f64,
    pub joint_velocity: f64,
    /// Per axis of a small rotation applied to the orientation (rad).
    pub imu_orientation: f64,
    pub gyro: f64,
    pub accelerometer: f64,
    pub foot_force: f64,
    pub foot_torque: f64,
    pub seed: u64,
}

impl Default for SensorNoise {
    /// Typical small-humanoid sensors: 1 mrad encoders, 0.01 rad/s rate noise,
    /// 0.5° IMU attitude, 0.005 rad/s gyro, 0.05 m/s² accelerometer, 2 N and 0.1 N m
    /// foot sensors.
    fn default() -> Self {
        SensorNoise {
            joint_position: 1e-3,
            joint_velocity: 1e-2,
            imu_orientation: 0.5f64.to_radians(),
            gyro: 5e-3,
            accelerometer: 5e-2,
            foot_force: 2.0,
            foot_torque: 0.1,
            seed: 1,
        }
    }
}

/// Gaussian draws from SplitMix64 and Box–Muller: small, seeded, allocation-free.
#[derive(Debug, Clone)]
struct Gaussian {
    state: u64,
    spare: Option<f64>,
}

impl Gaussian {
    fn uniform(&mut self) -> f64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn next(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let (u1, u2) = (self.uniform(), self.uniform());
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
    fn vec3(&mut self, sigma: f64) -> Vector3<f64> {
        Vector3::new(self.next(), self.next(), self.next()) * sigma
    }
}

/// Reads a [`Measurement`] from a plant; see [`Sensors::read`].
#[derive(Debug, Clone)]
pub struct Sensors {
    noise: Option<SensorNoise>,
    rng: Gaussian,
    /// (idx_q, idx_v) of each one-dof joint.
    joints: Vec<(usize, usize)>,
    truth: Measurement,
    measured: Measurement,
}

impl Sensors {
    /// Size the measurements for `plant`; `noise = None` gives exact readings.
    pub fn new(plant: &MultibodyPlant, noise: Option<SensorNoise>) -> Sensors {
        let model = plant.model();
        let joints: Vec<(usize, usize)> = model
            .joints
            .iter()
            .filter(|j| j.nq() == 1 && j.nv() == 1)
            .map(|j| (j.idx_q, j.idx_v))
            .collect();
        let m = Measurement {
            t: 0.0,
            joint_position: DVector::zeros(joints.len()),
            joint_velocity: DVector::zeros(joints.len()),
            imu_orientation: UnitQuaternion::identity(),
            imu_angular_velocity: Vector3::zeros(),
            imu_linear_acceleration: Vector3::zeros(),
            foot_wrench: vec![Force::zeros(); plant.feet().len()],
        };
        Sensors {
            rng: Gaussian {
                state: noise.map_or(0, |n| n.seed),
                spare: None,
            },
            noise,
            joints,
            truth: m.clone(),
            measured: m,
        }
    }

    /// The exact values of the last [`Sensors::read`].
    pub fn truth(&self) -> &Measurement {
        &self.truth
    }

    /// Read the plant's current state: fills the ground truth and returns the
    /// measurement (the truth plus noise when configured). The accelerometer gives
    /// the last step's specific force ([`MultibodyPlant::imu_specific_force`]).
    pub fn read(&mut self, plant: &MultibodyPlant) -> &Measurement {
        let (model, data) = (plant.model(), plant.data());
        let (q, v) = (plant.q(), plant.v());
        let t = &mut self.truth;
        t.t = plant.time();
        for (k, &(iq, iv)) in self.joints.iter().enumerate() {
            t.joint_position[k] = q[iq];
            t.joint_velocity[k] = v[iv];
        }
        let f = plant.imu_frame();
        let frame = &model.frames[f];
        t.imu_orientation =
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(data.o_m_f[f].rotation));
        t.imu_angular_velocity = ang(&frame.placement.act_inv_motion(&data.v[frame.parent_joint]));
        t.imu_linear_acceleration = plant.imu_specific_force();
        for (k, w) in t.foot_wrench.iter_mut().enumerate() {
            *w = plant.foot_wrench(k);
        }
        let out = &mut self.measured;
        // Field by field: a derived `clone_from` would reallocate the vectors.
        out.t = t.t;
        out.joint_position.copy_from(&t.joint_position);
        out.joint_velocity.copy_from(&t.joint_velocity);
        out.imu_orientation = t.imu_orientation;
        out.imu_angular_velocity = t.imu_angular_velocity;
        out.imu_linear_acceleration = t.imu_linear_acceleration;
        out.foot_wrench.copy_from_slice(&t.foot_wrench);
        if let Some(n) = self.noise {
            let g = &mut self.rng;
            for x in out.joint_position.iter_mut() {
                *x += n.joint_position * g.next();
            }
            for x in out.joint_velocity.iter_mut() {
                *x += n.joint_velocity * g.next();
            }
            out.imu_orientation = t.imu_orientation * UnitQuaternion::from_scaled_axis(g.vec3(n.imu_orientation));
            out.imu_angular_velocity += g.vec3(n.gyro);
            out.imu_linear_acceleration += g.vec3(n.accelerometer);
            for w in out.foot_wrench.iter_mut() {
                for r in 0..3 {
                    w[r] += n.foot_force * g.next();
                    w[3 + r] += n.foot_torque * g.next();
                }
            }
        }
        &self.measured
    }
}
