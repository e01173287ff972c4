//! The acceptance of DESIGN §11 on G1, through the same closed loop as
//! `poise walk` ([`run_walk`]): formulation D tracking the COP walks the 10 steps of
//! each walking scenario to the end, every foot landing within 3 cm of its planned
//! place; `g1-stand` survives an 8 N·s sagittal pelvis push; a push far beyond the
//! threshold is reported as a fall with a physical reason, not as an error.

use poise_sim::humanoid::{
    run_walk, FallReason, HumanoidScenario, NoWalkObserver, PelvisPush, WalkConfig, WalkOutcome,
};

fn walk(scenario: &str, push: Option<PelvisPush>) -> poise_sim::humanoid::WalkResult {
    let scenario = HumanoidScenario::preset(scenario).unwrap().with_push(push);
    run_walk(&WalkConfig::new(scenario), &mut NoWalkObserver).unwrap()
}

fn walks_the_ten_steps(scenario: &str) {
    let r = walk(scenario, None);
    assert!(r.survived(), "{scenario}: {:?}", r.outcome);
    // 10 steps and the closing one, each landing where it was planned.
    assert_eq!(r.landings.len(), 11, "{scenario}: {:?}", r.landings);
    for l in &r.landings {
        assert!(l.error < 0.03, "{scenario}: landing {l:?}");
    }
    assert!((r.distance - 2.0).abs() < 0.1, "{scenario}: walked {:.3} m", r.distance);
    assert!(r.max_foot_slip < 0.05);
}

#[test]
fn g1_walks_the_ten_steps_on_flat_ground() {
    walks_the_ten_steps("g1-walk");
}

#[test]
fn g1_walks_the_ten_steps_up_the_5_degree_ramp() {
    walks_the_ten_steps("g1-walk-pitch5");
}

#[test]
fn g1_walks_the_ten_steps_across_the_10_degree_side_slope() {
    walks_the_ten_steps("g1-walk-roll10");
}

#[test]
fn g1_stand_survives_an_8_ns_sagittal_push_on_the_pelvis() {
    // 160 N for 50 ms, 1 s after the controller takes over.
    let push = PelvisPush::impulse(8.0, 1.0, 0.05, false);
    let r = walk("g1-stand", Some(push));
    assert!(r.survived(), "{:?}", r.outcome);
    // It stands still again at the end: the COM back over the feet.
    let last = r.trace.com_velocity.last().unwrap();
    assert!(last[0].abs() < 0.05, "COM still moving at {last:?}");
    assert!(r.max_foot_slip < 0.05);
}

#[test]
fn a_push_far_beyond_the_threshold_is_a_fall_with_its_reason() {
    // 40 N·s: four times the ankle-strategy limit of ~11 N·s.
    let push = PelvisPush::impulse(40.0, 1.0, 0.1, false);
    let r = walk("g1-stand", Some(push));
    let WalkOutcome::Fell { time, reason } = &r.outcome else {
        panic!("survived a 40 N·s push: {:?}", r.outcome)
    };
    assert!(*time > 1.0 && *time < 4.0, "fell at {time}");
    // One of DESIGN §11's four rules (the WBC finds no solution while the robot
    // tips over, or it falls), never a controller or plant error.
    assert!(
        matches!(
            reason,
            FallReason::PelvisLow { .. }
                | FallReason::NonFootContact
                | FallReason::FootSlip { .. }
                | FallReason::WbcUnsolved { .. }
        ),
        "a fall by DESIGN's rules, not an error: {reason:?}"
    );
    assert!(!reason.describe().is_empty());
}

#[test]
fn the_stack_retunes_its_wbc_live_and_refuses_a_setup_field() {
    let scenario = poise_sim::humanoid::HumanoidScenario::preset("g1-stand").unwrap();
    let config = poise_sim::humanoid::WalkConfig::new(scenario.clone());
    let (plant, _) = poise_sim::humanoid::settled_g1(&scenario.terrain, 0.0, config.plant_dt).unwrap();
    let mut controller = poise_sim::humanoid::walking_controller(&config, &plant).unwrap();
    let built = controller.stack().wbc().config().clone();
    let retuned = built.clone().com_kp(80.0).weights(built.weights.posture(0.5));
    controller.update_wbc_config(retuned.clone()).unwrap();
    assert_eq!(controller.stack().wbc().config(), &retuned);
    let moved = retuned.clone().min_normal_force(5.0);
    assert!(matches!(
        controller.update_wbc_config(moved),
        Err(poise_humanoid::WalkingError::Stack(poise_humanoid::StackError::Wbc(
            poise_wbc::WbcError::SetupFieldChanged(poise_settings::SetupFieldChanged {
                field: "min_normal_force"
            })
        )))
    ));
    assert_eq!(
        controller.stack().wbc().config(),
        &retuned,
        "a refused update keeps the settings"
    );
}
