//! The walking controller allocates nothing per tick after construction (DESIGN
//! §9): a counting global allocator around every controller tick (observation,
//! gait, MPC of both axes, references, WBC, joint command) and every plant step of
//! G1 walking with a pelvis push in single support, and around the commands given
//! between ticks (a new walk once the robot stands again); with footstep
//! adaptation too (the footstep QP, swing re-targets, landings committed).

use poise_sim::humanoid::{settled_g1, walking_controller, HumanoidScenario, PelvisPush, PlantReadout, WalkConfig};

#[global_allocator]
static ALLOCATOR: poise_test_support::CountingAllocator = poise_test_support::CountingAllocator;
use poise_test_support::{allocations_in, assert_the_counter_counts};

#[test]
fn a_walk_with_a_push_allocates_nothing_per_tick() {
    walk_with_a_push(None);
}

#[test]
fn a_walk_with_a_push_and_adapted_footsteps_allocates_nothing_per_tick() {
    walk_with_a_push(Some(poise_humanoid::StepAdaptation::default()));
}

fn walk_with_a_push(stepping: Option<poise_humanoid::StepAdaptation>) {
    assert_the_counter_counts();
    let mut scenario = HumanoidScenario::preset("g1-walk").unwrap();
    scenario.steps = 2;
    let mut config = WalkConfig::new(scenario.clone());
    config.stepping = stepping;
    let (mut plant, _) = settled_g1(&scenario.terrain, config.settle, config.plant_dt).unwrap();
    let mut controller = walking_controller(&config, &plant).unwrap();
    let mut readout = PlantReadout::new(&plant);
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
    let (mut worst, mut ticks, mut solved, mut spread, mut replanned) = (0, 0, 0, 0, false);
    let mut largest_offset = 0.0f64;
    // 5.5 s: the weight shift, three steps with the push, standing, and a second walk
    // commanded once the robot stands.
    for step in 0..11_000 {
        let (ok, n) = allocations_in(|| {
            if step % 2 == 0 {
                let t = plant.time() - t0;
                match controller.step(&readout.read(&plant, t)) {
                    Ok(command) => tau.copy_from_slice(command.tau.as_slice()),
                    Err(_) => return false,
                }
                if !replanned && t > 4.0 && controller.is_standing() {
                    replanned = true;
                    if controller.walk(2, 0.1, None).is_err() {
                        return false;
                    }
                }
            }
            plant.step(&tau).is_ok()
        });
        assert!(ok, "the loop failed at step {step}");
        let stack = controller.stack();
        if step % 20 == 0 {
            solved += stack
                .mpc_commands()
                .iter()
                .filter(|c| c.source == poise_mpc_core::CommandSource::Solver)
                .count();
        }
        spread += usize::from(step % 2 == 0 && stack.mpc_in_progress());
        if let Some(offsets) = stack.footstep_offsets() {
            largest_offset = offsets.iter().flatten().fold(largest_offset, |m, o| m.max(o.abs()));
        }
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
    assert_eq!(ticks, 5500);
    assert!(replanned, "the robot never stood again to take the second walk");
    // The hard ticks ran too: the QP solver, not only the unconstrained fast path.
    assert!(solved > 0, "no MPC tick needed the solver");
    // And some of those QPs were spread over several WBC ticks (begin/advance).
    assert!(spread > 0, "no MPC QP ran in slices");
    assert!(!plant.non_foot_contact(), "the robot fell during the allocation test");
    assert!(!controller.is_standing(), "the second walk is under way");
    if stepping.is_some() {
        // The push moved footsteps: the adaptation ran, not only its nominal plan.
        assert!(largest_offset > 0.01, "largest footstep offset {largest_offset} m");
    }
}

/// The same from the robot's sensors (`step_sensors`: the state estimator in front
/// of the controller), noisy readings, 2 s of a walk: nothing allocated per tick.
#[test]
fn a_walk_from_the_sensors_allocates_nothing_per_tick() {
    use poise_sim::multibody::{SensorNoise, Sensors};
    assert_the_counter_counts();
    let mut scenario = HumanoidScenario::preset("g1-walk").unwrap();
    scenario.steps = 2;
    let config = WalkConfig::new(scenario.clone());
    let (mut plant, _) = settled_g1(&scenario.terrain, config.settle, config.plant_dt).unwrap();
    let mut controller = walking_controller(&config, &plant).unwrap();
    let mut sensors = Sensors::new(&plant, Some(SensorNoise::default()));
    let t0 = plant.time();
    let mut tau = vec![0.0; plant.actuated()];
    for step in 0..4000 {
        let (ok, n) = allocations_in(|| {
            if step % 2 == 0 {
                let t = plant.time() - t0;
                let m = sensors.read(&plant);
                let wrenches = [m.foot_wrench[0], m.foot_wrench[1]];
                let reading = m.reading(t, &wrenches);
                match controller.step_sensors(&reading) {
                    Ok(command) => tau.copy_from_slice(command.tau.as_slice()),
                    Err(_) => return false,
                }
            }
            plant.step(&tau).is_ok()
        });
        assert!(ok, "the loop failed at step {step}");
        assert_eq!(n, 0, "plant step {step} allocated {n} times");
    }
    assert!(!plant.non_foot_contact(), "the robot fell");
    assert!(!controller.is_standing(), "the walk is under way");
}
