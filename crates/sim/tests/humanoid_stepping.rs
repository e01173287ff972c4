//! Footstep adaptation on G1 (DESIGN §14), closed loop on poise's plant: with no
//! push the adapted footsteps are the nominal plan's; a lateral push toward the swing
//! foot moves that foot's step outward, the foot lands where it was aimed, and every
//! step stays in its reachability box. (Whether the robot then survives is the
//! benchmark's to measure: see RESULTS.md.)

use poise_humanoid::StepAdaptation;
use poise_sim::humanoid::{run_walk, HumanoidScenario, NoWalkObserver, PelvisPush, WalkConfig, WalkResult};

fn walk(push: Option<PelvisPush>, stepping: bool) -> WalkResult {
    let mut scenario = HumanoidScenario::preset("g1-walk").unwrap().with_push(push);
    scenario.steps = 4;
    scenario.rest = 0.5;
    let mut config = WalkConfig::new(scenario);
    config.stepping = stepping.then(StepAdaptation::default);
    run_walk(&config, &mut NoWalkObserver).unwrap()
}

fn survived(result: WalkResult) -> WalkResult {
    assert!(result.survived(), "{:?}", result.outcome);
    result
}

#[test]
fn with_no_push_the_adapted_footsteps_are_the_nominal_ones() {
    let (fixed, adaptive) = (survived(walk(None, false)), survived(walk(None, true)));
    assert_eq!(fixed.landings.len(), adaptive.landings.len());
    assert_eq!(adaptive.landings.len(), 5);
    for (f, a) in fixed.landings.iter().zip(&adaptive.landings) {
        let d = (f.planned[0] - a.planned[0]).hypot(f.planned[1] - a.planned[1]);
        assert!(d < 1e-3, "landing at {:.2} s aimed {d} m off the nominal place", a.time);
    }
    // The QP's own offsets are 0 but for a few ticks (around touch-downs, where the
    // support sampling changes): none of them reached a foot.
    let offsets = &adaptive.trace.footstep_offsets;
    let moved = offsets
        .iter()
        .filter(|o| o.iter().flatten().any(|d| d.abs() > 5e-3))
        .count();
    assert!(
        moved * 20 < offsets.len(),
        "{moved} of {} MPC ticks moved a footstep with no push",
        offsets.len()
    );
    assert!(fixed.trace.footstep_offsets.is_empty());
}

#[test]
fn a_lateral_push_moves_the_next_step_outward_within_its_reach() {
    // 4.5 N·s toward +y at 2.6 s: step 3's single support on the right foot, the
    // left foot swinging (toward +y).
    let push = PelvisPush::impulse(4.5, 2.6, 0.1, true);
    let nominal = survived(walk(None, false));
    let adaptive = walk(Some(push), true);
    assert!(adaptive.landings.len() >= 3, "{:?}", adaptive.outcome);
    let step3 = |r: &WalkResult| r.landings[2];
    let (f, a) = (step3(&nominal), step3(&adaptive));
    assert_eq!(a.foot, 0, "step 3 is the left foot's");
    assert!(
        a.planned[1] > f.planned[1] + 0.05,
        "the left foot was aimed at y = {:.3} m, the nominal is {:.3} m",
        a.planned[1],
        f.planned[1]
    );
    // It landed where it was aimed (the swing was re-targeted, not only the plan).
    assert!(a.error < 0.02, "landed {:.3} m from its aim", a.error);
    // Each step from the other foot's place: x in [−0.25, 0.35] m, feet 0.10–0.40 m
    // apart laterally (the legs never cross), to the freeze's 0.1 mm.
    let reach = StepReach::default();
    for pair in adaptive.landings.windows(2) {
        let (from, to) = (pair[0].planned, pair[1].planned);
        let dx = to[0] - from[0];
        let width = (to[1] - from[1]).abs();
        let tol = 2e-4;
        assert!(
            dx >= reach.x.0 - tol && dx <= reach.x.1 + tol,
            "step of {dx} m along x at {:.2} s",
            pair[1].time
        );
        assert!(
            width >= reach.width.0 - tol && width <= reach.width.1 + tol,
            "feet {width} m apart at {:.2} s",
            pair[1].time
        );
        let left_of = if pair[1].foot == 0 {
            to[1] - from[1]
        } else {
            from[1] - to[1]
        };
        assert!(left_of > 0.0, "the legs crossed at {:.2} s", pair[1].time);
    }
}

/// The default reach of [`StepAdaptation`], as bounds on a step.
struct StepReach {
    x: (f64, f64),
    width: (f64, f64),
}

impl Default for StepReach {
    fn default() -> Self {
        let [x, y] = StepAdaptation::default().reach;
        Self {
            x: (x.min, x.max),
            width: (y.min, y.max),
        }
    }
}
