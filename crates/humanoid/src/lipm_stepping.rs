//! The LIPM controller with adaptive footsteps (DESIGN §14): one [`SteppingMpc`] per
//! horizontal axis over that axis's [`FootstepPlan`], which it edits as feet land.
//!
//! Each tick the plan's next horizon (references, support sides and their owners, the
//! two adapted steps' reach boxes) is written into preallocated buffers and the QP
//! chooses the jerk and the next two footsteps' offsets together. When a foot lands
//! ([`SteppingLipmController::land`], at the start of a tick) it is committed where
//! the last tick put it: the plan moves that foot and every later one by the offset,
//! so the references that follow are the nominal walk from where the foot is.
//!
//! Before a foot lands, the QP's tracking reference is that of the plan with the
//! previous tick's offsets applied ([`SteppingLipmConfig::reference_follows`]): the
//! QP's cost is time-invariant, so the reference cannot move with this tick's
//! offsets inside the QP, but one tick late it follows them, and the tracking cost no
//! longer pulls an adapted foot back to its nominal place. With no push the offsets
//! stay 0 and the reference is the nominal one.
//!
//! The axes are separable: each gets its own reach box ([`StepReach::sagittal`] on x,
//! [`StepReach::lateral`] on y, which keeps the legs from crossing) in a frame whose
//! heading the plan fixes; a turning gait rotates the frames before the axes are
//! split, so the two QPs stay independent.
//!
//! Allocation-free per tick once built.

use poise_mpc_core::{
    capture_point_back, ConstraintSet, FootstepPlan, Formulation, Measurement, Output, Params, StepError, StepReach,
    SteppingConfig, SteppingMpc, SteppingTimeline, Support, SupportOwner, TickProgress, ADAPTED_STEPS,
};

use crate::lipm::{AxisCommand, LipmConfig, LipmError};
use crate::scheme::{ConstraintMode, Scheme};

poise_settings::settings! {
    /// A footstep-adapting LIPM controller: the fixed-footstep controller's settings
    /// (its scheme must be a formulation with a COP state or output: C, D', D or E;
    /// the Riccati IPM solves every QP, whatever `backend` says), the cost of moving
    /// a footstep and each axis's reach. `Default`: D tracking the COP, W = 1, G1-sized
    /// reach boxes.
    #[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
    pub struct SteppingLipmConfig => LipmError {
        #[serde(flatten)]
        [setup] pub lipm: LipmConfig = LipmConfig::default(),
        /// W of ½ W δ² per adapted footstep (1/m², the tracking cost's units).
        [setup] pub step_weight: f64 = 1.0,
        /// W_c of ½ W_c (δ − δ_last)², the cost of moving a footstep from where the
        /// last tick put it (1/m²; 0: none).
        [setup] pub step_change_weight: f64 = 0.0,
        /// Reach of a step along x and along y.
        #[serde(skip)]
        [setup] pub reach: [StepReach; 2] = [StepReach::sagittal(), StepReach::lateral()],
        /// Track the reference of the plan moved by the last tick's offsets (module
        /// docs); `false`: the nominal plan's until a foot lands.
        pub reference_follows: bool = true,
        /// Hold every footstep at its nominal place (every support side on the
        /// fixed-foot row, no reach rows): the same controller and support sampling
        /// without adaptation, the control against which the benchmark measures what
        /// adaptation adds.
        pub pin_footsteps: bool = false,
    }
}

impl SteppingLipmConfig {
    /// The settings as each axis's [`SteppingMpc`] would check them.
    pub fn validate(&self) -> Result<(), LipmError> {
        Ok(self.mpc_config()?.validate()?)
    }

    /// The MPC of one axis.
    pub fn mpc_config(&self) -> Result<SteppingConfig, LipmError> {
        let lipm = &self.lipm;
        let Scheme::Formulation(formulation) = lipm.scheme else {
            return Err(LipmError::NoSteppingForm(lipm.scheme.label()));
        };
        if matches!(formulation, Formulation::A | Formulation::B) {
            return Err(LipmError::NoSteppingForm(formulation.label()));
        }
        let constraints = match lipm.constraints {
            ConstraintMode::Hard => ConstraintSet::ZmpAndRate,
            ConstraintMode::Soft => ConstraintSet::soft(),
        };
        Ok(SteppingConfig {
            formulation,
            params: lipm.params,
            objective: lipm.objective,
            pd_max: lipm.pd_max,
            constraints,
            step_weight: self.step_weight,
            step_change_weight: self.step_change_weight,
            ..SteppingConfig::default()
        })
    }
}

/// The next foot to land on one axis ([`SteppingLipmController::next_step`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NextStep {
    /// The plan's index of the foot.
    pub index: usize,
    /// Its nominal place (the plan's, with the landed feet's offsets), m.
    pub nominal: f64,
    /// Where the last tick put it: the nominal place plus the first offset, m.
    pub place: f64,
}

/// A foot committed where it landed.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Landing {
    /// The plan's index of the foot.
    pub step: usize,
    /// How far it landed from its nominal place, m.
    pub offset: f64,
}

struct SteppingAxis {
    mpc: SteppingMpc,
    plan: FootstepPlan,
    /// `plan` with the last tick's offsets applied, for the reference.
    moved: FootstepPlan,
    reach: StepReach,
    timeline: SteppingTimeline,
    /// The last foot committed (the plan's index).
    landed: usize,
    /// The adapted offsets of the last tick.
    offsets: [f64; ADAPTED_STEPS],
    /// The references at the last tick's own time.
    now: Support,
    cp_now: f64,
    /// The next step's offset, held there until it lands
    /// ([`SteppingLipmController::freeze_next_step`]).
    frozen: Option<f64>,
    /// The last landed foot when the tick in progress began.
    landed_at_begin: usize,
}

/// The footstep-adapting MPC of every axis of a walk; see the module docs.
pub struct SteppingLipmController {
    axes: Vec<SteppingAxis>,
    objective: Output,
    params: Params,
    reference_follows: bool,
    pin_footsteps: bool,
    ticks: usize,
}

impl SteppingAxis {
    /// The finished tick's offsets become the axis's, unless a foot landed while it
    /// ran: its offsets then count from the old foot, and the landing's shifted
    /// offsets stand.
    fn take_offsets(&mut self) {
        if self.landed == self.landed_at_begin {
            self.offsets = self.mpc.command().offsets;
        }
    }
}

impl SteppingLipmController {
    /// One MPC per axis plan (x, then y if present), to run for `duration` seconds.
    pub fn new(axes: &[FootstepPlan], duration: f64, config: &SteppingLipmConfig) -> Result<Self, LipmError> {
        Self::with_capacity(axes, duration, 0, config)
    }

    /// [`SteppingLipmController::new`], with room for plans of up to `positions` feet
    /// ([`SteppingLipmController::replan`] then allocates nothing).
    pub fn with_capacity(
        axes: &[FootstepPlan],
        duration: f64,
        positions: usize,
        config: &SteppingLipmConfig,
    ) -> Result<Self, LipmError> {
        if !(duration.is_finite() && duration > 0.0) {
            return Err(LipmError::BadDuration(duration));
        }
        if !(1..=2).contains(&axes.len()) {
            return Err(LipmError::AxisCount(axes.len()));
        }
        let mpc_config = config.mpc_config()?;
        let params = config.lipm.params;
        let axes = axes
            .iter()
            .zip(config.reach)
            .map(|(plan, reach)| {
                plan.validate()?;
                let start = plan.support_at(0.0);
                // `clone` keeps no spare room: reserve it in each copy.
                let with_room = || {
                    let mut p = plan.clone();
                    p.positions.reserve(positions.saturating_sub(p.positions.len()));
                    p
                };
                Ok(SteppingAxis {
                    mpc: SteppingMpc::new(mpc_config)?,
                    plan: with_room(),
                    moved: with_room(),
                    reach,
                    timeline: SteppingTimeline::with_capacity(params.n),
                    landed: plan.landed_at(0.0),
                    offsets: [0.0; ADAPTED_STEPS],
                    now: start,
                    cp_now: start.pref,
                    frozen: None,
                    landed_at_begin: 0,
                })
            })
            .collect::<Result<Vec<_>, LipmError>>()?;
        Ok(Self {
            axes,
            objective: config.lipm.objective,
            params,
            reference_follows: config.reference_follows,
            pin_footsteps: config.pin_footsteps,
            ticks: (duration / params.dt).round() as usize,
        })
    }

    pub fn axis_count(&self) -> usize {
        self.axes.len()
    }

    /// Ticks in the run (duration / T).
    pub fn ticks(&self) -> usize {
        self.ticks
    }

    /// `axis`'s plan as it stands: the nominal walk with the landed feet where they
    /// landed.
    pub fn plan(&self, axis: usize) -> &FootstepPlan {
        &self.axes[axis].plan
    }

    /// At time t, before the tick: commits on each axis the foot that has landed since
    /// the last call where the last tick put it (its first offset), or where it was
    /// held ([`SteppingLipmController::freeze_next_step`]), and returns it.
    pub fn land(&mut self, t: f64) -> [Option<Landing>; 2] {
        let mut out = [None; 2];
        for (a, slot) in self.axes.iter_mut().zip(&mut out) {
            let now = a.plan.landed_at(t);
            if now > a.landed {
                // Feet skipped in one call (none at the MPC rate) land nominally.
                let offset = if now == a.landed + 1 {
                    a.frozen.unwrap_or(a.offsets[0])
                } else {
                    0.0
                };
                a.plan.commit_step(now, offset);
                a.landed = now;
                a.offsets = [a.offsets[1] - offset, 0.0];
                a.frozen = None;
                *slot = Some(Landing { step: now, offset });
            }
        }
        out
    }

    /// One tick of `axis` at time t from its measurement. Allocation-free.
    pub fn step(&mut self, axis: usize, t: f64, m: &Measurement) -> Result<AxisCommand, StepError> {
        let mut progress = self.begin(axis, t, m, u32::MAX)?;
        while progress == TickProgress::Running {
            progress = self.advance(axis, u32::MAX);
        }
        Ok(self.command(axis))
    }

    /// Starts `axis`'s tick at time t with at most `max_iterations` solver iterations
    /// now; [`SteppingLipmController::advance`] continues it. Allocation-free.
    pub fn begin(
        &mut self,
        axis: usize,
        t: f64,
        m: &Measurement,
        max_iterations: u32,
    ) -> Result<TickProgress, StepError> {
        let (p, objective) = (self.params, self.objective);
        let a = &mut self.axes[axis];
        a.plan.stepping_into(t, p.dt, p.n, &a.reach, &mut a.timeline);
        // The change cost's anchor: the last tick's offsets (shifted at a landing).
        a.timeline.anchor = a.offsets;
        if let (Some(f), Some((lo, hi))) = (a.frozen, a.timeline.reach[0]) {
            // The foot is committed to its place: δ₁ held there (a box of ± 0.1 mm,
            // inside the reach box the offset came from).
            let f = f.clamp(lo, hi);
            a.timeline.reach[0] = Some((f - Self::FROZEN_TOLERANCE, f + Self::FROZEN_TOLERANCE));
        }
        if self.pin_footsteps {
            // Every side on the fixed-foot row and no reach rows: the offsets enter no
            // constraint, W holds them at 0, and the QP is the fixed-footstep one.
            a.timeline.reach = [None; ADAPTED_STEPS];
            for owner in a
                .timeline
                .lower_owner
                .iter_mut()
                .chain(a.timeline.upper_owner.iter_mut())
            {
                *owner = SupportOwner::Fixed;
            }
        }
        let reference_plan = if self.reference_follows && a.offsets != [0.0; ADAPTED_STEPS] {
            // Same length as `plan`: copies, no allocation.
            a.moved.positions.copy_from_slice(&a.plan.positions);
            a.moved.final_stance = a.plan.final_stance;
            a.moved.commit_step(a.landed + 1, a.offsets[0]);
            a.moved.commit_step(a.landed + 2, a.offsets[1] - a.offsets[0]);
            for (i, pref) in a.timeline.pref.iter_mut().enumerate() {
                *pref = a.moved.support_at(t + (i + 1) as f64 * p.dt).pref;
            }
            &a.moved
        } else {
            &a.plan
        };
        if objective == Output::Cp {
            reference_plan.cp_reference_into(t, p.dt, p.n, p.omega(), &mut a.timeline);
        }
        let pref_now = reference_plan.support_at(t).pref;
        let progress = a.mpc.begin(m, &a.timeline.preview_for(objective), max_iterations)?;
        a.landed_at_begin = a.landed;
        a.now = Support {
            pref: pref_now,
            ..a.plan.support_at(t)
        };
        a.cp_now = match objective {
            // One step of the backward recursion from stage 1 to the tick itself.
            Output::Cp => {
                let (w, h) = (p.omega(), p.dt);
                let (now, next) = (a.now.pref, a.timeline.pref[0]);
                capture_point_back(now, next, a.timeline.cp_ref[0], w, h, (-w * h).exp())
            }
            _ => f64::NAN,
        };
        if progress == TickProgress::Ready {
            a.take_offsets();
        }
        Ok(progress)
    }

    /// Continues `axis`'s tick for at most `max_iterations` solver iterations.
    pub fn advance(&mut self, axis: usize, max_iterations: u32) -> TickProgress {
        let a = &mut self.axes[axis];
        let was_running = a.mpc.in_progress();
        let progress = a.mpc.advance(max_iterations);
        if was_running && progress == TickProgress::Ready {
            a.take_offsets();
        }
        progress
    }

    /// Whether `axis` has a tick in progress.
    pub fn in_progress(&self, axis: usize) -> bool {
        self.axes[axis].mpc.in_progress()
    }

    /// The command of `axis`'s last finished tick.
    pub fn command(&self, axis: usize) -> AxisCommand {
        let cmd = self.axes[axis].mpc.command();
        AxisCommand {
            u0: cmd.u0,
            cop_rate_cmd: cmd.cop_rate,
            next_cop: cmd.next_cop,
            status: cmd.status,
            source: cmd.source,
            iterations: cmd.iterations,
            solve_time_us: cmd.solve_time.as_secs_f64() * 1e6,
            primal_residual: f64::NAN,
        }
    }

    /// `axis`'s references at its last tick: the plan's support, the tracked COP
    /// reference and, for a CP objective, the CP reference (NaN otherwise).
    pub fn reference(&self, axis: usize) -> (Support, f64) {
        let a = &self.axes[axis];
        (a.now, a.cp_now)
    }

    /// The offsets of `axis`'s next two footsteps from the last tick, m.
    pub fn offsets(&self, axis: usize) -> [f64; ADAPTED_STEPS] {
        self.axes[axis].offsets
    }

    /// The COP predicted by `axis`'s last tick over the horizon.
    pub fn predicted_cop(&self, axis: usize) -> &[f64] {
        self.axes[axis].mpc.command().predicted_cop
    }

    /// The COM position predicted by `axis`'s last tick over the horizon.
    pub fn predicted_com(&self, axis: usize) -> &[f64] {
        self.axes[axis].mpc.command().predicted_com
    }

    /// The next foot to land on `axis`; `None` after the last one.
    pub fn next_step(&self, axis: usize) -> Option<NextStep> {
        let a = &self.axes[axis];
        let index = a.landed + 1;
        a.plan.positions.get(index).map(|&nominal| NextStep {
            index,
            nominal,
            place: nominal + a.offsets[0],
        })
    }

    /// Holds the next foot's offset on `axis` at `offset` from the next tick until
    /// it lands: the robot can no longer move the foot (its swing is too far
    /// along), so the QP must plan with the place it will land on. The hold is
    /// released by [`SteppingLipmController::land`].
    pub fn freeze_next_step(&mut self, axis: usize, offset: f64) {
        if offset.is_finite() {
            self.axes[axis].frozen = Some(offset);
        }
    }

    /// Whether `axis`'s next foot is held ([`SteppingLipmController::freeze_next_step`]).
    pub fn next_step_frozen(&self, axis: usize) -> bool {
        self.axes[axis].frozen.is_some()
    }

    /// Half the width of the box a frozen offset is held in, m.
    pub const FROZEN_TOLERANCE: f64 = 1e-4;

    /// Replaces every axis's plan between ticks (one per axis, as built; its time 0
    /// is the caller's): no foot landed, no offsets, no holds. Allocates nothing when
    /// each plan has no more feet than the one it replaces had room for.
    pub fn replan(&mut self, axes: &[FootstepPlan]) -> Result<(), LipmError> {
        if axes.len() != self.axes.len() {
            return Err(LipmError::AxisCount(axes.len()));
        }
        for plan in axes {
            plan.validate()?;
        }
        for (a, plan) in self.axes.iter_mut().zip(axes) {
            a.plan.assign(plan);
            a.moved.assign(plan);
            a.landed = plan.landed_at(0.0);
            a.offsets = [0.0; ADAPTED_STEPS];
            a.frozen = None;
            a.now = plan.support_at(0.0);
            a.cp_now = a.now.pref;
            a.mpc.reset();
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn controller() -> SteppingLipmController {
        let config = SteppingLipmConfig {
            lipm: LipmConfig {
                constraints: ConstraintMode::Soft,
                ..LipmConfig::default()
            },
            ..SteppingLipmConfig::default()
        };
        SteppingLipmController::new(&[FootstepPlan::walk_10s()], 10.0, &config).unwrap()
    }

    /// A frozen next step is held at its offset by the QP and committed there when it
    /// lands, whatever the last tick would have chosen.
    #[test]
    fn a_frozen_step_is_held_and_committed_where_it_was_frozen() {
        let mut c = controller();
        // walk-10s: step 1 swings 1.0–1.6 s, lands at 1.6 s (plan index 1).
        let t = 1.3;
        let next = c.next_step(0).unwrap();
        assert_eq!(next.index, 1);
        let nominal = next.nominal;
        assert_eq!(nominal, c.plan(0).positions[1]);
        // A forward push: the COM ahead of and faster than the plan's.
        let pushed = Measurement {
            x: 0.1,
            xd: 0.6,
            xdd: 0.0,
            p: 0.05,
        };
        c.step(0, t, &pushed).unwrap();
        let free = c.offsets(0)[0];
        assert!(free > 0.01, "the push moved the next step by {free} m");
        c.freeze_next_step(0, 0.02);
        assert!(c.next_step_frozen(0));
        c.step(0, t + 0.01, &pushed).unwrap();
        let held = c.offsets(0)[0];
        assert!(
            (held - 0.02).abs() <= SteppingLipmController::FROZEN_TOLERANCE + 1e-9,
            "{held}"
        );
        let landing = c.land(1.6)[0].unwrap();
        assert_eq!(landing.step, 1);
        // Where it was held, not where the last QP left it within the hold's box.
        assert_eq!(landing.offset, 0.02);
        assert!((c.plan(0).positions[1] - nominal - landing.offset).abs() < 1e-12);
        assert!(!c.next_step_frozen(0), "the hold ends with the landing");
    }

    /// A re-plan with no more feet than the room reserved takes the new plan whole:
    /// no landing, no offsets, no hold.
    #[test]
    fn a_replan_starts_the_new_plan_fresh() {
        let plan = FootstepPlan::walk_10s();
        let config = SteppingLipmConfig::default();
        let mut c = SteppingLipmController::with_capacity(std::slice::from_ref(&plan), 10.0, 20, &config).unwrap();
        c.freeze_next_step(0, 0.03);
        let shorter = FootstepPlan::straight(3, 0.1);
        c.replan(std::slice::from_ref(&shorter)).unwrap();
        assert_eq!(c.plan(0), &shorter);
        assert!(!c.next_step_frozen(0));
        assert_eq!(c.offsets(0), [0.0; ADAPTED_STEPS]);
        assert!(matches!(
            c.replan(&[shorter.clone(), shorter]),
            Err(LipmError::AxisCount(2))
        ));
    }

    #[test]
    fn schemes_without_a_cop_state_are_refused() {
        for scheme in [
            Scheme::EClip,
            Scheme::Formulation(Formulation::A),
            Scheme::Formulation(Formulation::B),
        ] {
            let config = SteppingLipmConfig {
                lipm: LipmConfig {
                    scheme,
                    ..LipmConfig::default()
                },
                ..SteppingLipmConfig::default()
            };
            let e = SteppingLipmController::new(&[FootstepPlan::walk_10s()], 10.0, &config);
            assert!(matches!(e, Err(LipmError::NoSteppingForm(_))), "{scheme:?}");
        }
    }
}
