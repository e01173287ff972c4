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
    SteppingConfig, SteppingMpc, SteppingTimeline, Support, SupportOwner, ADAPTED_STEPS,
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
            ..SteppingConfig::default()
        })
    }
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

impl SteppingLipmController {
    /// One MPC per axis plan (x, then y if present), to run for `duration` seconds.
    pub fn new(axes: &[FootstepPlan], duration: f64, config: &SteppingLipmConfig) -> Result<Self, LipmError> {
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
                Ok(SteppingAxis {
                    mpc: SteppingMpc::new(mpc_config)?,
                    plan: plan.clone(),
                    moved: plan.clone(),
                    reach,
                    timeline: SteppingTimeline::with_capacity(params.n),
                    landed: plan.landed_at(0.0),
                    offsets: [0.0; ADAPTED_STEPS],
                    now: start,
                    cp_now: start.pref,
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
    /// the last call where the last tick put it (its first offset) and returns it.
    pub fn land(&mut self, t: f64) -> [Option<Landing>; 2] {
        let mut out = [None; 2];
        for (a, slot) in self.axes.iter_mut().zip(&mut out) {
            let now = a.plan.landed_at(t);
            if now > a.landed {
                // Feet skipped in one call (none at the MPC rate) land nominally.
                let offset = if now == a.landed + 1 { a.offsets[0] } else { 0.0 };
                a.plan.commit_step(now, offset);
                a.landed = now;
                a.offsets = [a.offsets[1] - offset, 0.0];
                *slot = Some(Landing { step: now, offset });
            }
        }
        out
    }

    /// One tick of `axis` at time t from its measurement. Allocation-free.
    pub fn step(&mut self, axis: usize, t: f64, m: &Measurement) -> Result<AxisCommand, StepError> {
        let (p, objective) = (self.params, self.objective);
        let a = &mut self.axes[axis];
        a.plan.stepping_into(t, p.dt, p.n, &a.reach, &mut a.timeline);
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
        let cmd = a.mpc.step(m, &a.timeline.preview_for(objective))?;
        a.offsets = cmd.offsets;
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
        Ok(AxisCommand {
            u0: cmd.u0,
            cop_rate_cmd: cmd.cop_rate,
            next_cop: cmd.next_cop,
            status: cmd.status,
            source: cmd.source,
            iterations: cmd.iterations,
            solve_time_us: cmd.solve_time.as_secs_f64() * 1e6,
            primal_residual: f64::NAN,
        })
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
}

#[cfg(test)]
mod tests {
    use super::*;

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
