//! The humanoid controller stack of DESIGN §11: gait plan → per-axis MPC (100 Hz)
//! → whole-body QP (1 kHz) → joint torques. It sees the robot as a real controller
//! would (joint state, COM estimate and acceleration, measured COP, foot loads) and
//! never the terrain: it assumes flat ground at the stance feet's height.
//!
//! Per WBC tick ([`HumanoidStack::step`]):
//! - once per MPC period (100 Hz) each axis's MPC gets DESIGN §11's measurement:
//!   COM position and velocity, ẍ = ω²(x − p) + d with d the unexplained COM
//!   acceleration a − ω²(x − p_measured) (a push shows up in it), low-pass filtered;
//!   its command is a COP rate over the next period;
//! - the MPC's QPs run one at a time, x then y, and a WBC tick gives them at most
//!   [`StackConfig::mpc_iterations_per_tick`] solver iterations (one `begin` or
//!   `advance` of [`poise_mpc_core::Mpc`] per tick). An axis whose unconstrained
//!   optimum is feasible (most ticks) finishes in its first tick; a hard lateral QP
//!   of single support (10–23 IPM iterations of ~80 µs at N = 250) is spread over a
//!   few ticks instead of stretching one WBC tick to 2 ms. Its command then applies
//!   from the tick it is ready, a few ms after its measurement, and the COP command
//!   continues from where it is, at the new rate (no jump);
//! - between MPC ticks the commanded COP p_cmd ramps at that rate; the WBC's COM
//!   acceleration reference is the cart-table ω²(x − p_cmd), with the MPC's
//!   predicted motion of the COM as the COM feedback reference (`com_reference`),
//!   and each stance foot gets its
//!   share of p_cmd as a COP reference; the WBC's angular-momentum task ties the
//!   COP it produces to p_cmd;
//! - the contact set follows the gait schedule, corrected by the measured foot
//!   loads: a swing foot that meets the ground in the second half of its swing
//!   becomes a stance foot at once (early touch-down, e.g. uphill), and a foot that
//!   has not met it at the planned touch-down keeps descending until it does (late).
//!
//! **Footstep adaptation** ([`StackConfig::stepping`], DESIGN §14): the MPC chooses
//! the next two footsteps with its jerk; the swinging foot is re-targeted to the
//! first one every WBC tick (its horizontal motion re-planned from where it is,
//! [`crate::SwingTrajectory::retarget`]) when it is at least
//! [`StepAdaptation::aim_threshold`] off its nominal place, until less than
//! [`StepAdaptation::min_swing_remaining`] of that motion is left, or it lands early;
//! from then on the MPC plans with the place the foot will land on. A landed foot
//! moves the gait's later footsteps with it. A foot lands early only once its
//! horizontal motion is done (before, meeting the ground is a scuff on the way to a
//! moved footstep, and it swings on); one that does re-times the walk: gait and MPC plan move ahead to that foot's planned touch-down, so the
//! double support, in which the COP can reach the new foot, starts at once (with
//! fixed footsteps the plan keeps its clock, as DESIGN §11 says).
//!
//! **Which p the MPC is given** ([`CopState`]). DESIGN §11 says the measured COP.
//! On G1 that loop is unstable: the measured COP lags the commanded one by a few
//! WBC ticks, so every change of p_cmd reaches the MPC's next tick as a COP that has
//! not moved yet, plus a COM acceleration that already has; the MPC answers with
//! the rate limit in the other direction, and the lateral COP bangs between the
//! sole's edges every ~40 ms until a foot rolls. The default therefore gives the MPC
//! the COP it commanded as p, and uses the measured COP only where it belongs, in
//! the unexplained acceleration d. [`CopState::Measured`] keeps DESIGN's literal rule.

use std::time::Instant;

use nalgebra::{DVector, Vector3};
use poise_mpc_core::{FootstepPlan, Measurement, TickProgress};
use poise_rbd::{Data, Model};
use poise_wbc::{ContactSet, WbcConfig, WbcError, WbcReference, WholeBodyController};

mod com_reference;
mod feet;
mod mpc;

use com_reference::ComSegment;
use feet::FootState;
use mpc::StackMpc;
pub use mpc::StepAdaptation;

use crate::footsteps::empty_plan;
use crate::gait::{GaitError, GaitPlan, Side};
use crate::lipm::{AxisCommand, LipmConfig, LipmError};
use crate::scheme::ConstraintMode;

/// The COP the MPC's state p is set to at each tick (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CopState {
    /// The COP the stack commanded (p_cmd at the tick); the measured COP enters
    /// through the unexplained acceleration. The default.
    #[default]
    Commanded,
    /// The measured overall COP (DESIGN §11's literal rule).
    Measured,
}

poise_settings::settings! {
    /// Settings of a [`HumanoidStack`]. No `Default`: the gait and its duration are the
    /// walk's own, and [`StackConfig::new`] holds the defaults for them. The `[setup]`
    /// fields shape the MPCs, the references and the WBC periods built in
    /// [`HumanoidStack::new`]; the WBC's own setup fields are those of [`WbcConfig`].
    #[derive(Debug, Clone)]
    pub struct StackConfig => StackError, no_default {
        /// The MPC: scheme, objective, T, N, Q, R, pd_max, constraints (zc is set from
        /// the robot).
        [setup] pub mpc: LipmConfig,
        pub wbc: WbcConfig,
        [setup] pub gait: GaitPlan,
        /// How long the MPC's references run, s.
        [setup] pub duration: f64,
        /// Swing-foot apex height, m.
        pub swing_apex: f64,
        /// WBC period, s (the MPC runs every T / wbc_dt WBC ticks).
        [setup] pub wbc_dt: f64,
        /// Time constant of the low-pass filter on the unexplained COM acceleration d,
        /// s. Formulation D keeps the d it is given for its whole horizon, so the raw
        /// value, which holds the swing leg's and the contacts' transients as well as
        /// pushes, would turn a 1 ms spike into a 2.5 s push. 0 passes the raw value.
        pub disturbance_filter: f64,
        pub cop_state: CopState,
        /// Normal load above which a foot counts as on the ground, N.
        pub touchdown_force: f64,
        /// Descent speed of a foot that has not met the ground at its planned
        /// touch-down, m/s.
        pub descent_speed: f64,
        /// Minimum normal force per sole corner of every foot on the ground during
        /// the plan's single supports, N (the WBC's per-foot minimum). The WBC's
        /// stance rows are rigid: a sole it leaves unloaded along one edge is held
        /// wherever it is, so on the compliant ground it rolls onto its loaded edge
        /// and stays there. That happens to the stance foot, whose COP the lateral
        /// MPC swings edge to edge in single support, and to a foot that touched down
        /// early (the plan still has the robot on the other foot, so the WBC leaves
        /// it unloaded). On a 10° side slope the stance sole rolls 0.11–0.22 rad
        /// (slope 0.175) and slips 2 cm downhill per step, and an early-landed foot
        /// rolls to −0.2 rad, and G1 falls after 5 steps. Loading every corner keeps
        /// both soles flat on the ground. Not in double support, so that standing
        /// (and a push) keeps the whole support polygon.
        pub single_support_min_force: f64,
        /// The MPC solver iterations a WBC tick may run (module docs); `None` solves each
        /// axis's QP whole in the tick it starts. Default 3: a tick then carries at most
        /// ~0.3 ms of MPC, and a 23-iteration QP is ready 9 ms after its measurement. G1
        /// still walks every terrain with 2 (up to 13 ms late); with 1 the commands come a
        /// whole period late and it falls on flat ground and on the ramp.
        [setup] pub mpc_iterations_per_tick: Option<u32>,
        /// The most steps a plan given to [`HumanoidStack::replan`] may hold (the
        /// buffers are sized for it at setup).
        [setup] pub max_steps: usize,
        /// The longest references [`HumanoidStack::replan`] may ask for, s.
        [setup] pub plan_capacity: f64,
        /// Footstep adaptation (module docs); `None`: the gait's footsteps, fixed.
        /// Needs a scheme with a COP state or output (C, D', D, E).
        [setup] pub stepping: Option<StepAdaptation>,
    }
}

impl StackConfig {
    /// Checks the stack's own settings and the gait (the MPC's and the WBC's are
    /// checked as they are built; the MPC/WBC period ratio once T is known).
    pub fn validate(&self) -> Result<(), StackError> {
        for (name, value) in [
            ("swing_apex", self.swing_apex),
            ("disturbance_filter", self.disturbance_filter),
            ("touchdown_force", self.touchdown_force),
            ("descent_speed", self.descent_speed),
            ("single_support_min_force", self.single_support_min_force),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(StackError::BadSetting { name, value });
            }
        }
        if self.mpc_iterations_per_tick == Some(0) {
            return Err(StackError::ZeroMpcIterations);
        }
        if let Some((name, value)) = self.stepping.as_ref().and_then(StepAdaptation::bad_setting) {
            return Err(StackError::BadSetting { name, value });
        }
        if !(self.plan_capacity.is_finite() && self.plan_capacity > 0.0) {
            return Err(StackError::BadSetting {
                name: "plan_capacity",
                value: self.plan_capacity,
            });
        }
        if self.gait.steps.len() > self.max_steps {
            return Err(StackError::TooManySteps {
                steps: self.gait.steps.len(),
                max: self.max_steps,
            });
        }
        self.gait.validate()?;
        Ok(())
    }

    /// See [`StackConfig::mpc_iterations_per_tick`].
    pub const DEFAULT_MPC_ITERATIONS_PER_TICK: Option<u32> = Some(3);

    /// The defaults for a gait: D tracking the COP under soft ZMP constraints (a
    /// robot must act on every tick, and an infeasible hard QP leaves it without a
    /// command), the G1 WBC with its angular-momentum task on (weight 10), 5 cm
    /// swing apex, WBC at 1 kHz, a 0.1 s filter on d, 30 N touch-down load, and a
    /// 0.25 m/s late-landing descent, and 10 N per sole corner on the ground in
    /// single support; room to re-plan walks as long as this one.
    pub fn new(gait: GaitPlan, duration: f64) -> Self {
        let mut wbc = WbcConfig::default();
        wbc.weights.angular_momentum = 10.0;
        wbc.per_foot_min_normal_force = true;
        Self {
            mpc: LipmConfig {
                constraints: ConstraintMode::Soft,
                ..LipmConfig::default()
            },
            wbc,
            duration,
            swing_apex: 0.05,
            wbc_dt: 1e-3,
            disturbance_filter: 0.1,
            cop_state: CopState::Commanded,
            touchdown_force: 30.0,
            descent_speed: 0.25,
            single_support_min_force: 10.0,
            mpc_iterations_per_tick: Self::DEFAULT_MPC_ITERATIONS_PER_TICK,
            max_steps: gait.steps.len(),
            plan_capacity: duration,
            stepping: None,
            gait,
        }
    }
}

/// Why the stack cannot be built or stepped.
#[derive(Debug, thiserror::Error)]
pub enum StackError {
    #[error(transparent)]
    Wbc(#[from] WbcError),
    #[error(transparent)]
    Mpc(#[from] LipmError),
    #[error(transparent)]
    Gait(#[from] GaitError),
    #[error("MPC step: {0}")]
    MpcStep(#[from] poise_mpc_core::StepError),
    #[error("the MPC period must be a whole number of WBC periods (T = {t}, wbc_dt = {wbc_dt})")]
    Periods { t: f64, wbc_dt: f64 },
    #[error("bad stack setting `{name}` = {value} (must be finite and >= 0)")]
    BadSetting { name: &'static str, value: f64 },
    #[error("mpc_iterations_per_tick must be at least 1 (None solves each QP whole)")]
    ZeroMpcIterations,
    #[error("a plan of {steps} steps exceeds the {max} the stack was built for")]
    TooManySteps { steps: usize, max: usize },
    /// An update changed a field fixed when the stack was built
    /// (`StackConfig::validate_as_update`).
    #[error(transparent)]
    SetupFieldChanged(#[from] poise_settings::SetupFieldChanged),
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
    /// Measured normal load of each foot (left, right), N.
    pub foot_force: [f64; 2],
}

/// The controller stack; built once, stepped without allocation (with the WBC's
/// IPM backend).
pub struct HumanoidStack {
    wbc: WholeBodyController,
    data: Data,
    mpc: StackMpc,
    gait: GaitPlan,
    /// The gait's per-axis MPC references, kept so that a re-plan reuses them.
    plans: [FootstepPlan; 2],
    /// Stack time of the gait's time 0 (an MPC tick), s.
    plan_t0: f64,
    /// The gait time of the last tick, s.
    last_plan_t: f64,
    max_steps: usize,
    reference: WbcReference,
    omega2: f64,
    com_height: f64,
    /// Each sole's centre in its foot frame (corner mean; z at the corners), m: the
    /// gait plans sole centres, the WBC tracks foot frames.
    sole_center: [Vector3<f64>; 2],
    swing_apex: f64,
    touchdown_force: f64,
    descent_speed: f64,
    single_support_min_force: f64,
    cop_state: CopState,
    mpc_dt: f64,
    mpc_every: usize,
    tick: usize,
    /// Per axis at the last MPC tick: the commanded COP there, its rate, and the
    /// COM reference until the next one.
    cop_at_tick: [f64; 2],
    cop_rate: [f64; 2],
    com_segment: [ComSegment; 2],
    /// Per axis, when the last applied command's measurement was taken (the COM
    /// reference's segment starts there) and when it was applied (the COP ramp
    /// starts there), s.
    t_measured: [f64; 2],
    t_applied: [f64; 2],
    /// The MPC iterations per WBC tick (u32::MAX: whole QPs).
    mpc_slice: u32,
    /// The axis whose QP is in progress, and what its measurement was.
    solving: Option<AxisSolve>,
    /// Axes due for a QP (requested at the period's start, not begun yet).
    due: [bool; 2],
    pd_max: f64,
    /// The COP commanded at the last tick, per axis.
    cop_cmd: [f64; 2],
    /// Filtered unexplained COM acceleration d per axis, m/s², and the filter's gain
    /// per WBC tick.
    disturbance: [f64; 2],
    filter_gain: f64,
    commands: [AxisCommand; 2],
    feet: [FootState; 2],
    /// Per foot, the step whose swing ended early (0: none yet).
    landed_early: [usize; 2],
    /// Wall time of the last tick's MPC part (0 between MPC ticks) and WBC part, µs.
    last_mpc_us: f64,
    last_wbc_us: f64,
}

/// An axis's MPC tick in progress (begun, not finished): the p, COM and time of its
/// measurement, which the command is applied against when it is ready.
#[derive(Debug, Clone, Copy)]
struct AxisSolve {
    axis: usize,
    p: f64,
    /// The measurement's COM position, velocity and acceleration.
    com: [f64; 3],
    t: f64,
}

impl HumanoidStack {
    /// Builds the WBC for `model` and the MPC of the gait's walk (zc = the standing
    /// COM height above the soles at `q_standing`, which is also the posture
    /// reference).
    pub fn new(model: Model, q_standing: &DVector<f64>, mut config: StackConfig) -> Result<Self, StackError> {
        config.validate()?;
        let mut data = Data::new(&model);
        poise_rbd::forward_kinematics(&model, &mut data, q_standing).map_err(WbcError::from)?;
        poise_rbd::frame_placements(&model, &mut data);
        let com = *poise_rbd::center_of_mass(&model, &mut data, q_standing).map_err(WbcError::from)?;
        let wbc = WholeBodyController::new(model.clone(), config.wbc.clone())?;
        let frames = wbc.foot_frames();
        let sole_center = sole_centers(&config.wbc);
        let sole_z = (0..2)
            .map(|k| 0.5 * data.o_m_f[frames[k]].act_point(&sole_center[k]).z)
            .sum::<f64>();
        let com_height = com.z - sole_z;
        config.mpc.params.zc = com_height;
        let room = config.max_steps + 2;
        let mut plans = [empty_plan(room), empty_plan(room)];
        config.gait.axis_plans_into(&mut plans).map_err(LipmError::from)?;
        let mpc = StackMpc::new(
            &plans,
            config.duration,
            config.plan_capacity,
            room,
            &config.mpc,
            config.stepping.as_ref(),
        )?;
        let mut gait = config.gait;
        gait.steps.reserve(config.max_steps.saturating_sub(gait.steps.len()));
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
            touchdown_force: config.touchdown_force,
            descent_speed: config.descent_speed,
            single_support_min_force: config.single_support_min_force,
            cop_state: config.cop_state,
            mpc_dt: t,
            mpc_every: ratio.round() as usize,
            gait,
            plans,
            plan_t0: 0.0,
            last_plan_t: 0.0,
            max_steps: config.max_steps,
            reference,
            tick: 0,
            cop_at_tick: [0.0; 2],
            cop_rate: [0.0; 2],
            com_segment: [ComSegment::default(); 2],
            t_measured: [0.0; 2],
            t_applied: [0.0; 2],
            mpc_slice: config.mpc_iterations_per_tick.unwrap_or(u32::MAX),
            solving: None,
            due: [false; 2],
            pd_max: config.mpc.pd_max,
            cop_cmd: [0.0; 2],
            disturbance: [0.0; 2],
            filter_gain: config.wbc_dt / (config.disturbance_filter + config.wbc_dt),
            commands: [AxisCommand::default(); 2],
            feet: [FootState::Stance; 2],
            landed_early: [0; 2],
            last_mpc_us: 0.0,
            last_wbc_us: 0.0,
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

    /// The gait the stack walks.
    pub fn gait(&self) -> &GaitPlan {
        &self.gait
    }

    /// The COP commanded at the last tick, per axis (world x, y), m.
    pub fn cop_command(&self) -> [f64; 2] {
        self.cop_cmd
    }

    /// Each axis's last MPC answer (x, y).
    pub fn mpc_commands(&self) -> &[AxisCommand; 2] {
        &self.commands
    }

    /// The filtered unexplained COM acceleration d, per axis, m/s².
    pub fn disturbance(&self) -> [f64; 2] {
        self.disturbance
    }

    /// The feet the WBC treated as on the ground at the last tick.
    pub fn contacts(&self) -> ContactSet {
        self.reference.contacts
    }

    /// The MPC's support polygon and COP reference at MPC tick `k`, per axis
    /// (`[pmin, pmax, pref]`).
    pub fn support_at(&self, k: usize) -> [[f64; 3]; 2] {
        [0, 1].map(|axis| self.mpc.support_at(axis, k))
    }

    /// [`HumanoidStack::support_at`] the MPC tick of the last tick.
    pub fn support_now(&self) -> [[f64; 3]; 2] {
        self.support_at(self.tick.saturating_sub(1) / self.mpc_every)
    }

    /// Wall time of the last tick's MPC part (0 when the MPC did not run) and of
    /// the rest (references and WBC), µs.
    pub fn last_tick_times_us(&self) -> (f64, f64) {
        (self.last_mpc_us, self.last_wbc_us)
    }

    /// Whether each foot (left, right) is in stance, by the stack's contact logic.
    pub fn stance(&self) -> [bool; 2] {
        self.feet.map(|f| f == FootState::Stance)
    }

    /// Whether an MPC QP is in progress, spread over WBC ticks (module docs).
    pub fn mpc_in_progress(&self) -> bool {
        self.solving.is_some()
    }

    /// WBC ticks per MPC tick.
    pub fn mpc_every(&self) -> usize {
        self.mpc_every
    }

    /// The ω² = g / zc of the MPC.
    pub fn omega2(&self) -> f64 {
        self.omega2
    }

    /// The WBC (its last output, configuration, model).
    pub fn wbc(&self) -> &WholeBodyController {
        &self.wbc
    }

    /// Replaces the gait between ticks: `gait` in its own time, which starts at the
    /// next MPC tick, with MPC references for `duration` seconds of it. Meant for a
    /// robot standing on both feet (the caller checks [`HumanoidStack::is_standing`]):
    /// the contact logic restarts with both feet in stance. Allocates nothing within
    /// [`StackConfig::max_steps`] and [`StackConfig::plan_capacity`]; a plan beyond
    /// them, or one that does not validate, is refused and the old one is kept.
    pub fn replan(&mut self, gait: &GaitPlan, duration: f64) -> Result<(), StackError> {
        gait.validate()?;
        if gait.steps.len() > self.max_steps {
            return Err(StackError::TooManySteps {
                steps: gait.steps.len(),
                max: self.max_steps,
            });
        }
        let origin = self.tick.div_ceil(self.mpc_every);
        gait.axis_plans_into(&mut self.plans).map_err(LipmError::from)?;
        self.mpc.replan(&self.plans, duration, origin)?;
        self.gait.assign(gait);
        self.plan_t0 = origin as f64 * self.mpc_dt;
        self.feet = [FootState::Stance; 2];
        self.landed_early = [0; 2];
        Ok(())
    }

    /// Whether the robot stands: both feet in stance at the last tick, and the gait
    /// before its first step or past its end.
    pub fn is_standing(&self) -> bool {
        let t = self.last_plan_t;
        self.feet == [FootState::Stance; 2]
            && (t < self.gait.timing.initial_double_support || t >= self.gait.end_of_walk())
    }

    /// Stack time of the gait's time 0, s.
    pub fn plan_start(&self) -> f64 {
        self.plan_t0
    }

    /// The feet the gait puts on the ground at stack time `t`.
    pub fn planned_contacts(&self, t: f64) -> [bool; 2] {
        self.gait.contacts_at(t - self.plan_t0)
    }

    /// With footstep adaptation, each axis's (x, y) offsets of the next two footsteps
    /// from their nominal places at its last tick, m.
    pub fn footstep_offsets(&self) -> Option<[[f64; 2]; 2]> {
        let c = self.mpc.stepping()?;
        Some([c.offsets(0), c.offsets(1)])
    }

    /// Where the swing foot `side` is aimed now (its sole centre's x, y), if it swings.
    pub fn swing_target(&self, side: Side) -> Option<[f64; 2]> {
        match &self.feet[side.index()] {
            FootState::Swing { swing, .. } => Some([swing.touchdown.x, swing.touchdown.y]),
            _ => None,
        }
    }

    /// The COM the MPC of `axis` predicts over its horizon at its last tick, m.
    pub fn predicted_com(&self, axis: usize) -> &[f64] {
        self.mpc.predicted_com(axis)
    }

    /// Retunes the WBC live (its weights and PD gains) between ticks; a change to one
    /// of [`WbcConfig`]'s setup fields is refused and the old settings are kept
    /// ([`poise_wbc::WholeBodyController::update_config`]). Allocates nothing (the
    /// caller builds the new settings).
    pub fn update_wbc_config(&mut self, config: WbcConfig) -> Result<(), StackError> {
        Ok(self.wbc.update_config(config)?)
    }

    /// One WBC tick: returns the actuated joint torques.
    pub fn step(&mut self, s: &RobotState<'_>) -> Result<&DVector<f64>, StackError> {
        let measured = s.cop.unwrap_or(s.com);
        // Before the first MPC tick there is no command yet: start from the measurement.
        if self.tick == 0 {
            self.cop_cmd = [measured.x, measured.y];
            self.com_segment = [0, 1].map(|axis| ComSegment::at_rest(s.com[axis]));
        }
        let p_state = match self.cop_state {
            CopState::Commanded => self.cop_cmd,
            CopState::Measured => [measured.x, measured.y],
        };
        for axis in 0..2 {
            let unexplained = s.com_acceleration[axis] - self.omega2 * (s.com[axis] - measured[axis]);
            self.disturbance[axis] += self.filter_gain * (unexplained - self.disturbance[axis]);
        }
        let started = Instant::now();
        self.last_mpc_us = if self.run_mpc(s, p_state)? {
            started.elapsed().as_secs_f64() * 1e6
        } else {
            0.0
        };
        let started = Instant::now();
        self.tick += 1;
        let ground = self.stance_height();
        let t_plan = s.t - self.plan_t0;
        self.last_plan_t = t_plan;
        for axis in 0..2 {
            let p_cmd = self.cop_at_tick[axis] + self.cop_rate[axis] * (s.t - self.t_applied[axis]);
            self.cop_cmd[axis] = p_cmd;
            let r = &mut self.reference;
            // The cart-table acceleration of p_cmd: what the contact forces must
            // produce (a push adds its own, which the WBC must not copy).
            r.com_acc[axis] = self.omega2 * (s.com[axis] - p_cmd);
            (r.com_pos[axis], r.com_vel[axis]) = self.com_segment[axis].sample(s.t - self.t_measured[axis]);
        }
        let r = &mut self.reference;
        r.com_acc.z = 0.0;
        r.com_vel.z = 0.0;
        r.com_pos.z = self.com_height + ground;
        self.update_feet(s, t_plan, ground);
        self.share_cop();
        let out = self.wbc.step(&mut self.data, s.q, s.v, &self.reference)?;
        self.last_wbc_us = started.elapsed().as_secs_f64() * 1e6;
        Ok(&out.tau)
    }

    /// This tick's share of the MPC (module docs): requests both axes at the start of
    /// each MPC period, then one `begin` (of the next due axis) or one `advance` (of
    /// the QP in progress) with at most `mpc_slice` solver iterations; a finished
    /// command is applied at once. An axis still due at the next period's start is
    /// requested only once, so a slow QP delays the other axis but never queues it
    /// twice. Returns whether the tick did MPC work.
    fn run_mpc(&mut self, s: &RobotState<'_>, p_state: [f64; 2]) -> Result<bool, StackError> {
        let k = self.tick / self.mpc_every;
        if self.tick % self.mpc_every == 0 {
            self.due = [true; 2];
            // Feet that landed since the last period are committed where the MPC put
            // them, and every later footstep of the gait moves with them.
            for (axis, landing) in self.mpc.land(k).into_iter().enumerate() {
                if let Some(l) = landing {
                    let from = l.step.saturating_sub(1).min(self.gait.steps.len());
                    for place in &mut self.gait.steps[from..] {
                        place[axis] += l.offset;
                    }
                }
            }
        }
        let (solve, progress, begun_now) = match self.solving {
            Some(solve) => (solve, self.mpc.advance(solve.axis, self.mpc_slice), false),
            None => {
                let Some(axis) = self.due.iter().position(|&d| d) else {
                    return Ok(false);
                };
                self.due[axis] = false;
                let p = p_state[axis];
                let m = Measurement {
                    x: s.com[axis],
                    xd: s.com_velocity[axis],
                    xdd: self.omega2 * (s.com[axis] - p) + self.disturbance[axis],
                    p,
                };
                let progress = self.mpc.begin(axis, k, &m, self.mpc_slice)?;
                let solve = AxisSolve {
                    axis,
                    p,
                    com: [m.x, m.xd, m.xdd],
                    t: s.t,
                };
                (solve, progress, true)
            }
        };
        if progress == TickProgress::Running {
            self.solving = Some(solve);
            return Ok(true);
        }
        self.solving = None;
        let axis = solve.axis;
        if let Some(cmd) = self.mpc.command(axis) {
            self.commands[axis] = cmd;
            // Ready in the tick of its measurement: the ramp starts from the p it was
            // given. Later: from where the COP command is now, so it does not jump.
            self.cop_at_tick[axis] = if begun_now { solve.p } else { self.cop_cmd[axis] };
            self.cop_rate[axis] = cmd.cop_rate_cmd.clamp(-self.pd_max, self.pd_max);
            // The COM reference: the plan from the measurement to its COM one
            // MPC period later (com_reference).
            let [x0, v0, a0] = solve.com;
            let x1 = self.mpc.predicted_com(axis).first().copied().unwrap_or(x0);
            self.com_segment[axis] = ComSegment::constant_jerk(x0, v0, a0, x1, self.mpc_dt);
            self.t_measured[axis] = solve.t;
            self.t_applied[axis] = s.t;
        }
        Ok(true)
    }
}

/// Each sole's centre in its foot frame: the mean of its corners, at the corners'
/// lowest height.
pub fn sole_centers(wbc: &WbcConfig) -> [Vector3<f64>; 2] {
    wbc.feet.clone().map(|f| {
        let mut c = f.corners.iter().sum::<Vector3<f64>>() / f.corners.len() as f64;
        c.z = f.corners.iter().map(|c| c.z).fold(f64::INFINITY, f64::min);
        c
    })
}
