//! The LIPM closed loop with adaptive footsteps (DESIGN §14, `run_stepping`): with no
//! push it walks the fixed-footstep walk; a push beyond the fixed footsteps' limit is
//! survived, every landing within the reach box; the world's support follows the
//! committed feet.

use poise_humanoid::{LipmConfig, SteppingLipmConfig};
use poise_mpc_core::{BackendKind, Formulation, Output, StepReach};
use poise_sim::{run, run_stepping, ConstraintMode, Disturbance, NoObserver, RunConfig, RunResult, Scenario, Scheme};

fn config(constraints: ConstraintMode) -> RunConfig {
    RunConfig::with_controller(LipmConfig {
        scheme: Scheme::Formulation(Formulation::D),
        objective: Output::Cop,
        constraints,
        backend: BackendKind::Riccati,
        ..LipmConfig::default()
    })
}

fn stepping(scenario: &Scenario, pushes: &[Disturbance], constraints: ConstraintMode) -> RunResult {
    run_stepping(
        scenario,
        pushes,
        &config(constraints),
        &SteppingLipmConfig::default(),
        &mut NoObserver,
        None,
    )
    .unwrap()
}

/// Soft rows: the fixed footsteps fall from `push`, adaptive ones survive it; the
/// adaptive run.
fn beyond_the_fixed_footsteps(scenario: &Scenario, push: &[Disturbance]) -> RunResult {
    let fixed = run(scenario, push, &config(ConstraintMode::Soft), &mut NoObserver, None).unwrap();
    assert!(
        !fixed.survived(),
        "fixed footsteps survived: the push is too weak for this test"
    );
    let adaptive = stepping(scenario, push, ConstraintMode::Soft);
    assert!(adaptive.survived(), "{:?}", adaptive.outcome);
    adaptive
}

#[test]
fn without_a_push_stepping_walks_the_fixed_walk() {
    let scenario = Scenario::walk_10s_2d();
    let adaptive = stepping(&scenario, &[], ConstraintMode::Hard);
    let fixed = run(&scenario, &[], &config(ConstraintMode::Hard), &mut NoObserver, None).unwrap();
    assert!(
        adaptive.survived() && fixed.survived(),
        "{:?} {:?}",
        adaptive.outcome,
        fixed.outcome
    );
    // Both axes land all 8 steps, each within 1 mm of its nominal place.
    assert_eq!(adaptive.landings.len(), 16, "{:?}", adaptive.landings);
    for l in &adaptive.landings {
        assert!(l.landing.offset.abs() <= 1e-3, "{l:?}");
    }
    for (a, f) in adaptive.axes.iter().zip(&fixed.axes) {
        let worst = a.x.iter().zip(&f.x).fold(0.0f64, |m, (a, f)| m.max((a - f).abs()));
        assert!(worst < 1e-4, "COM differs from the fixed walk by {worst:.2e} m");
    }
    assert!(fixed.landings.is_empty());
}

#[test]
fn a_push_beyond_the_fixed_limit_is_survived() {
    // Soft ZMP rows, 50 ms of 7.0 m/s² at 2.60 s (0.35 m/s): beyond the 6.54 m/s² the
    // fixed footsteps take (`poise bench-disturbance --qp sparse --constraints soft`).
    let scenario = Scenario::walk_10s();
    let push = [Disturbance::impulse(2.60, 7.0)];
    let adaptive = beyond_the_fixed_footsteps(&scenario, &push);
    // The plan moves the next step while the push lasts, but by the landing the
    // recovered COP fits the nominal foot: footsteps are adapted only while a support
    // side binds (`SteppingStructure`), so this push lands every foot where planned.
    let reach = StepReach::sagittal();
    assert_eq!(adaptive.landings.len(), 8);
    // Each step from the foot before it stays in the box (nominal step 0.2 m).
    for l in &adaptive.landings {
        assert!(l.landing.offset <= reach.max - 0.2 + 1e-9, "{l:?}");
        assert!(l.landing.offset >= reach.min - 0.2 - 1e-9, "{l:?}");
    }
    // The plant was judged on the support the committed feet make: the trace's last
    // support is the final stance moved by the sum of the offsets.
    let moved: f64 = adaptive.landings.iter().map(|l| l.landing.offset).sum();
    let last = adaptive.axes[0].pmax.last().copied().unwrap();
    assert!(
        (last - (1.6 + 0.12 + moved)).abs() < 1e-9,
        "final support edge {last} for offsets {moved}"
    );
}

/// A lateral push toward the swing foot's side that the fixed footsteps do not survive
/// moves that foot's landing outward, within the reach box.
#[test]
fn a_lateral_push_lands_the_next_foot_outward() {
    /// 10 ms of 20 m/s²: 0.2 m/s toward −y.
    const PUSH: f64 = 20.0;
    let scenario = Scenario::walk_10s_2d();
    // Single support on the left foot (+y) from 1.8 s; at 1.9 s a push toward −y, the
    // side of the right foot that lands at 2.4 s.
    let push = [
        Disturbance::None,
        Disturbance::Impulse {
            start: 1.9,
            duration: 0.01,
            accel: -PUSH,
        },
    ];
    let adaptive = beyond_the_fixed_footsteps(&scenario, &push);
    let y: Vec<_> = adaptive.landings.iter().filter(|l| l.axis == 1).collect();
    let next = y.iter().find(|l| l.time > 1.9).expect("a landing after the push");
    assert!(
        next.landing.offset < -0.02,
        "the next lateral step moved {:+.3} m",
        next.landing.offset
    );
    let reach = StepReach::lateral();
    // The right foot (nominal −0.1 m) landed at most `max` and at least `min` from the
    // left (at +0.1 m): the legs never cross.
    let width = 0.2 - next.landing.offset;
    assert!(next.time > 2.39 && next.time < 2.41, "{next:?}");
    assert!(
        width >= reach.min - 1e-9 && width <= reach.max + 1e-9,
        "feet {width:.3} m apart"
    );
}
