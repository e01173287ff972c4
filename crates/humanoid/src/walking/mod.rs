//! The walking controller a user embeds (DESIGN §12): built from a
//! [`RobotDescription`] and a [`WalkingConfig`], stepped once per control tick with
//! what a robot measures ([`Observation`]: time, q, v in Pinocchio's layout and,
//! optionally, the foot wrenches), answering a [`JointCommand`] (torques, and joint
//! targets with gains for a PD-plus-feed-forward low-level interface). Between
//! ticks it takes commands: [`WalkingController::stand`],
//! [`WalkingController::walk`] and [`WalkingController::set_footsteps`]. It never
//! sees the plant or the terrain.
//!
//! Per tick it computes from the observation what [`HumanoidStack`] reads:
//! - COM position and velocity from q and v (the rigid-body model);
//! - with foot wrenches: the COM acceleration from Newton on the contact forces,
//!   Σ f / m + g (DESIGN §13), plus a push observer's estimate of the acceleration no
//!   contact force explains ([`WalkingConfig::push_observer`]); each foot's COP on its
//!   sole plane, their load-weighted mean (the measured COP) and each foot's normal
//!   load (touch-down detection);
//! - without: the COM acceleration as the backward difference of the COM velocity
//!   over the tick (the first tick, with no previous velocity, takes the cart-table
//!   ω²(x − p)), the COP the controller commanded as the measured one, and the gait
//!   schedule's contacts as the loads (no early or late touch-down).
//!
//! A push on the robot is not a contact force, so Newton on the contact forces alone
//! does not see it (G1's largest walking push drops by a quarter); differencing the
//! COM velocity sees it but carries the contacts' transients (G1 then falls on the
//! 10° side slope). The observer takes the difference of the two, the part of the
//! velocity change the contact forces do not explain, through a 20 ms low-pass
//! filter, and adds it to the contact forces' acceleration.
//!
//! Nothing is allocated after [`WalkingController::new`]: not per tick, and not by
//! the commands, whose plans are written into buffers sized by
//! [`WalkingConfig::max_steps`].

mod config;
mod observation;
mod sensors;

pub use config::{ObservationError, WalkingConfig, WalkingError};
pub use observation::{JointCommand, Observation};

use nalgebra::{DVector, Vector3};
use poise_rbd::{Data, Force};
use poise_wbc::WbcConfig;

use crate::estimation::{ComFilter, StateEstimator};
use crate::gait::{GaitPlan, Side};
use crate::robot::RobotDescription;
use crate::stack::{sole_centers, HumanoidStack, RobotState, StackConfig};

/// The walking controller; see the module docs.
pub struct WalkingController {
    robot: RobotDescription,
    config: WalkingConfig,
    stack: HumanoidStack,
    /// Kinematics of the observed state.
    data: Data,
    foot_frames: [usize; 2],
    /// Each sole's centre in its foot frame (corner mean, at the corners' lowest z).
    sole_center: [Vector3<f64>; 2],
    /// Half the MPC's support box around a sole centre (x, y), m.
    half_size: [f64; 2],
    /// The robot's mass, kg, and weight, N (a foot's load when the gait puts it on
    /// the ground and no wrench is measured).
    mass: f64,
    weight: f64,
    /// Sole centres (world) at the last observation (before one: at the standing
    /// posture).
    soles: [Vector3<f64>; 2],
    /// The foot frames' yaw at the last observation, rad.
    yaw: [f64; 2],
    /// The plan a command writes before the stack takes it.
    scratch: GaitPlan,
    /// User time of the first observation (the stack's time 0), s.
    t_origin: Option<f64>,
    last_t: f64,
    last_com_velocity: Vector3<f64>,
    /// The contact forces' acceleration at the last observation, and the push
    /// observer's estimate of the rest, m/s².
    last_contact_acc: Vector3<f64>,
    push_est: Vector3<f64>,
    com: Vector3<f64>,
    com_velocity: Vector3<f64>,
    cop: Option<Vector3<f64>>,
    command: JointCommand,
    /// The state estimator [`WalkingController::step_sensors`] runs, and the q and
    /// v it estimated last.
    estimator: StateEstimator,
    estimated_q: DVector<f64>,
    estimated_v: DVector<f64>,
    /// The LIPM-level filter [`WalkingController::step_sensors`] runs on the
    /// estimated COM and the measured COP
    /// ([`crate::estimation::EstimatorConfig::com_filter`]).
    com_filter: ComFilter,
}

impl WalkingController {
    /// Builds the MPC, the whole-body QP and the plan buffers for `robot`; the robot
    /// stands at its standing posture's feet until the first observation, which
    /// re-anchors the standing plan where the feet are.
    pub fn new(robot: RobotDescription, config: WalkingConfig) -> Result<Self, WalkingError> {
        config.validate()?;
        let model = robot.model().clone();
        let mut data = Data::new(&model);
        let foot_frames = robot.feet().clone().map(|f| {
            model
                .frame_id(&f.frame)
                .expect("RobotDescription checks its foot frames")
        });
        let wbc = WbcConfig {
            feet: robot.feet().clone(),
            weights: config.wbc_weights,
            ..Self::stack_defaults().wbc
        };
        let sole_center = sole_centers(&wbc);
        let half_size = support_half_size(robot.feet().clone().map(|f| f.corners), &sole_center);
        let standing = robot.standing().clone();
        poise_rbd::forward_kinematics(&model, &mut data, &standing)?;
        poise_rbd::frame_placements(&model, &mut data);
        let soles = [0, 1].map(|k| data.o_m_f[foot_frames[k]].act_point(&sole_center[k]));
        let mut scratch = GaitPlan {
            initial: [[soles[0].x, soles[0].y], [soles[1].x, soles[1].y]],
            first_stance: Side::Right,
            steps: Vec::with_capacity(config.max_steps),
            timing: config.timing,
            foot_half_size: half_size,
        };
        let duration = scratch.end_of_walk() + WalkingConfig::PLAN_TAIL;
        let mut stack_config = StackConfig::new(scratch.clone(), duration);
        stack_config.mpc.scheme = config.scheme;
        stack_config.mpc.objective = config.objective;
        stack_config.mpc.backend = config.backend;
        stack_config.mpc.params.n = config.horizon;
        stack_config.mpc.params.q = config.tracking_weight;
        stack_config.mpc.params.r = config.input_weight;
        stack_config.mpc_iterations_per_tick = config.mpc_iterations_per_tick;
        stack_config.wbc_dt = config.control_period;
        stack_config.swing_apex = config.swing_apex;
        stack_config.max_steps = config.max_steps;
        stack_config.plan_capacity = config.plan_capacity();
        stack_config.stepping = config.stepping;
        stack_config.wbc = wbc;
        let stack = HumanoidStack::new(model.clone(), &standing, stack_config)?;
        scratch.steps.clear();
        let na = robot.actuated();
        let mut command = JointCommand::zeros(na);
        command.kp.fill(config.joint_kp);
        command.kd.fill(config.joint_kd);
        let mass = model.total_mass();
        let weight = mass * model.gravity.norm();
        let yaw = [0, 1].map(|k| frame_yaw(&data, foot_frames[k]));
        let estimator = StateEstimator::new(
            &model,
            foot_frames,
            sole_center,
            robot.imu_placement(),
            standing.fixed_rows::<3>(0).into_owned(),
            config.estimator,
        );
        Ok(Self {
            com_filter: ComFilter::new(config.estimator.com_filter.unwrap_or_default()),
            estimator,
            estimated_q: standing.clone(),
            estimated_v: DVector::zeros(model.nv),
            robot,
            config,
            stack,
            data,
            foot_frames,
            sole_center,
            half_size,
            mass,
            weight,
            soles,
            yaw,
            scratch,
            t_origin: None,
            last_t: f64::NEG_INFINITY,
            last_com_velocity: Vector3::zeros(),
            last_contact_acc: Vector3::zeros(),
            push_est: Vector3::zeros(),
            com: Vector3::zeros(),
            com_velocity: Vector3::zeros(),
            cop: None,
            command,
        })
    }

    /// The stack's defaults the controller starts from (its WBC settings but the
    /// feet and weights, its filters and contact thresholds).
    fn stack_defaults() -> StackConfig {
        StackConfig::new(GaitPlan::straight(0, 0.0, 0.0, Default::default(), [1.0; 2]), 1.0)
    }

    /// Stand on both feet where they are: replaces the plan once the robot stands
    /// ([`WalkingError::NotStanding`] during a walk).
    pub fn stand(&mut self) -> Result<(), WalkingError> {
        self.scratch.steps.clear();
        self.take_scratch(Side::Right)
    }

    /// Walk `steps` steps of `step_length` m along +x (the left foot first), the feet
    /// `step_width` m apart (`None`: as they stand now), then close the feet and
    /// stand. Starts after the configured initial double support.
    pub fn walk(&mut self, steps: usize, step_length: f64, step_width: Option<f64>) -> Result<(), WalkingError> {
        if steps + 1 > self.config.max_steps {
            return Err(WalkingError::TooManySteps {
                steps: steps + 1,
                max: self.config.max_steps,
            });
        }
        let width = step_width.unwrap_or(self.soles[0].y - self.soles[1].y);
        if !(step_length.is_finite() && width.is_finite() && width > 0.0) {
            return Err(WalkingError::BadCommand(
                "step length must be finite and the step width finite and > 0",
            ));
        }
        let yaw = self.yaw.iter().map(|y| y.abs()).fold(0.0, f64::max);
        if yaw > Self::MAX_WALK_YAW {
            return Err(WalkingError::Heading {
                yaw_deg: yaw.to_degrees(),
            });
        }
        let (left, right) = (self.soles[0], self.soles[1]);
        let x0 = 0.5 * (left.x + right.x);
        let y0 = 0.5 * (left.y + right.y);
        let half = 0.5 * width;
        let y = |side: Side| if side == Side::Left { y0 + half } else { y0 - half };
        self.scratch.steps.clear();
        let mut swing = Side::Left;
        for j in 1..=steps {
            self.scratch.steps.push([x0 + step_length * j as f64, y(swing)]);
            swing = swing.other();
        }
        if steps > 0 {
            self.scratch.steps.push([x0 + step_length * steps as f64, y(swing)]);
        }
        self.take_scratch(Side::Right)
    }

    /// The largest foot yaw `walk` accepts, rad (15°).
    pub const MAX_WALK_YAW: f64 = 0.2618;

    /// Walk through `steps`, the touch-down places (x, y) of the swinging feet in
    /// order, `first_swing` first and the feet alternating; the last two are where
    /// the robot ends standing. The MPC's support boxes are axis-aligned.
    pub fn set_footsteps(&mut self, first_swing: Side, steps: &[[f64; 2]]) -> Result<(), WalkingError> {
        if steps.len() > self.config.max_steps {
            return Err(WalkingError::TooManySteps {
                steps: steps.len(),
                max: self.config.max_steps,
            });
        }
        if !steps.iter().flatten().all(|x| x.is_finite()) {
            return Err(WalkingError::BadCommand("footsteps must be finite"));
        }
        self.scratch.steps.clear();
        self.scratch.steps.extend_from_slice(steps);
        self.take_scratch(first_swing.other())
    }

    /// Hands the plan in `scratch` (its steps written) to the stack, from the feet
    /// where they are.
    fn take_scratch(&mut self, first_stance: Side) -> Result<(), WalkingError> {
        if self.t_origin.is_some() && !self.stack.is_standing() {
            return Err(WalkingError::NotStanding);
        }
        let s = &mut self.scratch;
        s.initial = [[self.soles[0].x, self.soles[0].y], [self.soles[1].x, self.soles[1].y]];
        s.first_stance = first_stance;
        s.timing = self.config.timing;
        s.foot_half_size = self.half_size;
        let duration = s.end_of_walk() + WalkingConfig::PLAN_TAIL;
        self.stack.replan(&self.scratch, duration)?;
        Ok(())
    }

    /// One control tick: the joint command for the observed state. A rejected
    /// observation ([`WalkingError::Observation`]) leaves the controller as it was.
    pub fn step(&mut self, obs: &Observation<'_>) -> Result<&JointCommand, WalkingError> {
        self.step_with(obs, false)
    }

    /// [`WalkingController::step`], with the COM, its velocity, the COP and the
    /// COM acceleration taken through the LIPM-level filter when `filter_com`.
    pub(super) fn step_with(&mut self, obs: &Observation<'_>, filter_com: bool) -> Result<&JointCommand, WalkingError> {
        obs.validate(self.robot.model(), self.last_t)?;
        let model = self.robot.model();
        poise_rbd::compute_drift_kinematics(model, &mut self.data, obs.q, obs.v)?;
        let (com, com_velocity) = poise_rbd::center_of_mass_and_velocity(model, &self.data);
        for k in 0..2 {
            self.soles[k] = self.data.o_m_f[self.foot_frames[k]].act_point(&self.sole_center[k]);
            self.yaw[k] = frame_yaw(&self.data, self.foot_frames[k]);
        }
        let first = self.t_origin.is_none();
        let t0 = *self.t_origin.get_or_insert(obs.t);
        if first {
            self.anchor_plan()?;
        }
        let t = obs.t - t0;
        let (cop, foot_force) = match obs.foot_wrenches {
            Some(w) => self.cop_from_wrenches(w),
            None => {
                let cmd = self.stack.cop_command();
                let cop = (!first).then(|| Vector3::new(cmd[0], cmd[1], 0.0));
                let planned = self.stack.planned_contacts(t);
                (cop, planned.map(|on| if on { self.weight } else { 0.0 }))
            }
        };
        let mut com_acceleration = match obs.foot_wrenches {
            Some(w) => {
                // Newton on the contact forces, plus the push observer: what the COM
                // velocity's change over the tick holds beyond the contact forces'
                // mean acceleration (a force on the robot that is not a contact),
                // low-pass filtered.
                let contact = self.contact_acceleration(w);
                let tau = self.config.push_observer;
                if tau > 0.0 && !first {
                    let dt = obs.t - self.last_t;
                    let raw = (com_velocity - self.last_com_velocity) / dt - 0.5 * (contact + self.last_contact_acc);
                    self.push_est += (raw - self.push_est) * (dt / (tau + dt));
                }
                self.last_contact_acc = contact;
                contact + self.push_est
            }
            None if first => {
                let p = cop.unwrap_or(com);
                let omega2 = self.stack.omega2();
                Vector3::new(omega2 * (com.x - p.x), omega2 * (com.y - p.y), 0.0)
            }
            None => (com_velocity - self.last_com_velocity) / (obs.t - self.last_t),
        };
        // The push observer differences the unfiltered velocity.
        self.last_com_velocity = com_velocity;
        let (mut com, mut com_velocity, mut cop) = (com, com_velocity, cop);
        if filter_com {
            // DESIGN §13's LIPM-level filter between the estimate and the MPC: the
            // COM, its velocity and the COP smoothed on the pendulum, and the COM
            // acceleration the pendulum's with the offset it finds.
            let dt = if first { 0.0 } else { obs.t - self.last_t };
            let omega2 = self.stack.omega2();
            let e = self.com_filter.update(dt, omega2, &com, &com_velocity, cop.as_ref());
            for i in 0..2 {
                com[i] = e.com[i];
                com_velocity[i] = e.com_velocity[i];
                if let Some(p) = cop.as_mut() {
                    p[i] = e.cop[i];
                }
                com_acceleration[i] = omega2 * (e.com[i] - e.cop[i]) + e.offset[i];
            }
        }
        self.last_t = obs.t;
        self.com = com;
        self.com_velocity = com_velocity;
        self.cop = cop;
        let state = RobotState {
            t,
            q: obs.q,
            v: obs.v,
            com,
            com_velocity,
            com_acceleration,
            cop,
            foot_force,
        };
        self.stack.step(&state)?;
        let out = self.stack.wbc().output();
        let qdd = &out.qdd;
        let dt = self.config.control_period;
        let c = &mut self.command;
        c.tau.copy_from(&out.tau);
        for j in 0..c.tau.len() {
            let (q, v, a) = (obs.q[7 + j], obs.v[6 + j], qdd[6 + j]);
            c.q_des[j] = q + v * dt + 0.5 * a * dt * dt;
            c.v_des[j] = v + a * dt;
        }
        Ok(&self.command)
    }

    /// Newton on the measured contact forces: c̈ = Σ f / m + g (DESIGN §13).
    fn contact_acceleration(&self, wrenches: &[Force; 2]) -> Vector3<f64> {
        let mut f = Vector3::zeros();
        for (k, w) in wrenches.iter().enumerate() {
            f += self.data.o_m_f[self.foot_frames[k]].rotation * w.fixed_rows::<3>(0);
        }
        f / self.mass + self.robot.model().gravity
    }

    /// At the first observation: moves the plan made from the standing posture's feet
    /// (standing, or a walk commanded before) to where the feet are.
    fn anchor_plan(&mut self) -> Result<(), WalkingError> {
        let gait = self.stack.gait();
        let mid = |f: [[f64; 2]; 2], axis: usize| 0.5 * (f[0][axis] + f[1][axis]);
        let now = [[self.soles[0].x, self.soles[0].y], [self.soles[1].x, self.soles[1].y]];
        let offset = [mid(now, 0) - mid(gait.initial, 0), mid(now, 1) - mid(gait.initial, 1)];
        let first_stance = gait.first_stance;
        self.scratch.assign(gait);
        for p in self.scratch.steps.iter_mut() {
            p[0] += offset[0];
            p[1] += offset[1];
        }
        self.take_scratch(first_stance)
    }

    /// Each foot's COP on its sole plane from its wrench, their load-weighted mean,
    /// and each foot's normal load (along its sole normal), N.
    fn cop_from_wrenches(&self, wrenches: &[Force; 2]) -> (Option<Vector3<f64>>, [f64; 2]) {
        let (mut sum, mut load) = (Vector3::zeros(), 0.0);
        let mut loads = [0.0; 2];
        for k in 0..2 {
            let w = &wrenches[k];
            let fz = w[2];
            loads[k] = fz.max(0.0);
            if fz <= 0.0 {
                continue;
            }
            let z = self.sole_center[k].z;
            let local = Vector3::new((z * w[0] - w[4]) / fz, (w[3] + z * w[1]) / fz, z);
            sum += self.data.o_m_f[self.foot_frames[k]].act_point(&local) * fz;
            load += fz;
        }
        ((load > 0.0).then(|| sum / load), loads)
    }

    /// Replaces the joint gains reported with each command (finite, ≥ 0).
    pub fn set_joint_gains(&mut self, kp: f64, kd: f64) -> Result<(), WalkingError> {
        let config = self.config.joint_kp(kp).joint_kd(kd);
        config.validate_as_update(&self.config)?;
        self.config = config;
        self.command.kp.fill(kp);
        self.command.kd.fill(kd);
        Ok(())
    }

    /// Retunes the WBC live between ticks ([`HumanoidStack::update_wbc_config`]): a
    /// change to one of its setup fields is refused and the old settings kept.
    pub fn update_wbc_config(&mut self, config: WbcConfig) -> Result<(), WalkingError> {
        Ok(self.stack.update_wbc_config(config)?)
    }

    pub fn robot(&self) -> &RobotDescription {
        &self.robot
    }

    pub fn config(&self) -> &WalkingConfig {
        &self.config
    }

    /// The MPC + WBC stack (its diagnostics: timings, the WBC's output, the MPC).
    pub fn stack(&self) -> &HumanoidStack {
        &self.stack
    }

    /// The last command.
    pub fn command(&self) -> &JointCommand {
        &self.command
    }

    /// Whether each foot (left, right) is in stance.
    pub fn stance(&self) -> [bool; 2] {
        self.stack.stance()
    }

    /// Whether the robot stands (a new plan is taken).
    pub fn is_standing(&self) -> bool {
        self.stack.is_standing()
    }

    /// The COP commanded at the last tick (world x, y), m.
    pub fn cop_command(&self) -> [f64; 2] {
        self.stack.cop_command()
    }

    /// The measured COP of the last tick (world; `None` without foot wrenches or
    /// load, and at the first tick without wrenches).
    pub fn measured_cop(&self) -> Option<Vector3<f64>> {
        self.cop
    }

    /// COM and COM velocity (world) of the last observation.
    pub fn com(&self) -> (Vector3<f64>, Vector3<f64>) {
        (self.com, self.com_velocity)
    }

    /// The COM the MPC of `axis` (0: x, 1: y) predicted over its horizon, m.
    pub fn predicted_com(&self, axis: usize) -> &[f64] {
        self.stack.predicted_com(axis)
    }

    /// The MPC's support box now, per axis `[pmin, pmax]` (world), m.
    pub fn support_polygon(&self) -> [[f64; 2]; 2] {
        self.stack.support_now().map(|[lo, hi, _]| [lo, hi])
    }

    /// Sole centres (world) at the last observation, m.
    pub fn sole_positions(&self) -> [Vector3<f64>; 2] {
        self.soles
    }

    /// Time since the first observation, s (0 before it).
    pub fn time(&self) -> f64 {
        self.t_origin.map_or(0.0, |t0| self.last_t - t0)
    }
}

/// The largest box centred on each sole centre inside its corners, per axis (the
/// smaller over both feet), m: the MPC's support around a foot.
fn support_half_size(corners: [[Vector3<f64>; 4]; 2], centers: &[Vector3<f64>; 2]) -> [f64; 2] {
    let mut half = [f64::INFINITY; 2];
    for (foot, center) in corners.iter().zip(centers) {
        for c in foot {
            for (axis, h) in half.iter_mut().enumerate() {
                *h = h.min((c[axis] - center[axis]).abs());
            }
        }
    }
    half
}

fn frame_yaw(data: &Data, frame: usize) -> f64 {
    let r = &data.o_m_f[frame].rotation;
    r[(1, 0)].atan2(r[(0, 0)])
}
