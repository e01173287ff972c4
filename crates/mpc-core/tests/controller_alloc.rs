//! DESIGN §9: after construction the tick allocates nothing, with the Riccati IPM and
//! with the dual active-set backend. A counting global
//! allocator watches 1,000 closed-loop ticks of walk-10s with pushes, infeasible
//! ticks (the SP moved away from the measured COP) and every input error.

mod common;

use common::{preview_at, walk_timeline, Plant};
use poise_mpc_core::{
    BackendKind, CommandSource, ConstraintSet, Measurement, Mpc, MpcConfig, Output, Params, Preview, TickProgress,
};

#[global_allocator]
static ALLOCATOR: poise_test_support::CountingAllocator = poise_test_support::CountingAllocator;
use poise_test_support::{allocations_in, assert_the_counter_counts};

fn closed_loop_allocations(config: MpcConfig, ticks: usize) -> (usize, [usize; 5]) {
    let params = config.params;
    let n = params.n;
    let tl = walk_timeline(&params, 10.0);
    let mut mpc = Mpc::new(config).unwrap();
    let mut plant = Plant::new(&params);
    // Every buffer the loop uses exists before counting starts.
    let shifted_min: Vec<f64> = tl.pmin.iter().map(|v| v + 0.4).collect();
    let shifted_max: Vec<f64> = tl.pmax.iter().map(|v| v + 0.4).collect();
    let bad = Measurement {
        x: f64::NAN,
        ..Measurement::default()
    };
    let mut sources = [0usize; 5];
    let ((), allocations) = allocations_in(|| {
        for k in 0..ticks {
            let push = match k {
                // Impulses of 2 m/s² for 50 ms: ZMP and rate constraints activate.
                240..=244 | 260..=264 | 280..=284 => 2.0,
                500..=600 => 0.3, // constant push
                _ => 0.0,
            };
            if (plant.x - tl.pref[k]).abs() > 1.0 {
                // Diverged (DESIGN §5's rule; C tracking the COP does with no push):
                // restart at rest, before the COM leaves the range a measurement may have.
                plant = Plant::new(&params);
            }
            let m = plant.measure(push);
            // Input errors are rejected without allocating.
            if k % 97 == 0 {
                let _ = mpc.step(&bad, &preview_at(&tl, Output::Cop, k, n));
                let short = Preview {
                    reference: &tl.pref[..n - 1],
                    ..preview_at(&tl, Output::Cop, k, n)
                };
                let _ = mpc.step(&m, &short);
            }
            let preview = if k % 50 == 25 {
                // The SP jumps 0.4 m away: the hard QP is infeasible at this tick.
                Preview {
                    pmin: &shifted_min[k + 1..k + 1 + n],
                    pmax: &shifted_max[k + 1..k + 1 + n],
                    ..preview_at(&tl, Output::Cop, k, n)
                }
            } else {
                preview_at(&tl, Output::Cop, k, n)
            };
            // Every other tick runs in slices of two solver iterations (`begin`/`advance`).
            let cmd = if k % 2 == 1 {
                let mut progress = mpc.begin(&m, &preview, 2).unwrap();
                while progress == TickProgress::Running {
                    progress = mpc.advance(2);
                }
                mpc.command().unwrap()
            } else {
                mpc.step(&m, &preview).unwrap()
            };
            sources[match cmd.source {
                CommandSource::FastPath => 0,
                CommandSource::Solver => 1,
                CommandSource::SoftFallback => 2,
                CommandSource::ShiftedPlan => 3,
                CommandSource::Hold => 4,
            }] += 1;
            plant.step(cmd.cop_rate.clamp(-2.0, 2.0), push, params.dt);
        }
    });
    (allocations, sources)
}

#[test]
fn the_tick_never_allocates() {
    assert_the_counter_counts();
    for config in [
        MpcConfig::default(),
        MpcConfig::default().constraints(ConstraintSet::soft()),
        MpcConfig::default().constraints(ConstraintSet::RateOnly),
        MpcConfig::default().formulation(poise_mpc_core::Formulation::E),
        MpcConfig::default().formulation(poise_mpc_core::Formulation::C),
        MpcConfig::default().params(Params::default().n(100)).fast_path(false),
    ] {
        assert_eq!(config.backend, BackendKind::Riccati);
        let (allocations, sources) = closed_loop_allocations(config, 1000);
        assert_eq!(
            allocations, 0,
            "{:?}/{:?}: {allocations} allocations; sources {sources:?}",
            config.formulation, config.constraints
        );
        if config == MpcConfig::default() {
            // D sees the pushes: the loop really exercised the solver and the fallback.
            // (C tracking the COP never looks at the COM, so its ticks stay on the fast path.)
            assert!(sources[1] > 0 && sources[2] > 0, "sources {sources:?}");
        }
    }
}

/// The same loop with the dual active-set backend (its warm start, soft fallback and
/// infeasible ticks included), at N = 100 to keep the test short: hard (D, E), soft and
/// rate-only constraint sets.
#[test]
fn the_tick_never_allocates_with_the_dual_active_set() {
    let base = MpcConfig::default()
        .params(Params::default().n(100))
        .backend(BackendKind::DualActiveSet);
    for config in [
        base,
        base.fast_path(false),
        base.constraints(ConstraintSet::soft()),
        base.constraints(ConstraintSet::RateOnly),
        base.formulation(poise_mpc_core::Formulation::E),
    ] {
        let (allocations, sources) = closed_loop_allocations(config, 600);
        assert_eq!(
            allocations, 0,
            "{:?}/{:?}: {allocations} allocations; sources {sources:?}",
            config.formulation, config.constraints
        );
        if config == base.fast_path(false) {
            assert!(sources[1] > 0 && sources[2] > 0, "sources {sources:?}");
        }
    }
}
