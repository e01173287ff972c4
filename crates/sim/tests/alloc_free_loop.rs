//! The closed-loop tick allocates nothing after construction (DESIGN §9): the
//! controller of both axes and the plant world, over a 2-D walk with pushes, hard and
//! soft, condensed and sparse.

use poise_humanoid::{LipmConfig, LipmController};
use poise_sim::{ConstraintMode, Disturbance, LipmWorld, RunConfig, Scenario, Scheme};

#[global_allocator]
static ALLOCATOR: poise_test_support::CountingAllocator = poise_test_support::CountingAllocator;
use poise_test_support::{allocations_in, assert_the_counter_counts};

/// Steps the whole scenario and returns the allocations counted during the ticks.
fn allocations_over_a_run(config: &RunConfig) -> usize {
    let scenario = Scenario::walk_10s_2d();
    let pushes = [Disturbance::impulse(2.4, 1.5), Disturbance::constant(0.1)];
    let mut world = LipmWorld::new(&scenario, &pushes, config).unwrap();
    let mut controller = LipmController::new(&scenario.axes, scenario.duration, &config.controller).unwrap();
    let mut applied = [0.0; 2];
    let mut solver_ticks = 0;
    let ((), n) = allocations_in(|| {
        for k in 0..controller.ticks() {
            let t = k as f64 * config.controller.params.dt;
            for (i, pd) in applied.iter_mut().enumerate() {
                let m = world.measure(i, t);
                let cmd = controller.step(i, k, &m).unwrap();
                solver_ticks += usize::from(cmd.iterations > 0);
                *pd = world.saturate(i, cmd.cop_rate_cmd);
            }
            if world.advance(t, &applied).is_err() {
                break;
            }
        }
    });
    assert!(solver_ticks > 0, "the pushes must make the solver run");
    n
}

#[test]
fn the_closed_loop_tick_allocates_nothing() {
    assert_the_counter_counts();
    for backend in [
        poise_mpc_core::BackendKind::Riccati,
        poise_mpc_core::BackendKind::DualActiveSet,
    ] {
        for constraints in [ConstraintMode::Hard, ConstraintMode::Soft] {
            for scheme in [Scheme::Formulation(poise_mpc_core::Formulation::D), Scheme::EClip] {
                let config = RunConfig {
                    controller: LipmConfig {
                        scheme,
                        constraints,
                        backend,
                        params: poise_mpc_core::Params::default().n(100),
                        ..LipmConfig::default()
                    },
                    ..RunConfig::default()
                };
                let n = allocations_over_a_run(&config);
                assert_eq!(
                    n,
                    0,
                    "{} {scheme} {}: {n} allocations",
                    backend.label(),
                    constraints.label()
                );
            }
        }
    }
}
