//! The whole humanoid stack allocates nothing per tick after construction (DESIGN
//! §9): a counting global allocator around every controller tick (gait,
//! MPC of both axes, references, WBC) and every plant step of G1 walking with a
//! pelvis push in single support.

use poise_humanoid::{sole_centers, HumanoidStack};
use poise_sim::humanoid::{
    gait_for, robot_state, settled_g1, sole_positions, HumanoidScenario, PelvisPush, WalkConfig,
};

#[global_allocator]
static ALLOCATOR: poise_test_support::CountingAllocator = poise_test_support::CountingAllocator;
use poise_test_support::{allocations_in, assert_the_counter_counts};

#[test]
fn a_walk_with_a_push_allocates_nothing_per_tick() {
    assert_the_counter_counts();
    let scenario = HumanoidScenario::preset("g1-walk").unwrap();
    let config = WalkConfig::new(scenario.clone());
    let (mut plant, _) = settled_g1(&scenario.terrain, config.settle, config.plant_dt).unwrap();
    let soles = sole_positions(&plant, &sole_centers(&poise_wbc::WbcConfig::default()));
    let gait = gait_for(&scenario, &soles);
    let q_standing = plant.q().clone();
    let mut stack = HumanoidStack::new(plant.model().clone(), &q_standing, config.stack_config(gait, 6.0)).unwrap();
    // 4 N·s forward at 1.2 s, in the first single support.
    let push = PelvisPush::impulse(4.0, 1.2, 0.1, false);
    let t0 = plant.time();
    let f = push.force_vector();
    plant
        .add_push(
            "pelvis",
            nalgebra::Vector3::new(f.x, f.y, 0.0),
            nalgebra::Vector3::zeros(),
            t0 + push.start,
            push.duration,
        )
        .unwrap();
    let mut tau = vec![0.0; plant.actuated()];
    let (mut q, mut v) = (plant.q().clone(), plant.v().clone());
    let mut worst = 0;
    let mut ticks = 0;
    let mut solved = 0;
    let mut spread = 0;
    // 3 s: the weight shift, three steps and the push.
    for step in 0..6000 {
        let (ok, n) = allocations_in(|| {
            if step % 2 == 0 {
                q.copy_from(plant.q());
                v.copy_from(plant.v());
                match stack.step(&robot_state(&plant, plant.time() - t0, &q, &v)) {
                    Ok(t) => tau.copy_from_slice(t.as_slice()),
                    Err(_) => return false,
                }
            }
            plant.step(&tau).is_ok()
        });
        assert!(ok, "the loop failed at step {step}");
        if step % 20 == 0 {
            solved += stack
                .mpc_commands()
                .iter()
                .filter(|c| c.source == poise_mpc_core::CommandSource::Solver)
                .count();
        }
        spread += usize::from(step % 2 == 0 && stack.mpc_in_progress());
        worst = worst.max(n);
        ticks += usize::from(step % 2 == 0);
        assert_eq!(
            n,
            0,
            "plant step {step} (t = {:.3} s) allocated {n} times",
            plant.time() - t0
        );
    }
    assert_eq!(worst, 0);
    assert_eq!(ticks, 3000);
    // The hard ticks ran too: the QP solver, not only the unconstrained fast path.
    assert!(solved > 0, "no MPC tick needed the solver");
    // And some of those QPs were spread over several WBC ticks (begin/advance).
    assert!(spread > 0, "no MPC QP ran in slices");
    assert!(!plant.non_foot_contact(), "the robot fell during the allocation test");
}
