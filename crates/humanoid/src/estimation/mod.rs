//! State estimation from what a robot measures (DESIGN §13, the paper's reference \[19\]):
//! joint encoders, a base IMU (its orientation, angular velocity and specific
//! force) and, optionally, the two foot wrenches. [`StateEstimator`] turns one
//! [`SensorReading`] into the q and v (Pinocchio's layout) the walking controller
//! observes:
//!
//! - the base attitude from the IMU's orientation and gyro, with the gyro's bias
//!   ([`AttitudeFilter`]);
//! - the base position and velocity from the contact-aided Kalman filter
//!   ([`ContactFilter`]): the IMU's acceleration integrated, corrected by each
//!   stance leg's kinematics and odometry;
//! - which feet are in stance: from the foot loads with hysteresis when the robot
//!   has foot sensors, else from the gait schedule the controller passes in.
//!
//! From q and v the controller then computes the COM and its velocity (the
//! rigid-body model), and from the wrenches the COM acceleration (Newton on the
//! contact forces) and the measured COP, as it does from the ground truth.
//!
//! The IMU sits anywhere on the base link (G1's is 9 cm from the pelvis origin):
//! the filter runs on the IMU's point, whose acceleration the accelerometer
//! measures without lever-arm terms, and the base's pose and twist follow from the
//! IMU's placement in the base frame. Allocation-free after [`StateEstimator::new`].

mod attitude;
mod com_filter;
mod contact_filter;

pub use attitude::AttitudeFilter;
pub use com_filter::{ComEstimate, ComFilter, ComFilterNoise};
pub use contact_filter::{ContactFilter, ContactNoise, LegMeasurement};

use nalgebra::{DVector, UnitQuaternion, Vector3};
use poise_rbd::spatial::{ang, lin};
use poise_rbd::{Data, Force, Model, ReferenceFrame, Se3};

use crate::walking::ObservationError;

/// One reading of the robot's sensors at one control tick.
#[derive(Debug, Clone, Copy)]
pub struct SensorReading<'a> {
    /// Time, s; increasing from tick to tick.
    pub t: f64,
    /// The one-dof joints' positions in model order (na), rad or m.
    pub joint_positions: &'a DVector<f64>,
    /// Their velocities (na).
    pub joint_velocities: &'a DVector<f64>,
    /// The IMU's orientation, IMU (base) frame to world.
    pub imu_orientation: UnitQuaternion<f64>,
    /// Angular velocity, IMU frame, rad/s.
    pub imu_angular_velocity: Vector3<f64>,
    /// Specific force (acceleration minus gravity), IMU frame, m/s²: +9.81 up at rest.
    pub imu_specific_force: Vector3<f64>,
    /// Per foot (left, right), the ground's wrench about the foot frame's origin in
    /// that frame, `[force; torque]`; `None` without foot sensors.
    pub foot_wrenches: Option<&'a [Force; 2]>,
}

impl SensorReading<'_> {
    fn validate(&self, na: usize, last: Option<f64>) -> Result<(), ObservationError> {
        for (what, x) in [
            ("joint_positions", self.joint_positions),
            ("joint_velocities", self.joint_velocities),
        ] {
            if x.len() != na {
                return Err(ObservationError::Size {
                    what,
                    expected: na,
                    got: x.len(),
                });
            }
            if !x.iter().all(|v| v.is_finite()) {
                return Err(ObservationError::NonFinite(what));
            }
        }
        if !self.t.is_finite() {
            return Err(ObservationError::NonFinite("t"));
        }
        if let Some(last) = last.filter(|&l| self.t <= l) {
            return Err(ObservationError::Time { t: self.t, last });
        }
        let q = self.imu_orientation.quaternion();
        if !q.coords.iter().all(|v| v.is_finite()) {
            return Err(ObservationError::NonFinite("imu_orientation"));
        }
        if (q.norm() - 1.0).abs() > 1e-3 {
            return Err(ObservationError::Quaternion {
                what: "the IMU quaternion",
                norm: q.norm(),
            });
        }
        if !self.imu_angular_velocity.iter().all(|v| v.is_finite()) {
            return Err(ObservationError::NonFinite("imu_angular_velocity"));
        }
        if !self.imu_specific_force.iter().all(|v| v.is_finite()) {
            return Err(ObservationError::NonFinite("imu_specific_force"));
        }
        if let Some(w) = self.foot_wrenches {
            if !w.iter().all(|w| w.iter().all(|x| x.is_finite())) {
                return Err(ObservationError::NonFinite("foot_wrenches"));
            }
        }
        Ok(())
    }
}

/// Gains and noise levels of the [`StateEstimator`], tuned on poise's plant with
/// `SensorPreset::Realistic` at 1 kHz (RESULTS.md). The odometry's noise grows with
/// the foot's turning rate: a foot rocking on an edge moves the sole centre the
/// odometry takes for still (a fixed 0.3 m/s walked G1 off the side slope with
/// every preset; this walks it across with ideal sensors).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorConfig {
    /// The attitude filter's proportional gain, 1/s.
    pub attitude_kp: f64,
    /// The attitude filter's bias gain, 1/s².
    pub attitude_ki: f64,
    pub noise: ContactNoise,
    /// A foot enters stance when its normal load exceeds this fraction of the
    /// robot's weight, and leaves it below `contact_off` (hysteresis).
    pub contact_on: f64,
    pub contact_off: f64,
    /// Time constant of the foot sensors' offset estimate, learnt in swing, s.
    pub offset_time_constant: f64,
    /// The LIPM-level filter ([`ComFilter`]) the walking controller runs between
    /// this estimate and the MPC; `None`: the MPC takes the estimate's COM as it
    /// is, the COM acceleration from the foot wrenches and the push observer.
    pub com_filter: Option<ComFilterNoise>,
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        Self {
            attitude_kp: 2.0,
            attitude_ki: 0.2,
            noise: ContactNoise {
                acceleration: 0.05,
                acceleration_bias: 1e-4,
                initial_acceleration_bias: 0.02,
                foot_slip: 0.005,
                foot_swing: 10.0,
                kinematics_position: 0.005,
                kinematics_velocity: 0.05,
                rocking_lever: 0.05,
                gate: 60.0,
            },
            contact_on: 0.15,
            contact_off: 0.08,
            offset_time_constant: 0.05,
            com_filter: Some(ComFilterNoise::default()),
        }
    }
}

/// The estimator; see the module docs.
pub struct StateEstimator {
    model: Model,
    data: Data,
    config: EstimatorConfig,
    foot_frames: [usize; 2],
    /// Each foot's contact point in its frame (the sole's centre).
    contact_point: [Vector3<f64>; 2],
    /// (idx_q, idx_v) of each one-dof joint, in the reading's order.
    joints: Vec<(usize, usize)>,
    /// The base at the origin, unrotated, with the joints read: the legs'
    /// kinematics relative to the base.
    q_rel: DVector<f64>,
    v_rel: DVector<f64>,
    attitude: AttitudeFilter,
    filter: ContactFilter,
    stance: [bool; 2],
    weight: f64,
    last_t: Option<f64>,
    initial_position: Vector3<f64>,
    /// The IMU frame in the base frame.
    imu: Se3,
    /// The IMU point's velocity at the previous reading (world).
    last_imu_velocity: Option<Vector3<f64>>,
    /// The foot sensors' offsets learnt in swing, and the last wrenches less them.
    wrench_offsets: [Force; 2],
    wrenches: [Force; 2],
}

impl StateEstimator {
    /// For `model`'s robot with its feet at frames `foot_frames` touching the
    /// ground at `contact_point` (foot frame) and its IMU at `imu` (in the base
    /// frame); the first reading starts the base at `initial_position` (world), at
    /// rest.
    pub fn new(
        model: &Model,
        foot_frames: [usize; 2],
        contact_point: [Vector3<f64>; 2],
        imu: Se3,
        initial_position: Vector3<f64>,
        config: EstimatorConfig,
    ) -> Self {
        let joints: Vec<(usize, usize)> = model
            .joints
            .iter()
            .filter(|j| j.nq() == 1 && j.nv() == 1)
            .map(|j| (j.idx_q, j.idx_v))
            .collect();
        let mut q_rel = poise_rbd::neutral(model);
        q_rel.rows_mut(0, 3).fill(0.0);
        Self {
            data: Data::new(model),
            model: model.clone(),
            config,
            foot_frames,
            contact_point,
            joints,
            q_rel,
            v_rel: DVector::zeros(model.nv),
            attitude: AttitudeFilter::new(config.attitude_kp, config.attitude_ki),
            filter: ContactFilter::default(),
            stance: [true, true],
            weight: model.total_mass() * model.gravity.norm(),
            last_t: None,
            initial_position,
            imu,
            last_imu_velocity: None,
            wrench_offsets: [Force::zeros(); 2],
            wrenches: [Force::zeros(); 2],
        }
    }

    /// Starts over at the next reading, the base at `position`.
    pub fn reset(&mut self, position: Vector3<f64>) {
        self.initial_position = position;
        self.last_t = None;
        self.last_imu_velocity = None;
        self.attitude.reset();
        self.stance = [true, true];
        self.wrench_offsets = [Force::zeros(); 2];
    }

    pub fn config(&self) -> &EstimatorConfig {
        &self.config
    }

    /// The feet in stance at the last reading.
    pub fn stance(&self) -> [bool; 2] {
        self.stance
    }

    /// The last reading's foot wrenches less the offsets learnt in swing.
    pub fn foot_wrenches(&self) -> &[Force; 2] {
        &self.wrenches
    }

    /// The foot sensors' offsets learnt so far (left, right).
    pub fn wrench_offsets(&self) -> &[Force; 2] {
        &self.wrench_offsets
    }

    pub fn attitude(&self) -> &AttitudeFilter {
        &self.attitude
    }

    pub fn filter(&self) -> &ContactFilter {
        &self.filter
    }

    /// Estimates the state at `reading` into `q` and `v` (nq, nv; Pinocchio's
    /// layout: base position, base quaternion xyzw, joints; base linear and angular
    /// velocity in the base frame, joints). `schedule` is the stance the gait
    /// expects now, used when the reading has no foot wrenches. A bad reading is a
    /// typed error ([`ObservationError`], as a bad observation) and changes nothing.
    pub fn update(
        &mut self,
        reading: &SensorReading,
        schedule: [bool; 2],
        q: &mut DVector<f64>,
        v: &mut DVector<f64>,
    ) -> Result<(), ObservationError> {
        reading.validate(self.joints.len(), self.last_t)?;
        for (what, x, n) in [("q", &*q, self.model.nq), ("v", &*v, self.model.nv)] {
            if x.len() != n {
                return Err(ObservationError::Size {
                    what,
                    expected: n,
                    got: x.len(),
                });
            }
        }
        for (k, &(iq, iv)) in self.joints.iter().enumerate() {
            self.q_rel[iq] = reading.joint_positions[k];
            self.v_rel[iv] = reading.joint_velocities[k];
        }
        let dt = self.last_t.map(|l| reading.t - l);
        self.last_t = Some(reading.t);
        let previous_attitude = *self.attitude.orientation();
        let imu_rate = self.attitude.update(
            dt.unwrap_or(0.0),
            &reading.imu_angular_velocity,
            &reading.imu_orientation,
        );
        // The specific force is the period's mean in the IMU frame, which turned
        // by ω dt over the period: it goes to the world at the mid-period attitude
        // (at the end one, a 1 rad/s pelvis turn at 1 kHz leaks 5 mm/s² of gravity).
        let mid_period = previous_attitude * UnitQuaternion::from_scaled_axis(imu_rate * (0.5 * dt.unwrap_or(0.0)));
        // The base's orientation and angular velocity (base frame) from the IMU's.
        let imu_rotation = self.attitude.orientation().to_rotation_matrix();
        let rotation = imu_rotation * nalgebra::Rotation3::from_matrix_unchecked(self.imu.rotation.transpose());
        let omega = self.imu.rotation * imu_rate;
        let imu_offset = self.imu.translation;
        // The legs relative to the base: each contact point and its velocity
        // due to the joints (base frame).
        // Sized from the model at construction: it cannot fail.
        let _ = poise_rbd::compute_drift_kinematics(&self.model, &mut self.data, &self.q_rel, &self.v_rel);
        let mut offsets = [Vector3::zeros(); 2];
        let mut legs = [LegMeasurement {
            offset: Vector3::zeros(),
            base_velocity: Vector3::zeros(),
        }; 2];
        let mut foot_rate = [0.0; 2];
        for k in 0..2 {
            let frame = self.foot_frames[k];
            let placement = &self.data.o_m_f[frame];
            // From the IMU's point to the sole centre, base frame, and the sole
            // centre's velocity due to the joints. (The foot's COP as the still
            // point, which a foot rolling on an edge turns about, tracked worse
            // on poise's plant: COM 2.6 against 2.3 cm over a walk.)
            let lever = placement.rotation * self.contact_point[k];
            let r = placement.translation + lever - imu_offset;
            let twist = poise_rbd::frame_velocity(&self.model, &self.data, frame, ReferenceFrame::LocalWorldAligned)
                .unwrap_or_default();
            let u = lin(&twist) + ang(&twist).cross(&lever);
            foot_rate[k] = (omega + ang(&twist)).norm();
            offsets[k] = rotation * r;
            legs[k] = LegMeasurement {
                offset: offsets[k],
                base_velocity: -(rotation * (omega.cross(&r) + u)),
            };
        }
        self.stance = match reading.foot_wrenches {
            Some(w) => {
                // Each foot sensor's offset, learnt while the foot is in the air
                // (by its load and by the gait): there it should read nothing.
                let rate = dt.map_or(0.0, |dt| (dt / self.config.offset_time_constant).min(1.0));
                for k in 0..2 {
                    if !self.stance[k] && !schedule[k] {
                        self.wrench_offsets[k] += (w[k] - self.wrench_offsets[k]) * rate;
                    }
                    self.wrenches[k] = w[k] - self.wrench_offsets[k];
                }
                [0, 1].map(|k| {
                    let load = self.wrenches[k][2];
                    if self.stance[k] {
                        load > self.config.contact_off * self.weight
                    } else {
                        load > self.config.contact_on * self.weight
                    }
                })
            }
            None => schedule,
        };
        match dt {
            None => {
                // The robot may be moving at the first reading: start from the
                // stance legs' odometry.
                let (mut sum, mut n) = (Vector3::zeros(), 0.0);
                for (leg, _) in legs.iter().zip(self.stance).filter(|(_, on)| *on) {
                    sum += leg.base_velocity;
                    n += 1.0;
                }
                let velocity = if n > 0.0 { sum / n } else { Vector3::zeros() };
                self.filter.reset(
                    &(self.initial_position + rotation * imu_offset),
                    &velocity,
                    &offsets,
                    &self.config.noise,
                )
            }
            Some(dt) => {
                self.filter.predict(
                    dt,
                    mid_period.to_rotation_matrix().matrix(),
                    &reading.imu_specific_force,
                    &self.model.gravity,
                    self.stance,
                    &self.config.noise,
                );
                for (k, leg) in legs.iter().enumerate() {
                    if self.stance[k] {
                        let noise = &self.config.noise;
                        let velocity_noise = noise.kinematics_velocity + noise.rocking_lever * foot_rate[k];
                        self.filter.correct(k, leg, velocity_noise, noise);
                    } else {
                        self.filter.skip(k);
                    }
                }
            }
        }
        // The base from the IMU's point. The twist is the mean over the last
        // control period, as the sensors' rates are: the IMU point's velocity
        // averaged over the period (it is exact at the period's ends), less the
        // lever arm turning at the period's mean rate.
        let imu_velocity = self.filter.velocity();
        let mean_velocity = 0.5 * (imu_velocity + self.last_imu_velocity.unwrap_or(imu_velocity));
        self.last_imu_velocity = Some(imu_velocity);
        let base_position = self.filter.position() - rotation * imu_offset;
        let base_velocity = mean_velocity - rotation * omega.cross(&imu_offset);
        let orientation = UnitQuaternion::from_rotation_matrix(&rotation);
        q.copy_from(&self.q_rel);
        q.fixed_rows_mut::<3>(0).copy_from(&base_position);
        q.fixed_rows_mut::<4>(3).copy_from(&orientation.quaternion().coords);
        v.copy_from(&self.v_rel);
        v.fixed_rows_mut::<3>(0)
            .copy_from(&(rotation.transpose() * base_velocity));
        v.fixed_rows_mut::<3>(3).copy_from(&omega);
        Ok(())
    }
}
