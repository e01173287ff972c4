//! The walking controller through its public API (DESIGN §12), on poise's plant:
//! `run_walk` (what `poise walk` runs) and a loop written against the API alone
//! give the same torques tick for tick; a robot described by hand
//! (simple_humanoid, no G1 constant in the controller) stands and walks; a bad
//! observation is a typed error and the next good one works; the controller walks
//! without foot sensors too, and refuses a new walk while it walks.

use nalgebra::DVector;
use poise_humanoid::{Observation, ObservationError, WalkingError};
use poise_rbd::Robot;
use poise_sim::humanoid::{
    run_walk, settled, walking_controller, HumanoidScenario, PlantReadout, WalkConfig, WalkObserver,
};
use poise_sim::multibody::MultibodyPlant;

/// Every torque the plant applied, step by step.
struct Torques(Vec<DVector<f64>>);
impl WalkObserver for Torques {
    fn on_step(&mut self, plant: &MultibodyPlant, _controller: &poise_humanoid::WalkingController) {
        self.0.push(plant.applied_torque().clone());
    }
}

fn scenario(name: &str, steps: usize) -> HumanoidScenario {
    let mut s = HumanoidScenario::preset(name).unwrap();
    s.steps = steps;
    s.rest = 0.5;
    s
}

#[test]
fn the_api_loop_equals_run_walk_tick_for_tick() {
    let config = WalkConfig::new(scenario("g1-walk", 2));
    let mut recorded = Torques(Vec::new());
    let result = run_walk(&config, &mut recorded).unwrap();
    assert!(result.survived(), "{:?}", result.outcome);

    let (mut plant, _) = settled(config.robot, &config.scenario.terrain, config.settle, config.plant_dt).unwrap();
    let mut controller = poise_humanoid::WalkingController::new(
        {
            let mut d = poise_humanoid::RobotDescription::builtin(Robot::G1).unwrap();
            d.set_standing(plant.q().clone()).unwrap();
            d
        },
        config.walking_config(),
    )
    .unwrap();
    controller.walk(2, config.scenario.step_length, None).unwrap();
    let mut readout = PlantReadout::new(&plant);
    let t0 = plant.time();
    let mut tau = vec![0.0; plant.actuated()];
    assert!(recorded.0.len() > 6000);
    for (step, expected) in recorded.0.iter().enumerate() {
        if step % 2 == 0 {
            let command = controller.step(&readout.read(&plant, plant.time() - t0)).unwrap();
            tau.copy_from_slice(command.tau.as_slice());
        }
        plant.step(&tau).unwrap();
        assert_eq!(plant.applied_torque(), expected, "plant step {step}");
    }
}

#[test]
fn a_bad_observation_is_refused_and_the_next_good_one_works() {
    let config = WalkConfig::new(scenario("g1-stand", 0));
    let (mut plant, _) = settled(config.robot, "flat", 0.2, config.plant_dt).unwrap();
    let mut controller = walking_controller(&config, &plant).unwrap();
    let mut readout = PlantReadout::new(&plant);
    let t0 = plant.time();
    let mut tau = vec![0.0; plant.actuated()];
    for step in 0..400 {
        let t = plant.time() - t0;
        if step % 2 == 0 {
            if step == 100 {
                let mut q = plant.q().clone();
                q[9] = f64::NAN;
                let v = plant.v().clone();
                let bad = Observation {
                    t,
                    q: &q,
                    v: &v,
                    foot_wrenches: None,
                };
                let err = controller.step(&bad).unwrap_err();
                assert!(
                    matches!(err, WalkingError::Observation(ObservationError::NonFinite("q"))),
                    "{err}"
                );
                let short = DVector::zeros(3);
                let bad = Observation { q: &short, ..bad };
                assert!(matches!(
                    controller.step(&bad),
                    Err(WalkingError::Observation(ObservationError::Size { what: "q", .. }))
                ));
                let mut q = plant.q().clone();
                q[6] = 3.0;
                let bad = Observation { q: &q, ..bad };
                assert!(matches!(
                    controller.step(&bad),
                    Err(WalkingError::Observation(ObservationError::Quaternion { .. }))
                ));
            }
            let command = controller.step(&readout.read(&plant, t)).unwrap();
            tau.copy_from_slice(command.tau.as_slice());
            assert!(command.tau.iter().all(|x| x.is_finite()));
            if step == 102 {
                let stale = readout.read(&plant, t - 0.5);
                assert!(matches!(
                    controller.step(&stale),
                    Err(WalkingError::Observation(ObservationError::Time { .. }))
                ));
            }
        }
        plant.step(&tau).unwrap();
    }
    assert!(!plant.non_foot_contact());
    assert!(controller.is_standing());
}

#[test]
fn g1_walks_without_foot_sensors_and_refuses_a_walk_while_walking() {
    let config = WalkConfig::new(scenario("g1-walk", 0));
    let (mut plant, _) = settled(config.robot, "flat", config.settle, config.plant_dt).unwrap();
    let mut controller = walking_controller(&config, &plant).unwrap();
    let (mut q, mut v) = (plant.q().clone(), plant.v().clone());
    let t0 = plant.time();
    let x0 = plant.com().x;
    let mut tau = vec![0.0; plant.actuated()];
    let mut walking = false;
    // 1 s standing, then 2 steps of 0.15 m (1 s + 3 × 0.8 s), 0.6 s to settle.
    for step in 0..10_000 {
        let t = plant.time() - t0;
        if step % 2 == 0 {
            q.copy_from(plant.q());
            v.copy_from(plant.v());
            let obs = Observation {
                t,
                q: &q,
                v: &v,
                foot_wrenches: None,
            };
            tau.copy_from_slice(controller.step(&obs).unwrap().tau.as_slice());
            if !walking && t >= 1.0 {
                controller.walk(2, 0.15, None).unwrap();
                walking = true;
            }
            if walking && (2.5..2.6).contains(&t) {
                assert!(matches!(controller.walk(1, 0.1, None), Err(WalkingError::NotStanding)));
            }
        }
        plant.step(&tau).unwrap();
        assert!(!plant.non_foot_contact(), "fell at t = {:.3}", plant.time() - t0);
    }
    assert!(controller.is_standing());
    let walked = plant.com().x - x0;
    assert!((walked - 0.3).abs() < 0.05, "walked {walked:.3} m");
}

/// simple_humanoid described by hand, as a user describes their robot: its URDF
/// model, its feet and standing posture from the registry, and torque limits of at
/// least 300 N m on every joint (on the plant too), settled on the plant: with the URDF's own (8 N m
/// wrists, 30 N m ankles and waist on a 131 kg robot) the whole-body QP saturates
/// five joints in its first tick and drives the COP onto a toe.
fn simple_humanoid() -> (poise_humanoid::RobotDescription, MultibodyPlant) {
    let robot = Robot::SimpleHumanoid;
    let mut model = robot.model().unwrap();
    for limit in model.effort_limit.iter_mut().skip(6) {
        *limit = limit.max(300.0);
    }
    let feet: Vec<_> = robot
        .feet()
        .iter()
        .map(|f| poise_wbc::FootConfig::from_foot(f).unwrap())
        .collect();
    let standing = robot.standing(&model);
    let mut description = poise_humanoid::RobotDescription::new(
        "simple_humanoid, by hand",
        model.clone(),
        [feet[0].clone(), feet[1].clone()],
        standing.clone(),
    )
    .unwrap();
    let config = poise_sim::multibody::PlantConfig {
        dt: 5e-4,
        ..Default::default()
    };
    let geometry = poise_sim::multibody::ContactGeometry::of(robot);
    let terrain = poise_sim::multibody::Terrain::flat();
    let mut plant = MultibodyPlant::new(model, &geometry, terrain, &config).unwrap();
    plant.reset_above_terrain(&standing, 0.002).unwrap();
    // Settled for 0.5 s on its PD posture; the posture it settled in is the one the
    // controller holds.
    let pd = poise_humanoid::PdPosture::new(plant.model(), standing);
    let mut tau = vec![0.0; plant.actuated()];
    for _ in 0..1000 {
        pd.torque(plant.q(), plant.v(), &mut tau);
        plant.step(&tau).unwrap();
    }
    description.set_standing(plant.q().clone()).unwrap();
    (description, plant)
}

#[test]
fn simple_humanoid_stands_from_its_own_description() {
    let (description, mut plant) = simple_humanoid();
    let mut tau = vec![0.0; plant.actuated()];
    let config = poise_humanoid::WalkingConfig::default();
    let mut controller = poise_humanoid::WalkingController::new(description, config).unwrap();
    let mut readout = PlantReadout::new(&plant);
    let (t0, com0) = (plant.time(), plant.com());
    let (mut worst_cop, mut worst_com) = (0.0f64, 0.0f64);
    // 3 s standing.
    for step in 0..6000 {
        let t = plant.time() - t0;
        if step % 2 == 0 {
            let command = controller.step(&readout.read(&plant, t)).unwrap();
            tau.copy_from_slice(command.tau.as_slice());
            assert_eq!(
                controller.stack().wbc().output().status,
                poise_wbc::WbcStatus::Solved,
                "t = {t:.3}"
            );
        }
        plant.step(&tau).unwrap();
        assert!(!plant.non_foot_contact(), "fell at t = {:.3}", plant.time() - t0);
        let cop = plant.cop().expect("standing on its feet");
        let support = controller.support_polygon();
        for axis in 0..2 {
            let [lo, hi] = support[axis];
            worst_cop = worst_cop.max(lo - cop[axis]).max(cop[axis] - hi);
        }
        worst_com = worst_com.max((plant.com() - com0).xy().norm());
    }
    assert!(controller.is_standing());
    assert!(worst_cop <= 0.0, "the COP left the support box by {worst_cop:.3} m");
    assert!(worst_com < 0.02, "the COM drifted {worst_com:.3} m");
}

/// Four steps of 5 cm with a 3 cm swing apex, then standing. (With 10 cm steps it
/// falls in the third single support: its 160 N m knees and hips carry a 131 kg
/// robot on one leg; G1's defaults are not its gait.)
#[test]
fn simple_humanoid_walks_four_steps_from_its_own_description() {
    let (description, mut plant) = simple_humanoid();
    let mut tau = vec![0.0; plant.actuated()];
    let config = poise_humanoid::WalkingConfig::default().swing_apex(0.03);
    let mut controller = poise_humanoid::WalkingController::new(description, config).unwrap();
    let mut readout = PlantReadout::new(&plant);
    let (t0, x0) = (plant.time(), plant.com().x);
    let mut landings = 0;
    let mut was = [true; 2];
    // 0.5 s standing, then 1 s + 5 × 0.8 s of walk, 1.5 s standing.
    for step in 0..14_000 {
        let t = plant.time() - t0;
        if step == 1000 {
            controller.walk(4, 0.05, None).unwrap();
        }
        if step % 2 == 0 {
            let command = controller.step(&readout.read(&plant, t)).unwrap();
            tau.copy_from_slice(command.tau.as_slice());
            let stance = controller.stance();
            landings += (0..2).filter(|&k| stance[k] && !was[k]).count();
            was = stance;
        }
        plant.step(&tau).unwrap();
        assert!(!plant.non_foot_contact(), "fell at t = {:.3}", plant.time() - t0);
    }
    assert!(controller.is_standing());
    assert_eq!(landings, 5, "four steps and the closing one");
    let walked = plant.com().x - x0;
    assert!((walked - 0.2).abs() < 0.03, "walked {walked:.3} m");
}

/// A controller that takes over mid-run (the first one lost, the robot on the
/// safe hold for a second): built on the run's standing posture, it stands the
/// robot from where the hold left it, its WBC solving every tick. (Taken over
/// mid-walk, the robot is still moving when the hold engages and topples
/// forward on it within a second: catching that takes a step, not a stand.)
#[test]
fn a_controller_that_takes_over_from_the_safe_hold_stands_the_robot() {
    let config = WalkConfig::new(scenario("g1-stand", 0));
    let (mut plant, posture) = settled(config.robot, "flat", config.settle, config.plant_dt).unwrap();
    let standing = plant.q().clone();
    let mut first = walking_controller(&config, &plant).unwrap();
    let mut hold = poise_humanoid::SafeHold::new(plant.model(), posture);
    let mut joined = poise_sim::humanoid::walking_controller_at(&config, &standing).unwrap();
    let mut readout = PlantReadout::new(&plant);
    let t0 = plant.time();
    let mut tau = vec![0.0; plant.actuated()];
    let (lost, back, end) = (1.0, 2.0, 4.0);
    let mut step = 0usize;
    while plant.time() - t0 < end {
        let t = plant.time() - t0;
        if t < lost {
            if step % 2 == 0 {
                tau.copy_from_slice(first.step(&readout.read(&plant, t)).unwrap().tau.as_slice());
            }
        } else if t < back {
            hold.torque(t, plant.q(), plant.v(), &mut tau);
        } else if step % 2 == 0 {
            let command = joined.step(&readout.read(&plant, t)).unwrap();
            tau.copy_from_slice(command.tau.as_slice());
            let status = joined.stack().wbc().output().status;
            assert_eq!(status, poise_wbc::WbcStatus::Solved, "WBC at t = {t:.3} s");
        }
        plant.step(&tau).unwrap();
        step += 1;
    }
    let (dx, dz) = (plant.q()[0] - standing[0], plant.q()[2] - standing[2]);
    assert!(
        dx.abs() < 0.03 && dz.abs() < 0.03,
        "pelvis moved {dx:+.3} m, {dz:+.3} m from standing"
    );
}
