//! A walk's timing and its per-axis MPC references: from a footstep list to one
//! [`FootstepPlan`] (COP reference and support polygon over time, DESIGN §5) per
//! horizontal axis. The LIPM benchmark's `walk-10s` scenarios and the humanoid gait
//! build their references here, so both walk the same way.

use poise_mpc_core::{ConfigError, FootstepPlan, Stance};

/// Timing of a walk; the same for every step.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepTiming {
    /// Double support on the initial feet before the first step, s.
    pub initial_double_support: f64,
    pub single_support: f64,
    pub double_support: f64,
    /// The last part of the initial double support in which the COP reference ramps
    /// onto the first stance foot, s (0: it jumps there when the first single support
    /// begins, as in walk-10s). A robot whose feet are far apart next to its COP-rate
    /// limit needs the ramp: G1's COP must cross 9 cm into a 5 cm wide sole.
    #[serde(default)]
    pub weight_shift: f64,
}

impl Default for StepTiming {
    /// walk-10s: 1 s, then 0.6 s single and 0.2 s double support per step, no ramp.
    fn default() -> Self {
        Self {
            initial_double_support: 1.0,
            single_support: 0.6,
            double_support: 0.2,
            weight_shift: 0.0,
        }
    }
}

/// The per-axis references of a 2-D walk from a footstep list, for axis-aligned
/// rectangular feet: one [`FootstepPlan`] for x, one for y.
///
/// The robot starts in double support on `initial_feet` (the first one is the
/// first stance foot), then for each of `steps` it stands on the current foot
/// for `single_support` while the other swings, and shifts its weight onto the
/// new foot during `double_support` (the COP reference ramps between the foot
/// centres, the SP is the hull of both feet). After the last step the trailing
/// foot closes beside the last one at once (walk-10s's simplification: the
/// robot "stands at c_8"), so the final stance is the hull of the last foot and
/// the trailing foot moved to the last foot's x.
pub fn axis_plans(
    initial_feet: [[f64; 2]; 2],
    steps: &[[f64; 2]],
    timing: StepTiming,
    foot_half_size: [f64; 2],
) -> Result<Vec<FootstepPlan>, ConfigError> {
    let mut plans = [empty_plan(steps.len() + 1), empty_plan(steps.len() + 1)];
    axis_plans_into(initial_feet, steps, timing, foot_half_size, &mut plans)?;
    Ok(plans.into())
}

/// A plan with room for `positions` stance feet, to fill with [`axis_plans_into`].
pub fn empty_plan(positions: usize) -> FootstepPlan {
    FootstepPlan {
        positions: Vec::with_capacity(positions),
        initial_double_support: 0.0,
        single_support: 0.0,
        double_support: 0.0,
        foot_half_length: 0.0,
        initial_stance: None,
        initial_shift: 0.0,
        final_stance: None,
    }
}

/// [`axis_plans`] into `out` (x, then y), reusing each plan's `positions`: no
/// allocation when they have room for `steps.len() + 1` feet.
pub fn axis_plans_into(
    initial_feet: [[f64; 2]; 2],
    steps: &[[f64; 2]],
    timing: StepTiming,
    foot_half_size: [f64; 2],
    out: &mut [FootstepPlan; 2],
) -> Result<(), ConfigError> {
    let stance_foot = |i: usize| if i == 0 { initial_feet[0] } else { steps[i - 1] };
    let last = stance_foot(steps.len());
    let trailing = if steps.is_empty() {
        initial_feet[1]
    } else {
        stance_foot(steps.len() - 1)
    };
    // The trailing foot closes beside the last one: same x, its own y.
    let closed = [last[0], trailing[1]];
    let hull = |a: [f64; 2], b: [f64; 2], axis: usize| {
        let h = foot_half_size[axis];
        let (lo, hi) = (a[axis].min(b[axis]), a[axis].max(b[axis]));
        Stance {
            pref: 0.5 * (a[axis] + b[axis]),
            pmin: lo - h,
            pmax: hi + h,
        }
    };
    for (axis, plan) in out.iter_mut().enumerate() {
        plan.positions.clear();
        plan.positions.extend((0..=steps.len()).map(|i| stance_foot(i)[axis]));
        plan.initial_double_support = timing.initial_double_support;
        plan.single_support = timing.single_support;
        plan.double_support = timing.double_support;
        plan.foot_half_length = foot_half_size[axis];
        plan.initial_stance = Some(hull(initial_feet[0], initial_feet[1], axis));
        // Standing (no steps): the reference stays between the feet, with no weight
        // shift onto a first stance foot that never lifts.
        plan.initial_shift = if steps.is_empty() { 0.0 } else { timing.weight_shift };
        plan.final_stance = Some(hull(last, closed, axis));
        plan.validate()?;
    }
    Ok(())
}
