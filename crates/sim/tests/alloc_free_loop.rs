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

/// The footstep-adapting controller's tick (landing commits, the horizon's owners and
/// reach, the reference moved by the offsets, the CP reference, the QP) allocates
/// nothing either, for D, C and E, COP and CP, over a 2-D walk whose pushes make D's
/// feet move.
#[test]
fn the_stepping_tick_allocates_nothing() {
    use poise_humanoid::{SteppingLipmConfig, SteppingLipmController};
    assert_the_counter_counts();
    let scenario = Scenario::walk_10s_2d();
    let pushes = [
        Disturbance::impulse(2.6, 5.0),
        Disturbance::Impulse {
            start: 1.9,
            duration: 0.01,
            accel: -20.0,
        },
    ];
    for formulation in [
        poise_mpc_core::Formulation::D,
        poise_mpc_core::Formulation::C,
        poise_mpc_core::Formulation::E,
    ] {
        for objective in [poise_mpc_core::Output::Cop, poise_mpc_core::Output::Cp] {
            let lipm = LipmConfig {
                scheme: Scheme::Formulation(formulation),
                objective,
                constraints: ConstraintMode::Soft,
                params: poise_mpc_core::Params::default().n(100),
                ..LipmConfig::default()
            };
            let config = RunConfig::with_controller(lipm);
            let stepping = SteppingLipmConfig {
                lipm,
                ..SteppingLipmConfig::default()
            };
            let mut world = LipmWorld::new(&scenario, &pushes, &config).unwrap();
            let mut controller = SteppingLipmController::new(&scenario.axes, scenario.duration, &stepping).unwrap();
            let mut applied = [0.0; 2];
            let mut moved = 0.0f64;
            let ((), n) = allocations_in(|| {
                for k in 0..controller.ticks() {
                    let t = k as f64 * lipm.params.dt;
                    for (axis, landing) in controller.land(t).into_iter().enumerate() {
                        if let Some(l) = landing {
                            world.commit_step(axis, l.step, l.offset);
                        }
                    }
                    for (i, pd) in applied.iter_mut().enumerate() {
                        let m = world.measure(i, t);
                        let cmd = controller.step(i, t, &m).unwrap();
                        moved = moved.max(controller.offsets(i)[0].abs());
                        *pd = world.saturate(i, cmd.cop_rate_cmd);
                    }
                    if world.advance(t, &applied).is_err() {
                        break;
                    }
                }
            });
            if formulation == poise_mpc_core::Formulation::D {
                assert!(moved > 1e-3, "{objective:?}: the feet never moved");
            }
            assert_eq!(n, 0, "{formulation:?} {objective:?}: {n} allocations");
        }
    }
}
