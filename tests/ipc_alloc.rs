//! The controller process's tick is allocation-free (DESIGN §9): take
//! the pending state from the subscriber, step every axis's MPC, write the answer
//! to the command blackboard and notify. A counting global allocator around the
//! tick; the plant's publish (which allocates in iceoryx2 0.10: an Arc per
//! sample) happens outside the counted region, as it does in another process.

use std::time::{Duration, Instant};

use poise::humanoid::LipmController;
use poise::ipc::{ControllerEndpoint, Incoming, Namespace, PlantEndpoint, PlantState, COMMAND_OK, STATE_RUNNING};
use poise::sim::{LipmWorld, RunConfig, Scenario};

#[global_allocator]
static ALLOCATOR: poise_test_support::CountingAllocator = poise_test_support::CountingAllocator;
use poise_test_support::allocations_in;

#[test]
fn controller_tick_does_not_allocate_but_a_published_sample_does() {
    let ns = Namespace::new(&format!("alloc-{}", std::process::id())).unwrap();
    let mut plant = PlantEndpoint::open(&ns, Duration::from_secs(5)).unwrap();
    let mut ctrl = ControllerEndpoint::open(&ns, Duration::from_secs(5)).unwrap();
    let scenario = Scenario::walk_10s();
    let config = RunConfig::default();
    let mut controller = LipmController::new(&scenario.axes, scenario.duration, &config.controller).unwrap();
    let world = LipmWorld::new(&scenario, &[], &config).unwrap();

    let mut counted = 0;
    let mut publish_allocs = 0;
    for k in 0..50 {
        let m = world.measure(0, k as f64 * config.controller.params.dt);
        let mut s = PlantState {
            tick: k,
            t: k as f64 * config.controller.params.dt,
            flags: STATE_RUNNING,
            axis_count: 1,
            ..PlantState::default()
        };
        s.axes[0] = poise::ipc::AxisState {
            x: m.x,
            xd: m.xd,
            xdd: m.xdd,
            p: m.p,
        };
        let (seq, n) = allocations_in(|| plant.publish(&mut s).unwrap());
        publish_allocs += n;

        // The controller's tick, as `poise controller` runs it.
        let (cmd, n) = allocations_in(|| {
            let state = match ctrl.wait_state(Duration::from_secs(5)).unwrap() {
                Incoming::State(s) => s,
                Incoming::Quiet => panic!("no state"),
            };
            let cmd = poise::ipc::loops::tick(&mut controller, &state, Instant::now());
            ctrl.answer(&cmd).unwrap();
            cmd
        });
        // The first ticks may warm up lazily built solver state.
        if k >= 2 {
            counted += n;
        }
        assert_eq!(cmd.status, COMMAND_OK);
        assert_eq!(plant.poll_command(seq, 1).map(|c| c.seq), Some(seq));
    }
    assert_eq!(counted, 0, "the controller tick allocated {counted} times in 48 ticks");
    // The counter sees allocations (the test can fail), and this is why the
    // command goes through a blackboard: publishing a sample allocates.
    assert!(
        publish_allocs >= 50,
        "publishing 50 samples allocated only {publish_allocs} times"
    );
}
