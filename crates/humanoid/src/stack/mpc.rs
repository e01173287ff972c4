//! The stack's per-axis MPC: the fixed-footstep [`LipmController`] or the
//! footstep-adapting [`SteppingLipmController`] (DESIGN §14). One interface, so the
//! stack's scheduling (QPs spread over WBC ticks, one axis at a time) is the same
//! for both.

use poise_mpc_core::{FootstepPlan, Measurement, StepError, StepReach, TickProgress};

use crate::lipm::{AxisCommand, LipmConfig, LipmController, LipmError};
use crate::lipm_stepping::{Landing, SteppingLipmConfig, SteppingLipmController};

/// Footstep adaptation in the humanoid stack (DESIGN §14): the MPC chooses the next
/// two footsteps, and the swing foot is re-targeted to the first of them until too
/// little of its swing is left, when the MPC is told the foot's place is final.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct StepAdaptation {
    /// W of ½ W δ² per adapted footstep (1/m², the tracking cost's units).
    pub step_weight: f64,
    /// W_c of ½ W_c (δ − δ_last)², the cost of moving a footstep from where the
    /// last MPC tick put it (1/m²). Without it the footstep QP's answer on G1 flips
    /// between 0 and its reach box's edge from one tick to the next (the exact-L1
    /// support rows meet a measured COP that alternates by 1–2 cm between ticks);
    /// with it a footstep moves when the push keeps asking for it.
    pub change_weight: f64,
    /// Reach of a step along x and along y, sole centre to sole centre.
    pub reach: [StepReach; 2],
    /// The least horizontal swing motion a re-target leaves the leg, s. Later the
    /// foot lands where it is aimed, and the MPC plans with that place.
    pub min_swing_remaining: f64,
    /// The smallest offset the swing foot follows, m: below it the foot is aimed at
    /// its nominal place. On G1 the lateral COP command alternates between two
    /// values from one MPC tick to the next in single support, and the footstep QP
    /// answers with offsets of up to 5 cm (W = 3000) that the next tick takes back;
    /// a swing foot that followed them would land centimetres off its plan with no
    /// push at all. A push moves the footstep by far more.
    pub aim_threshold: f64,
    /// Track the plan moved by the last tick's offsets
    /// ([`SteppingLipmConfig::reference_follows`]). Off by default here: the COP
    /// reference then stays on the nominal feet and anchors the offsets, which the
    /// support rows alone leave free wherever the moved supports still hold the
    /// reference; with it on, G1's footsteps drifted 3–22 cm off the plan in
    /// unpushed walks for W from 1 to 30.
    pub reference_follows: bool,
}

impl Default for StepAdaptation {
    /// W = 1000, W_c = 1000, G1-sized reach boxes ([`StepReach::sagittal`],
    /// [`StepReach::lateral`]), 0.1 s, 2 cm, the nominal reference: a footstep
    /// moves when the soft support rows would otherwise be violated, not to trim
    /// the tracking cost, and stays moved while they would.
    fn default() -> Self {
        Self {
            step_weight: 1000.0,
            change_weight: 1000.0,
            reach: [StepReach::sagittal(), StepReach::lateral()],
            min_swing_remaining: 0.1,
            aim_threshold: 0.02,
            reference_follows: false,
        }
    }
}

impl StepAdaptation {
    /// The setting that is not finite and positive, with its value.
    pub fn bad_setting(&self) -> Option<(&'static str, f64)> {
        let reach_ok = self
            .reach
            .iter()
            .all(|r| r.min.is_finite() && r.max.is_finite() && r.min <= r.max);
        if !reach_ok {
            return Some(("stepping.reach", f64::NAN));
        }
        if !(self.aim_threshold.is_finite() && self.aim_threshold >= 0.0) {
            return Some(("stepping.aim_threshold", self.aim_threshold));
        }
        if !(self.change_weight.is_finite() && self.change_weight >= 0.0) {
            return Some(("stepping.change_weight", self.change_weight));
        }
        [
            ("stepping.step_weight", self.step_weight),
            ("stepping.min_swing_remaining", self.min_swing_remaining),
        ]
        .into_iter()
        .find(|(_, v)| !(v.is_finite() && *v > 0.0))
    }
}

pub(super) enum StackMpc {
    Fixed(LipmController),
    Stepping {
        controller: SteppingLipmController,
        /// How the swing feet follow the footsteps (the stack's part of the settings).
        adaptation: StepAdaptation,
        clock: PlanClock,
    },
}

/// The footstep-adapting plan's time at an MPC tick: the tick of the plan's time 0,
/// T, and how far early touch-downs have moved the plan ahead
/// ([`StackMpc::advance_plan`]), s.
#[derive(Debug, Clone, Copy)]
pub(super) struct PlanClock {
    origin: usize,
    dt: f64,
    advanced: f64,
}

impl PlanClock {
    /// The plan time of MPC tick k, s.
    fn time(&self, k: usize) -> f64 {
        k.saturating_sub(self.origin) as f64 * self.dt + self.advanced
    }
}

impl StackMpc {
    /// The MPC of `plans` (x, y) under `config`, adapting footsteps when `stepping`
    /// says so, with room for re-plans of `capacity` seconds and `positions` feet.
    pub(super) fn new(
        plans: &[FootstepPlan; 2],
        duration: f64,
        capacity: f64,
        positions: usize,
        config: &LipmConfig,
        stepping: Option<&StepAdaptation>,
    ) -> Result<Self, LipmError> {
        let Some(stepping) = stepping else {
            return Ok(Self::Fixed(LipmController::with_capacity(
                plans, duration, capacity, config,
            )?));
        };
        let config = SteppingLipmConfig {
            lipm: *config,
            step_weight: stepping.step_weight,
            step_change_weight: stepping.change_weight,
            reach: stepping.reach,
            reference_follows: stepping.reference_follows,
            ..SteppingLipmConfig::default()
        };
        Ok(Self::Stepping {
            controller: SteppingLipmController::with_capacity(plans, duration, positions, &config)?,
            adaptation: *stepping,
            clock: PlanClock {
                origin: 0,
                dt: config.lipm.params.dt,
                advanced: 0.0,
            },
        })
    }

    /// The footstep-adapting controller, if this is one.
    pub(super) fn stepping(&self) -> Option<&SteppingLipmController> {
        match self {
            Self::Stepping { controller, .. } => Some(controller),
            Self::Fixed(_) => None,
        }
    }

    /// The footstep-adapting controller and its settings, if this is one.
    pub(super) fn stepping_mut(&mut self) -> Option<(&mut SteppingLipmController, &StepAdaptation)> {
        match self {
            Self::Stepping {
                controller, adaptation, ..
            } => Some((controller, adaptation)),
            Self::Fixed(_) => None,
        }
    }

    /// Moves the footstep-adapting plan `by` seconds ahead (a foot landed that much
    /// early); the fixed plan keeps its time.
    pub(super) fn advance_plan(&mut self, by: f64) {
        if let Self::Stepping { clock, .. } = self {
            clock.advanced += by;
        }
    }

    /// Commits the feet that have landed by MPC tick k (footstep adaptation only).
    pub(super) fn land(&mut self, k: usize) -> [Option<Landing>; 2] {
        match self {
            Self::Stepping { controller, clock, .. } => controller.land(clock.time(k)),
            Self::Fixed(_) => [None; 2],
        }
    }

    /// Starts MPC tick k of `axis` with at most `max_iterations` solver iterations now.
    pub(super) fn begin(
        &mut self,
        axis: usize,
        k: usize,
        m: &Measurement,
        max_iterations: u32,
    ) -> Result<TickProgress, StepError> {
        match self {
            Self::Fixed(c) => c.begin(axis, k, m, max_iterations),
            Self::Stepping { controller, clock, .. } => controller.begin(axis, clock.time(k), m, max_iterations),
        }
    }

    pub(super) fn advance(&mut self, axis: usize, max_iterations: u32) -> TickProgress {
        match self {
            Self::Fixed(c) => c.advance(axis, max_iterations),
            Self::Stepping { controller, .. } => controller.advance(axis, max_iterations),
        }
    }

    pub(super) fn command(&self, axis: usize) -> Option<AxisCommand> {
        match self {
            Self::Fixed(c) => c.command(axis),
            // Read by the stack only once a tick it began is ready.
            Self::Stepping { controller, .. } => (!controller.in_progress(axis)).then(|| controller.command(axis)),
        }
    }

    pub(super) fn predicted_com(&self, axis: usize) -> &[f64] {
        match self {
            Self::Fixed(c) => c.predicted_com(axis),
            Self::Stepping { controller, .. } => controller.predicted_com(axis),
        }
    }

    /// `[pmin, pmax, pref]` of `axis` at MPC tick k.
    pub(super) fn support_at(&self, axis: usize, k: usize) -> [f64; 3] {
        match self {
            Self::Fixed(c) => {
                let tl = c.timeline(axis);
                let i = k.saturating_sub(c.origin()).min(tl.len().saturating_sub(1));
                [tl.pmin[i], tl.pmax[i], tl.pref[i]]
            }
            Self::Stepping { controller, clock, .. } => {
                let s = controller.plan(axis).support_at(clock.time(k));
                [s.pmin, s.pmax, s.pref]
            }
        }
    }

    /// New references between ticks, their time 0 at MPC tick `origin`.
    pub(super) fn replan(&mut self, plans: &[FootstepPlan; 2], duration: f64, origin: usize) -> Result<(), LipmError> {
        match self {
            Self::Fixed(c) => c.replan(plans, duration, origin),
            Self::Stepping { controller, clock, .. } => {
                controller.replan(plans)?;
                clock.origin = origin;
                clock.advanced = 0.0;
                Ok(())
            }
        }
    }
}
