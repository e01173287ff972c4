//! The settings of a [`super::WalkingController`] and its errors.

use poise_mpc_core::{BackendKind, Formulation, Output, Params};
use poise_wbc::WbcWeights;

use crate::footsteps::StepTiming;
use crate::robot::RobotError;
use crate::scheme::Scheme;
use crate::stack::{StackConfig, StackError};

poise_settings::settings! {
    /// Settings of a [`super::WalkingController`]. `Default` is the G1 walk of DESIGN
    /// §11: D tracking the COP under soft ZMP constraints, N = 250 at T = 10 ms, the
    /// whole-body QP at 1 kHz, 0.6 s single and 0.2 s double support after a 1 s
    /// start with a 0.4 s weight shift, a 5 cm swing apex. Every field but the joint
    /// gains and the push observer shapes what [`super::WalkingController::new`]
    /// builds.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub struct WalkingConfig => WalkingError {
        /// Formulation and command rule of the MPC.
        [setup] pub scheme: Scheme = Scheme::Formulation(Formulation::D),
        /// What the MPC tracks (COP, capture point, COM velocity).
        [setup] pub objective: Output = Output::Cop,
        /// The MPC's QP backend.
        [setup] pub backend: BackendKind = BackendKind::default(),
        /// The MPC's horizon N, in steps of T = 10 ms.
        [setup] pub horizon: usize = Params::default().n,
        /// The MPC's tracking weight Q.
        [setup] pub tracking_weight: f64 = Params::default().q,
        /// The MPC's input (jerk or COP-rate) weight R.
        [setup] pub input_weight: f64 = Params::default().r,
        /// The MPC solver iterations a control tick may run
        /// ([`StackConfig::mpc_iterations_per_tick`]).
        [setup] pub mpc_iterations_per_tick: Option<u32> = StackConfig::DEFAULT_MPC_ITERATIONS_PER_TICK,
        /// The control period, s: [`super::WalkingController::step`] is called at
        /// this rate (a whole fraction of T).
        [setup] pub control_period: f64 = 1e-3,
        /// Timing of every walk: the double support before the first step (with its
        /// weight shift), single and double support per step.
        [setup] pub timing: StepTiming = StepTiming { weight_shift: 0.4, ..StepTiming::default() },
        /// Swing-foot apex height, m.
        [setup] pub swing_apex: f64 = 0.05,
        /// The most footsteps a plan may hold (`walk(n)` plans n + 1: the last one
        /// brings the trailing foot beside the leading one). Sizes the plan buffers,
        /// so that commands allocate nothing.
        [setup] pub max_steps: usize = 64,
        /// Task weights of the whole-body QP (the angular-momentum task on, weight 10,
        /// which ties the COP the WBC produces to the MPC's).
        [setup] pub wbc_weights: WbcWeights = WbcWeights { angular_momentum: 10.0, ..WbcWeights::default() },
        /// Time constant of the push observer, s (module docs of
        /// [`super::WalkingController`]; 0 turns it off). Used with foot wrenches.
        pub push_observer: f64 = 0.02,
        /// Stiffness reported with every joint command for the robot's low-level PD,
        /// N m/rad (0: the torque is the whole command).
        pub joint_kp: f64 = 0.0,
        /// Damping reported with every joint command, N m s/rad.
        pub joint_kd: f64 = 0.0,
        /// Gains and noise levels of the state estimator
        /// [`super::WalkingController::step_sensors`] runs.
        [setup] pub estimator: crate::estimation::EstimatorConfig = crate::estimation::EstimatorConfig::default(),
        /// Footstep adaptation (DESIGN §14, [`StackConfig::stepping`]); `None`: the
        /// plan's footsteps, fixed.
        [setup] pub stepping: Option<crate::stack::StepAdaptation> = None,
    }
}

impl WalkingConfig {
    /// The controller's own settings (the MPC's, the stack's and the WBC's are
    /// checked as they are built).
    pub fn validate(&self) -> Result<(), WalkingError> {
        for (name, value) in [
            ("control_period", self.control_period),
            ("swing_apex", self.swing_apex),
            ("tracking_weight", self.tracking_weight),
            ("input_weight", self.input_weight),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(WalkingError::BadSetting { name, value });
            }
        }
        for (name, value) in [
            ("joint_kp", self.joint_kp),
            ("joint_kd", self.joint_kd),
            ("push_observer", self.push_observer),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(WalkingError::BadSetting { name, value });
            }
        }
        if !(1..=Self::MAX_HORIZON).contains(&self.horizon) {
            return Err(WalkingError::BadHorizon(self.horizon));
        }
        if self.max_steps == 0 || self.max_steps > Self::MAX_STEPS_LIMIT {
            return Err(WalkingError::BadMaxSteps(self.max_steps));
        }
        Ok(())
    }

    /// The longest horizon accepted (50 s at T = 10 ms; bounds the MPC's buffers).
    pub const MAX_HORIZON: usize = 5_000;

    /// The largest [`WalkingConfig::max_steps`] accepted (bounds the plan buffers).
    pub const MAX_STEPS_LIMIT: usize = 10_000;

    /// Seconds past a plan's last double support that its MPC references cover
    /// (beyond, the MPC holds the final stance).
    pub(crate) const PLAN_TAIL: f64 = 1.0;

    /// The longest plan: `max_steps` steps after the initial double support.
    pub(crate) fn plan_capacity(&self) -> f64 {
        let t = &self.timing;
        t.initial_double_support + self.max_steps as f64 * (t.single_support + t.double_support) + Self::PLAN_TAIL
    }
}

/// Why the walking controller cannot be built, commanded or stepped.
#[derive(Debug, thiserror::Error)]
pub enum WalkingError {
    #[error(transparent)]
    Robot(#[from] RobotError),
    #[error(transparent)]
    Stack(#[from] StackError),
    #[error(transparent)]
    Observation(#[from] ObservationError),
    #[error(transparent)]
    Dynamics(#[from] poise_rbd::DynamicsError),
    #[error("bad walking setting `{name}` = {value}")]
    BadSetting { name: &'static str, value: f64 },
    #[error("horizon must be in 1..={max}, got {0}", max = WalkingConfig::MAX_HORIZON)]
    BadHorizon(usize),
    #[error("max_steps must be in 1..={max}, got {0}", max = WalkingConfig::MAX_STEPS_LIMIT)]
    BadMaxSteps(usize),
    #[error("a plan of {steps} footsteps exceeds max_steps = {max}")]
    TooManySteps { steps: usize, max: usize },
    #[error("bad walk command: {0}")]
    BadCommand(&'static str),
    #[error("the robot is walking; a new plan is taken once it stands on both feet")]
    NotStanding,
    #[error(
        "the feet face {yaw_deg:.0} deg from +x; `walk` steps along +x with axis-aligned support \
         boxes (give footsteps with `set_footsteps`)"
    )]
    Heading { yaw_deg: f64 },
    /// An update changed a field fixed when the controller was built.
    #[error(transparent)]
    SetupFieldChanged(#[from] poise_settings::SetupFieldChanged),
}

/// A rejected observation or sensor reading; the controller is unchanged and
/// takes the next one.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ObservationError {
    #[error("{what} has {got} entries, the robot has {expected}")]
    Size {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("{0} is not finite")]
    NonFinite(&'static str),
    #[error("{what} has norm {norm} (expected 1; Pinocchio order x, y, z, w)")]
    Quaternion { what: &'static str, norm: f64 },
    #[error("time {t} does not follow the last observation's {last}")]
    Time { t: f64, last: f64 },
}
