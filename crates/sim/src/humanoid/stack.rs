//! The humanoid controller stack of DESIGN §11: gait plan → per-axis MPC (100 Hz)
//! → whole-body QP (1 kHz) → joint torques. It sees the robot as a real controller
//! would (joint state, COM estimate, measured COP) and never the terrain: it assumes
//! flat ground at the stance feet's height.
//!
//! Per WBC tick (`step`):
//! - every `mpc_every`-th tick, each axis's MPC gets DESIGN §11's measurement: COM
//!   position and velocity, the measured COM acceleration as ẍ (so a push shows up in
//!   it) and the measured overall COP as p; its command is a COP rate over the next
//!   period, and its COM prediction over the horizon;
//! - between MPC ticks the commanded COP ramps at that rate, and the WBC's COM
//!   acceleration reference is the LIPM's ω² (x − p_cmd) for it (the cart-table
//!   relation the MPC planned with), with the MPC's predicted COM as the WBC's COM
//!   feedback reference; the vertical axis holds the standing height;
//! - the contact set and the swing feet come from the gait schedule.

use nalgebra::{DVector, Vector3};
use poise_mpc_core::Measurement;
use poise_wbc::spatial::join;
use poise_wbc::{ContactSet, Data, FootReference, Model, Se3, WbcConfig, WbcError, WbcReference, WholeBodyController};

use super::gait::{GaitPlan, Side};
use crate::lipm_controller::LipmController;
use crate::runner::{RunConfig, RunError};

/// Settings of a [`HumanoidStack`].
#[derive(Debug, Clone)]
pub struct StackConfig {
    /// The MPC: scheme, objective, T, N, Q, R, pd_max (zc is set from the robot).
    pub mpc: RunConfig,
    pub wbc: WbcConfig,
    pub gait: GaitPlan,
    /// How long the MPC's references run, s.
    pub duration: f64,
    /// Swing-foot apex height, m.
    pub swing_apex: f64,
    /// WBC period, s (the MPC runs every T / wbc_dt WBC ticks).
    pub wbc_dt: f64,
}

/// Why the stack cannot be built or stepped.
#[derive(Debug, thiserror::Error)]
pub enum StackError {
    #[error(transparent)]
    Wbc(#[from] WbcError),
    #[error(transparent)]
    Run(#[from] RunError),
    #[error("MPC step: {0}")]
    Mpc(#[from] poise_mpc_core::StepError),
    #[error("the MPC period must be a whole number of WBC periods (T = {t}, wbc_dt = {wbc_dt})")]
    Periods { t: f64, wbc_dt: f64 },
}

/// What the stack reads from the robot at one WBC tick.
#[derive(Debug, Clone, Copy)]
pub struct RobotState<'a> {
    pub t: f64,
    pub q: &'a DVector<f64>,
    pub v: &'a DVector<f64>,
    pub com: Vector3<f64>,
    pub com_velocity: Vector3<f64>,
    pub com_acceleration: Vector3<f64>,
    /// Measured overall COP (None with no foot on the ground).
    pub cop: Option<Vector3<f64>>,
}

/// The controller stack; built once, stepped without allocation (bar the WBC backend).
pub struct HumanoidStack {
    wbc: WholeBodyController,
    data: Data,
    mpc: LipmController,
    gait: GaitPlan,
    reference: WbcReference,
    omega2: f64,
    com_height: f64,
    /// Each sole's centre in its foot frame (corner mean; z at the corners), m: the
    /// gait plans sole centres, the WBC tracks foot frames.
    sole_center: [Vector3<f64>; 2],
    swing_apex: f64,
    mpc_dt: f64,
    mpc_every: usize,
    tick: usize,
    /// Per axis: the COP at the last MPC tick, the commanded rate, the COM there and
    /// the predicted COM one period later.
    cop_at_tick: [f64; 2],
    cop_rate: [f64; 2],
    com_at_tick: [f64; 2],
    com_next: [f64; 2],
    t_tick: f64,
    pd_max: f64,
}

impl HumanoidStack {
    /// Builds the WBC for `model`, the MPC of the gait's walk (zc = the standing COM
    /// height above the soles at `q_standing`).
    pub fn new(model: Model, q_standing: &DVector<f64>, mut config: StackConfig) -> Result<Self, StackError> {
        let mut data = Data::new(&model);
        poise_wbc::forward_kinematics(&model, &mut data, q_standing).map_err(WbcError::from)?;
        poise_wbc::frame_placements(&model, &mut data);
        let com = *poise_wbc::center_of_mass(&model, &mut data, q_standing).map_err(WbcError::from)?;
        let wbc = WholeBodyController::new(model.clone(), config.wbc.clone())?;
        let frames = wbc.foot_frames();
        let mut sole_center = [Vector3::zeros(); 2];
        let mut sole_z = 0.0;
        for k in 0..2 {
            let corners = &config.wbc.feet[k].corners;
            let mut c = corners.iter().sum::<Vector3<f64>>() / corners.len() as f64;
            c.z = corners.iter().map(|c| c.z).fold(f64::INFINITY, f64::min);
            sole_center[k] = c;
            sole_z += 0.5 * data.o_m_f[frames[k]].act_point(&c).z;
        }
        let com_height = com.z - sole_z;
        config.mpc.params.zc = com_height;
        let scenario = config
            .gait
            .scenario("humanoid", config.duration)
            .map_err(RunError::from)?;
        let mpc = LipmController::new(&scenario, &config.mpc)?;
        let t = config.mpc.params.dt;
        let ratio = t / config.wbc_dt;
        if !(ratio >= 1.0 && (ratio - ratio.round()).abs() < 1e-9) {
            return Err(StackError::Periods {
                t,
                wbc_dt: config.wbc_dt,
            });
        }
        let v = DVector::zeros(model.nv);
        let mut reference = WbcReference::hold(&wbc, &mut data, q_standing, &v)?;
        reference.posture = q_standing.clone();
        Ok(Self {
            wbc,
            data,
            mpc,
            omega2: config.mpc.params.g / com_height,
            com_height,
            sole_center,
            swing_apex: config.swing_apex,
            mpc_dt: t,
            mpc_every: ratio.round() as usize,
            gait: config.gait,
            reference,
            tick: 0,
            cop_at_tick: [0.0; 2],
            cop_rate: [0.0; 2],
            com_at_tick: [0.0; 2],
            com_next: [0.0; 2],
            t_tick: 0.0,
            pd_max: config.mpc.pd_max,
        })
    }

    /// The MPC's COM height zc, m.
    pub fn com_height(&self) -> f64 {
        self.com_height
    }

    /// Each sole's centre in its foot frame, m.
    pub fn sole_centers(&self) -> [Vector3<f64>; 2] {
        self.sole_center
    }

    /// The WBC (its last output, configuration, model).
    pub fn wbc(&self) -> &WholeBodyController {
        &self.wbc
    }

    /// One WBC tick: returns the actuated joint torques.
    pub fn step(&mut self, s: &RobotState<'_>) -> Result<&DVector<f64>, StackError> {
        let cop = s.cop.unwrap_or(s.com);
        if self.tick % self.mpc_every == 0 {
            let k = self.tick / self.mpc_every;
            for axis in 0..2 {
                let m = Measurement {
                    x: s.com[axis],
                    xd: s.com_velocity[axis],
                    xdd: s.com_acceleration[axis],
                    p: cop[axis],
                };
                let cmd = self.mpc.step(axis, k, &m)?;
                self.cop_at_tick[axis] = cop[axis];
                self.cop_rate[axis] = cmd.cop_rate_cmd.clamp(-self.pd_max, self.pd_max);
                self.com_at_tick[axis] = s.com[axis];
                self.com_next[axis] = self.mpc.predicted_com(axis).first().copied().unwrap_or(s.com[axis]);
            }
            self.t_tick = s.t;
        }
        self.tick += 1;
        let tau = ((s.t - self.t_tick) / self.mpc_dt).clamp(0.0, 1.0);
        let ground = self.stance_height();
        let r = &mut self.reference;
        for axis in 0..2 {
            let p_cmd = self.cop_at_tick[axis] + self.cop_rate[axis] * (s.t - self.t_tick);
            r.com_acc[axis] = self.omega2 * (s.com[axis] - p_cmd);
            let (x0, x1) = (self.com_at_tick[axis], self.com_next[axis]);
            r.com_pos[axis] = x0 + (x1 - x0) * tau;
            r.com_vel[axis] = (x1 - x0) / self.mpc_dt;
        }
        r.com_acc.z = 0.0;
        r.com_vel.z = 0.0;
        r.com_pos.z = self.com_height + ground;
        let contacts = self.gait.contacts_at(s.t);
        r.contacts = match contacts {
            [true, true] => ContactSet::Both,
            [true, false] => ContactSet::Left,
            [false, true] => ContactSet::Right,
            // Never planned; hold both.
            [false, false] => ContactSet::Both,
        };
        if let Some((side, swing)) = self.gait.swing_at(s.t, ground, self.swing_apex) {
            let sample = swing.sample(s.t);
            let k = side.index();
            // Flat, level feet (blind): the frame sits at the sole centre minus its offset.
            let position = sample.position - self.sole_center[k];
            r.feet[k] = FootReference {
                placement: Se3::new(nalgebra::Matrix3::identity(), position),
                velocity: join(&sample.velocity, &Vector3::zeros()),
                acceleration: join(&sample.acceleration, &Vector3::zeros()),
            };
        }
        let out = self.wbc.step(&mut self.data, s.q, s.v, &self.reference)?;
        Ok(&out.tau)
    }

    /// The blind controller's ground: the height of the stance soles now.
    fn stance_height(&self) -> f64 {
        let frames = self.wbc.foot_frames();
        let mut sum = 0.0;
        let mut count = 0.0;
        for side in Side::BOTH {
            let k = side.index();
            if self.reference.contacts.has(k) {
                sum += self.data.o_m_f[frames[k]].act_point(&self.sole_center[k]).z;
                count += 1.0;
            }
        }
        if count > 0.0 {
            sum / count
        } else {
            0.0
        }
    }
}
