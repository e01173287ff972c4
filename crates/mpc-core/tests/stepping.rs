//! The footstep-adapting MPC (DESIGN §14): the Riccati IPM's optimum of the stepping
//! QP against Clarabel's; with no push the footsteps stay nominal; a lateral push moves
//! the next step outward; a footstep never leaves its reachability box; a push that
//! makes the fixed-footstep QP infeasible is one the stepping QP solves; the tick
//! allocates nothing.

use nalgebra::{DMatrix, Matrix4, Vector4};
use poise_mpc_core::{
    ClarabelSettings, ClarabelSparse, ConstraintSet, FootstepPlan, Formulation, LipmModel, Measurement, Mpc, MpcConfig,
    OcpQp, Output, Params, Preview, QpBackend, RiccatiIpm, Stance, StepReach, SteppingConfig, SteppingMpc,
    SteppingStructure, SteppingTimeline, SupportOwner,
};

#[global_allocator]
static ALLOCATOR: poise_test_support::CountingAllocator = poise_test_support::CountingAllocator;
use poise_test_support::{allocations_in, assert_the_counter_counts};

/// Foot half-width and half-step width of the lateral axis, m.
const HALF_WIDTH: f64 = 0.05;
const HALF_STEP_WIDTH: f64 = 0.1;

/// A lateral plan of `steps` steps: both feet down, the weight onto the left foot
/// (+y) first, then alternating, and both feet down again at the end.
fn lateral_plan(steps: usize) -> FootstepPlan {
    let both = Stance {
        pref: 0.0,
        pmin: -HALF_STEP_WIDTH - HALF_WIDTH,
        pmax: HALF_STEP_WIDTH + HALF_WIDTH,
    };
    FootstepPlan {
        positions: (0..=steps)
            .map(|j| if j % 2 == 0 { HALF_STEP_WIDTH } else { -HALF_STEP_WIDTH })
            .collect(),
        foot_half_length: HALF_WIDTH,
        initial_stance: Some(both),
        initial_shift: 0.4,
        final_stance: Some(both),
        ..FootstepPlan::straight(steps, 0.0)
    }
}

/// Formulation D's own dynamics as the plant, pushed by velocity impulses.
struct Plant {
    ad: Matrix4<f64>,
    bd: Vector4<f64>,
    x: Vector4<f64>,
}

impl Plant {
    fn new(params: &Params) -> Self {
        let model = LipmModel::new(Formulation::D, params).unwrap();
        Self {
            ad: Matrix4::from_iterator(model.ad.iter().copied()),
            bd: Vector4::from_iterator(model.bd.iter().copied()),
            x: Vector4::zeros(),
        }
    }

    fn measure(&self) -> Measurement {
        Measurement {
            x: self.x[0],
            xd: self.x[1],
            xdd: self.x[2],
            p: self.x[3],
        }
    }

    fn step(&mut self, jerk: f64) {
        self.x = self.ad * self.x + self.bd * jerk;
    }
}

/// What a closed loop saw: per tick the offsets, the reach boxes and whether the step
/// was in the horizon; the offsets committed at each landing; the worst ZMP violation.
#[derive(Default)]
struct Run {
    offsets: Vec<[f64; 2]>,
    reach: Vec<[Option<(f64, f64)>; 2]>,
    committed: Vec<(usize, f64)>,
    worst_violation: f64,
}

/// Walks `plan` with the stepping MPC from rest at its first COP reference, a velocity
/// impulse `push` (m/s) at tick `push_tick`; each landed foot is committed where the
/// MPC last put it.
fn walk(mut plan: FootstepPlan, config: SteppingConfig, ticks: usize, push: Option<(usize, f64)>) -> Run {
    let params = config.params;
    let n = params.n;
    let mut mpc = SteppingMpc::new(config).unwrap();
    let mut plant = Plant::new(&params);
    plant.x[0] = plan.support_at(0.0).pref;
    plant.x[3] = plant.x[0];
    let reach = StepReach::lateral();
    let mut timeline = SteppingTimeline::with_capacity(n);
    let mut run = Run::default();
    let mut landed = 0;
    let mut last_offsets = [0.0; 2];
    for k in 0..ticks {
        let t = k as f64 * params.dt;
        let now = plan.landed_at(t);
        if now > landed {
            plan.commit_step(now, last_offsets[0]);
            run.committed.push((now, last_offsets[0]));
            landed = now;
        }
        if let Some((at, dv)) = push {
            if k == at {
                plant.x[1] += dv;
            }
        }
        plan.stepping_into(t, params.dt, n, &reach, &mut timeline);
        let cmd = mpc.step(&plant.measure(), &timeline.preview()).unwrap();
        assert!(cmd.status.is_optimal(), "tick {k}: {:?}", cmd.status);
        last_offsets = cmd.offsets;
        run.offsets.push(cmd.offsets);
        run.reach.push(timeline.reach);
        plant.step(cmd.u0);
        let s = plan.support_at(t + params.dt);
        let p = plant.x[3];
        run.worst_violation = run.worst_violation.max(s.pmin - p).max(p - s.pmax);
    }
    run
}

#[test]
fn without_a_push_the_footsteps_are_the_nominal_ones() {
    let config = SteppingConfig::default();
    let run = walk(lateral_plan(6), config, 700, None);
    let worst = run.offsets.iter().flatten().fold(0.0f64, |m, d| m.max(d.abs()));
    assert!(worst <= 1e-3, "offsets up to {worst:.2e} m without a push");
    assert!(
        run.worst_violation <= 1e-6,
        "COP outside the support by {:.2e}",
        run.worst_violation
    );
}

/// Standing on the left foot, pushed toward the right (−y, the swing side): the right
/// foot lands further right than planned, and the loop keeps its COP in the support.
#[test]
fn a_lateral_push_moves_the_next_step_outward() {
    let config = SteppingConfig::default();
    // Left single support of cycle 0: 1.0–1.6 s.
    let run = walk(lateral_plan(6), config, 700, Some((110, -0.25)));
    let (step, offset) = run.committed[0];
    assert_eq!(step, 1);
    assert!(offset < -0.02, "the right foot moved by {offset:.4} m");
    let unpushed = walk(lateral_plan(6), config, 700, None);
    assert_eq!(unpushed.committed[0].1, 0.0);
    assert!(
        run.worst_violation <= 1e-3,
        "COP outside the support by {:.2e}",
        run.worst_violation
    );
}

/// Pushes of both signs and sizes at every phase: each tick's offsets are inside the
/// boxes the tick had (the first relative to the stance foot, the second to the first).
#[test]
fn a_footstep_never_leaves_its_reach_box() {
    let config = SteppingConfig::default();
    for (at, dv) in [(105, -0.4), (130, 0.4), (150, -0.6), (185, 0.3), (230, -0.5)] {
        let run = walk(lateral_plan(6), config, 500, Some((at, dv)));
        for (k, (offsets, reach)) in run.offsets.iter().zip(&run.reach).enumerate() {
            let relative = [offsets[0], offsets[1] - offsets[0]];
            for j in 0..2 {
                match reach[j] {
                    Some((lo, hi)) => assert!(
                        relative[j] >= lo - 1e-7 && relative[j] <= hi + 1e-7,
                        "push {dv} at {at}, tick {k}, step {j}: {:.4} outside [{lo:.4}, {hi:.4}]",
                        relative[j]
                    ),
                    None => assert!(offsets[j].abs() < 1e-9, "tick {k}: a step not planned moved"),
                }
            }
        }
    }
}

/// The stepping QP of a pushed tick, hard and soft, for D and for C and E: the Riccati
/// IPM's solution is Clarabel's on the sparse form.
#[test]
fn the_riccati_optimum_of_the_stepping_qp_is_clarabels() {
    let params = Params::default();
    let plan = lateral_plan(6);
    let mut timeline = SteppingTimeline::with_capacity(params.n);
    let cases = [
        (Formulation::D, ConstraintSet::soft(), 1.1, -0.3),
        (Formulation::D, ConstraintSet::ZmpAndRate, 1.1, -0.15),
        (Formulation::D, ConstraintSet::soft(), 1.65, 0.2),
        (Formulation::D, ConstraintSet::ZmpAndRate, 0.5, 0.0),
        (Formulation::C, ConstraintSet::soft(), 1.1, -0.3),
        (Formulation::C, ConstraintSet::ZmpAndRate, 1.1, -0.1),
        (Formulation::E, ConstraintSet::soft(), 1.1, -0.3),
        (Formulation::E, ConstraintSet::ZmpAndRate, 1.65, 0.05),
    ];
    // Each case also with the change cost toward an anchor (W_c = 50, the last
    // tick's offsets made up): its linear input term at stage 0 is the QP's too.
    let with_change = cases.iter().map(|&c| (c, 50.0, [-0.04, -0.06]));
    let cases = cases.iter().map(|&c| (c, 0.0, [0.0; 2])).chain(with_change);
    for ((formulation, constraints, t, dv), change_weight, anchor) in cases {
        let structure = SteppingStructure::new(formulation, Output::Cop, &params, 2.0, constraints, 1.0)
            .unwrap()
            .with_change_weight(change_weight);
        let mut qp: OcpQp = structure.template.clone();
        plan.stepping_into(t, params.dt, params.n, &StepReach::lateral(), &mut timeline);
        timeline.anchor = anchor;
        let s = plan.support_at(t);
        let m = Measurement {
            x: s.pref,
            xd: dv,
            xdd: 0.0,
            p: s.pref,
        };
        structure.fill(&mut qp, &m.state_of(formulation), &timeline.preview());
        let mut ipm = RiccatiIpm::new(&qp, Default::default()).unwrap();
        let mut clarabel = ClarabelSparse::new(&qp, ClarabelSettings::default()).unwrap();
        let (a, b) = (ipm.solve(&qp), clarabel.solve(&qp));
        assert!(
            a.status.is_optimal() && b.status.is_optimal(),
            "{formulation:?}: {a:?} {b:?}"
        );
        let close = |x: &DMatrix<f64>, y: &DMatrix<f64>| (x - y).amax() <= 1e-5 * (1.0 + y.amax());
        assert!(
            close(ipm.states(), clarabel.states()),
            "{formulation:?} {constraints:?} at {t}: states differ by {:.2e}",
            (ipm.states() - clarabel.states()).amax()
        );
        let (ja, jb) = (
            qp.objective(ipm.states(), ipm.inputs()),
            qp.objective(clarabel.states(), clarabel.inputs()),
        );
        assert!((ja - jb).abs() <= 1e-6 * (1.0 + jb.abs()), "objective {ja} vs {jb}");
        // The offsets are constant over the horizon.
        let row = structure.offset_states[0];
        let d = ipm
            .states()
            .row(row)
            .columns(1, params.n)
            .iter()
            .fold(0.0f64, |m, v| m.max((v - ipm.states()[(row, 1)]).abs()));
        assert!(d < 1e-12, "the first offset changes along the horizon by {d:.2e}");
    }
}

/// A push the fixed footsteps cannot take with hard ZMP rows (the QP is infeasible)
/// is one the stepping QP solves with the same hard rows.
#[test]
fn stepping_solves_a_push_the_fixed_footsteps_cannot_take() {
    let params = Params::default();
    let plan = lateral_plan(6);
    let n = params.n;
    let t = 1.1;
    let s = plan.support_at(t);
    let tl = plan.sample(params.dt, 1000, params.omega());
    let k = (t / params.dt).round() as usize;
    let mut fixed = Mpc::new(MpcConfig {
        constraints: ConstraintSet::ZmpAndRate,
        fallback_soft_weight: None,
        ..MpcConfig::default()
    })
    .unwrap();
    let preview = Preview {
        reference: &tl.pref[k + 1..k + 1 + n],
        pmin: &tl.pmin[k + 1..k + 1 + n],
        pmax: &tl.pmax[k + 1..k + 1 + n],
    };
    let at = |xd: f64| Measurement {
        x: s.pref,
        xd,
        xdd: 0.0,
        p: s.pref,
    };
    // The weakest push toward the swing side (−y) in 5 cm/s steps that the fixed
    // footsteps cannot take.
    let xd = (1..40)
        .map(|i| -0.05 * i as f64)
        .find(|&xd| !fixed.step(&at(xd), &preview).unwrap().status.is_optimal())
        .expect("some push is infeasible on fixed footsteps");
    let m = at(xd);
    eprintln!("fixed footsteps infeasible from {xd} m/s");
    let mut stepping = SteppingMpc::new(SteppingConfig {
        constraints: ConstraintSet::ZmpAndRate,
        ..SteppingConfig::default()
    })
    .unwrap();
    let mut timeline = SteppingTimeline::with_capacity(n);
    plan.stepping_into(t, params.dt, n, &StepReach::lateral(), &mut timeline);
    let cmd = stepping.step(&m, &timeline.preview()).unwrap();
    assert!(cmd.status.is_optimal(), "stepping: {:?}", cmd.status);
    assert!(cmd.offsets[0] < -0.02, "{:?}", cmd.offsets);
}

#[test]
fn the_owners_follow_the_plan() {
    let plan = lateral_plan(4);
    let mut timeline = SteppingTimeline::with_capacity(250);
    // Left single support (1.0–1.6 s), then the right foot (step 1) lands at 1.6 s.
    plan.stepping_into(1.0, 0.01, 250, &StepReach::lateral(), &mut timeline);
    assert_eq!(timeline.steps, [Some(1), Some(2)]);
    assert_eq!(timeline.lower_owner[10], SupportOwner::Fixed);
    // Double support 1.6–1.8 s: the right foot (−y) owns the lower side.
    assert_eq!(timeline.lower_owner[69], SupportOwner::Step(0));
    assert_eq!(timeline.upper_owner[69], SupportOwner::Fixed);
    // Right single support 1.8–2.4 s.
    assert_eq!(timeline.upper_owner[100], SupportOwner::Step(0));
    // Step 2 (left again) from 2.4 s.
    assert_eq!(timeline.upper_owner[150], SupportOwner::Step(1));
    assert_eq!(timeline.lower_owner[150], SupportOwner::Step(0));
    // Step 3 (right) lands at 3.2 s and moves with step 2, as its commit will move it.
    assert_eq!(timeline.lower_owner[229], SupportOwner::Step(1));
    assert_eq!(timeline.upper_owner[229], SupportOwner::Step(1));
    assert_eq!(plan.landed_at(1.7), 1);
    // Each box is the lateral reach about the nominal step: the right foot 0.10–0.40 m
    // right of the left one, nominally 0.2 m.
    let (lo, hi) = timeline.reach[0].unwrap();
    assert!((lo + 0.2).abs() < 1e-12 && (hi - 0.1).abs() < 1e-12, "{lo} {hi}");
}

#[test]
fn the_stepping_tick_never_allocates() {
    assert_the_counter_counts();
    let config = SteppingConfig::default();
    let params = config.params;
    let plan = lateral_plan(6);
    let mut mpc = SteppingMpc::new(config).unwrap();
    let mut plant = Plant::new(&params);
    let mut timeline = SteppingTimeline::with_capacity(params.n);
    let bad = Measurement {
        x: f64::NAN,
        ..Measurement::default()
    };
    let ((), allocations) = allocations_in(|| {
        for k in 0..400 {
            if k == 120 {
                plant.x[1] -= 0.35;
            }
            let t = k as f64 * params.dt;
            plan.stepping_into(t, params.dt, params.n, &StepReach::lateral(), &mut timeline);
            assert!(mpc.step(&bad, &timeline.preview()).is_err());
            let cmd = mpc.step(&plant.measure(), &timeline.preview()).unwrap();
            let jerk = cmd.u0;
            plant.step(jerk);
        }
    });
    assert_eq!(allocations, 0, "the stepping tick allocated {allocations} times");
}

/// The horizon's CP reference equals the window of the whole plan's sampled one
/// (`FootstepPlan::sample`, integrated backward from the plan's end), at ticks before,
/// during and after the walk, and after a committed step.
#[test]
fn the_horizon_cp_reference_is_the_plans() {
    let params = Params::default();
    let (dt, n, omega) = (params.dt, params.n, params.omega());
    let mut plan = FootstepPlan::walk_10s();
    let mut out = SteppingTimeline::with_capacity(n);
    for commit in [None, Some((3, 0.07))] {
        if let Some((j, d)) = commit {
            plan.commit_step(j, d);
        }
        let whole = plan.sample(dt, 1500, omega);
        for k in [0, 100, 250, 333, 600, 740, 900, 1100] {
            plan.cp_reference_into(k as f64 * dt, dt, n, omega, &mut out);
            let worst = (1..=n).fold(0.0f64, |m, i| m.max((out.cp_ref[i - 1] - whole.cp_ref[k + i]).abs()));
            assert!(worst < 1e-9, "tick {k}, commit {commit:?}: {worst:.2e} m");
        }
    }
}

/// A tick split into slices of a few solver iterations (`begin`, then `advance`)
/// gives the whole tick's answer bit for bit, and `command` reads the finished one.
#[test]
fn a_sliced_tick_equals_the_whole_tick() {
    let config = SteppingConfig {
        constraints: ConstraintSet::soft(),
        ..SteppingConfig::default()
    };
    let params = config.params;
    let plan = lateral_plan(6);
    let reach = StepReach::lateral();
    let mut timeline = SteppingTimeline::with_capacity(params.n);
    let (mut whole, mut sliced) = (SteppingMpc::new(config).unwrap(), SteppingMpc::new(config).unwrap());
    let mut slices_seen = 0;
    for (k, xd) in [(100, 0.0), (110, -0.3), (111, -0.28), (130, 0.2)] {
        let t = k as f64 * params.dt;
        plan.stepping_into(t, params.dt, params.n, &reach, &mut timeline);
        let m = Measurement {
            x: 0.05,
            xd,
            xdd: 0.0,
            p: 0.1,
        };
        let a = whole.step(&m, &timeline.preview()).unwrap();
        let (u0, offsets, iterations) = (a.u0, a.offsets, a.iterations);
        let mut progress = sliced.begin(&m, &timeline.preview(), 2).unwrap();
        while progress == poise_mpc_core::TickProgress::Running {
            assert!(sliced.in_progress());
            slices_seen += 1;
            progress = sliced.advance(2);
        }
        assert!(!sliced.in_progress());
        let b = sliced.command();
        assert_eq!(b.u0.to_bits(), u0.to_bits(), "tick {k}");
        assert_eq!(b.offsets.map(f64::to_bits), offsets.map(f64::to_bits), "tick {k}");
        assert_eq!(b.iterations, iterations, "tick {k}");
    }
    assert!(slices_seen > 0, "no tick needed more than one slice");
}

/// The change cost pulls the offsets toward its anchor: at W_c ≫ W the first offset
/// is the anchor's, at W_c = 0 the anchor is ignored.
#[test]
fn the_change_cost_holds_a_footstep_where_the_last_tick_put_it() {
    let config = SteppingConfig {
        constraints: ConstraintSet::soft(),
        ..SteppingConfig::default()
    };
    let params = config.params;
    let plan = lateral_plan(6);
    let mut timeline = SteppingTimeline::with_capacity(params.n);
    let t = 1.1;
    plan.stepping_into(t, params.dt, params.n, &StepReach::lateral(), &mut timeline);
    let s = plan.support_at(t);
    let m = Measurement {
        x: s.pref,
        xd: -0.3,
        xdd: 0.0,
        p: s.pref,
    };
    let offsets = |change_weight: f64, anchor: [f64; 2]| {
        let mut mpc = SteppingMpc::new(SteppingConfig {
            step_change_weight: change_weight,
            ..config
        })
        .unwrap();
        let mut tl = timeline.clone();
        tl.anchor = anchor;
        mpc.step(&m, &tl.preview()).unwrap().offsets
    };
    let free = offsets(0.0, [0.0; 2]);
    assert!(free[0] < -0.02, "the push moved the next step by {} m", free[0]);
    assert_eq!(offsets(0.0, [-0.01, -0.01]), free, "W_c = 0 ignores the anchor");
    let anchor = [free[0] + 0.03, free[1] + 0.03];
    let held = offsets(1e6, anchor);
    assert!(
        (held[0] - anchor[0]).abs() < 2e-3,
        "held at {held:?}, anchor {anchor:?}"
    );
    let between = offsets(100.0, anchor);
    assert!(between[0] > free[0] && between[0] < anchor[0], "{between:?}");
}
