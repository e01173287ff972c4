//! The closed-loop tick allocates nothing after construction (DESIGN §9): the
//! controller of both axes and the plant world, over a 2-D walk with pushes, hard and
//! soft, condensed and sparse. Its own test binary: the counting allocator is global.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

use poise_sim::{ConstraintMode, Disturbance, LipmController, LipmWorld, RunConfig, Scenario, Scheme};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // Only the thread under test counts; the writer thread allocates freely.
    static ARMED: Cell<bool> = const { Cell::new(false) };
}

fn count() {
    if ARMED.try_with(Cell::get).unwrap_or(false) {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Steps the whole scenario and returns the allocations counted during the ticks.
fn allocations_over_a_run(config: &RunConfig) -> usize {
    let scenario = Scenario::walk_10s_2d();
    let pushes = [Disturbance::impulse(2.4, 1.5), Disturbance::constant(0.1)];
    let mut world = LipmWorld::new(&scenario, &pushes, config).unwrap();
    let mut controller = LipmController::new(&scenario, config).unwrap();
    let mut applied = [0.0; 2];
    let mut solver_ticks = 0;
    ALLOCATIONS.store(0, Ordering::Relaxed);
    ARMED.with(|a| a.set(true));
    for k in 0..controller.ticks() {
        let t = k as f64 * config.params.dt;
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
    ARMED.with(|a| a.set(false));
    assert!(solver_ticks > 0, "the pushes must make the solver run");
    ALLOCATIONS.load(Ordering::Relaxed)
}

#[test]
fn the_closed_loop_tick_allocates_nothing() {
    for backend in [
        poise_mpc_core::BackendKind::Riccati,
        poise_mpc_core::BackendKind::DualActiveSet,
    ] {
        for constraints in [ConstraintMode::Hard, ConstraintMode::Soft] {
            for scheme in [Scheme::Formulation(poise_mpc_core::Formulation::D), Scheme::EClip] {
                let config = RunConfig {
                    scheme,
                    constraints,
                    backend,
                    params: poise_mpc_core::Params::default().n(100),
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
