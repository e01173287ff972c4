//! The state estimator (DESIGN §13) against the plant's ground truth: fed from
//! the plant's sensors while the controller walks G1 on the truth, it tracks the
//! base velocity and the COM; the controller walks from its sensors alone
//! (`WalkingController::step_sensors`); a bad reading is refused and the next
//! good one works.

use nalgebra::{DVector, Quaternion, UnitQuaternion, Vector3};
use poise_humanoid::{ObservationError, StateEstimator, WalkingController, WalkingError};
use poise_rbd::{Data, Model};
use poise_sim::humanoid::{settled, walking_controller, HumanoidScenario, PlantReadout, WalkConfig};
use poise_sim::multibody::{MultibodyPlant, SensorNoise, SensorPreset, Sensors};

fn scenario(name: &str, steps: usize) -> HumanoidScenario {
    let mut s = HumanoidScenario::preset(name).unwrap();
    s.steps = steps;
    s.rest = 0.5;
    s
}

/// COM and COM velocity (world) of (q, v).
fn com(model: &Model, data: &mut Data, q: &DVector<f64>, v: &DVector<f64>) -> (Vector3<f64>, Vector3<f64>) {
    poise_rbd::compute_drift_kinematics(model, data, q, v).unwrap();
    poise_rbd::center_of_mass_and_velocity(model, data)
}

/// The base's world velocity of v (base frame) at the orientation in q.
fn base_velocity(q: &DVector<f64>, v: &DVector<f64>) -> Vector3<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[6], q[3], q[4], q[5])) * Vector3::new(v[0], v[1], v[2])
}

fn estimator_for(controller: &WalkingController, plant: &MultibodyPlant) -> StateEstimator {
    let model = plant.model();
    let feet = controller
        .robot()
        .feet()
        .clone()
        .map(|f| model.frame_id(&f.frame).unwrap());
    StateEstimator::new(
        model,
        feet,
        controller.stack().sole_centers(),
        controller.robot().imu_placement(),
        plant.q().fixed_rows::<3>(0).into_owned(),
        Default::default(),
    )
}

/// Errors (base velocity m/s, COM m, COM velocity m/s) of an estimator fed from
/// `noise`'s sensors while the controller walks on the truth: the largest while
/// both feet are down before the first step, the largest and the RMS over the
/// whole walk.
#[derive(Debug, Default)]
struct Tracking {
    standing: [f64; 3],
    walk: [f64; 3],
    walk_rms: [f64; 3],
    /// The fraction of the walk's ticks whose base velocity is within 1 cm/s.
    walk_within_1cm_s: f64,
}

fn track(name: &str, steps: usize, noise: Option<SensorNoise>) -> Tracking {
    let config = WalkConfig::new(scenario(name, steps));
    let (mut plant, _) = settled(config.robot, &config.scenario.terrain, config.settle, config.plant_dt).unwrap();
    let mut controller = walking_controller(&config, &plant).unwrap();
    let model = plant.model().clone();
    let mut estimator = estimator_for(&controller, &plant);
    let mut sensors = Sensors::new(&plant, noise);
    let mut readout = PlantReadout::new(&plant);
    let (mut q, mut v) = (plant.q().clone(), plant.v().clone());
    let (mut data, mut data_truth) = (Data::new(&model), Data::new(&model));
    let t0 = plant.time();
    let gait = controller.stack().gait().clone();
    let first_lift = gait.timing.initial_double_support;
    let duration = gait.end_of_walk() + config.scenario.rest;
    let mut tau = vec![0.0; plant.actuated()];
    let mut out = Tracking::default();
    let mut ticks = 0.0;
    let mut step = 0;
    while plant.time() - t0 < duration {
        let t = plant.time() - t0;
        if step % 2 == 0 {
            let m = sensors.read(&plant).clone();
            let wrenches = [m.foot_wrench[0], m.foot_wrench[1]];
            estimator
                .update(&m.reading(t, &wrenches), controller.stance(), &mut q, &mut v)
                .unwrap();
            tau.copy_from_slice(controller.step(&readout.read(&plant, t)).unwrap().tau.as_slice());
            // From the second reading on (the first has no rates yet).
            if step > 0 {
                let (c, cv) = com(&model, &mut data, &q, &v);
                let (ct, cvt) = com(&model, &mut data_truth, plant.q(), plant.v());
                let e = [
                    (base_velocity(&q, &v) - base_velocity(plant.q(), plant.v())).norm(),
                    (c - ct).norm(),
                    (cv - cvt).norm(),
                ];
                ticks += 1.0;
                if e[0] <= 0.01 {
                    out.walk_within_1cm_s += 1.0;
                }
                for (i, e) in e.iter().enumerate() {
                    out.walk[i] = out.walk[i].max(*e);
                    out.walk_rms[i] += e * e;
                    if t < first_lift {
                        out.standing[i] = out.standing[i].max(*e);
                    }
                }
            }
        }
        plant.step(&tau).unwrap();
        step += 1;
    }
    out.walk_rms = out.walk_rms.map(|sum| (sum / ticks).sqrt());
    out.walk_within_1cm_s /= ticks;
    out
}

/// Ideal sensors over four steps: the COM within issue 19's 5 mm, and the base
/// velocity within its 1 cm/s in RMS and at 99.5 % of the ticks (7 of 5 700 are
/// not: the plant jolts the pelvis at a few MPC ticks, its angular velocity
/// changing by up to 0.9 rad/s within one control period, where the gyro's mean
/// over the period is far from the rate at its end; 2.7 cm/s at worst).
#[test]
fn with_ideal_sensors_the_estimate_tracks_the_truth() {
    let e = track("g1-walk", 4, None);
    eprintln!("ideal sensors: {e:?}");
    assert!(
        e.standing[0] <= 0.01,
        "standing: base velocity off by {:.4} m/s",
        e.standing[0]
    );
    assert!(e.standing[1] <= 0.005, "standing: COM off by {:.4} m", e.standing[1]);
    assert!(e.walk[1] <= 0.005, "walking: COM off by {:.4} m", e.walk[1]);
    assert!(
        e.walk_rms[0] <= 0.01,
        "walking: base velocity off by {:.4} m/s RMS",
        e.walk_rms[0]
    );
    assert!(
        e.walk_rms[2] <= 0.01,
        "walking: COM velocity off by {:.4} m/s RMS",
        e.walk_rms[2]
    );
    assert!(
        e.walk_within_1cm_s >= 0.995,
        "walking: base velocity within 1 cm/s at {:.2} % of the ticks",
        100.0 * e.walk_within_1cm_s
    );
    assert!(e.walk[0] <= 0.035, "walking: base velocity off by {:.4} m/s", e.walk[0]);
}

/// Realistic sensors (`SensorPreset::Realistic`: white noise, biases, offsets,
/// quantised encoders, one read of delay): within 1 cm/s and 5 mm standing, and
/// over the walk within issue 19's 5 cm/s and 2 cm.
#[test]
fn with_realistic_sensors_the_estimate_tracks_the_truth() {
    let e = track("g1-walk", 4, SensorPreset::Realistic.noise(1e-3, 7));
    eprintln!("realistic sensors: {e:?}");
    assert!(e.standing[0] <= 0.01 && e.standing[1] <= 0.005, "standing: {e:?}");
    assert!(e.walk[0] <= 0.05, "walking: base velocity off by {:.4} m/s", e.walk[0]);
    assert!(e.walk[1] <= 0.02, "walking: COM off by {:.4} m", e.walk[1]);
}

/// Sixty seconds of standing (on the posture's PD) with realistic sensors: the
/// estimated base height and tilt stay on the truth (no drift: the legs'
/// kinematics hold the height, the IMU's orientation the tilt).
#[test]
fn standing_sixty_seconds_the_height_and_tilt_do_not_drift() {
    let config = WalkConfig::new(scenario("g1-stand", 0));
    let (mut plant, q0) = settled(config.robot, "flat", config.settle, config.plant_dt).unwrap();
    let controller = walking_controller(&config, &plant).unwrap();
    let mut estimator = estimator_for(&controller, &plant);
    let mut sensors = Sensors::new(&plant, SensorPreset::Realistic.noise(1e-3, 3));
    let pd = poise_humanoid::PdPosture::new(plant.model(), q0);
    let (mut q, mut v) = (plant.q().clone(), plant.v().clone());
    let mut tau = vec![0.0; plant.actuated()];
    let orientation = |q: &DVector<f64>| UnitQuaternion::from_quaternion(Quaternion::new(q[6], q[3], q[4], q[5]));
    // Per 10 s window: the largest height error (m) and tilt error (rad).
    let mut windows = [[0.0f64; 2]; 6];
    let t0 = plant.time();
    let mut step = 0usize;
    while plant.time() - t0 < 60.0 {
        let t = plant.time() - t0;
        if step % 2 == 0 {
            let m = sensors.read(&plant).clone();
            let wrenches = [m.foot_wrench[0], m.foot_wrench[1]];
            estimator
                .update(&m.reading(t, &wrenches), [true, true], &mut q, &mut v)
                .unwrap();
            let window = &mut windows[((t / 10.0) as usize).min(5)];
            let z = Vector3::z();
            let tilt = (orientation(&q) * z).angle(&(orientation(plant.q()) * z));
            window[0] = window[0].max((q[2] - plant.q()[2]).abs());
            window[1] = window[1].max(tilt);
        }
        pd.torque(plant.q(), plant.v(), &mut tau);
        plant.step(&tau).unwrap();
        step += 1;
    }
    eprintln!("per 10 s, largest height (m) and tilt (rad) errors: {windows:?}");
    for [height, tilt] in windows {
        assert!(height <= 1e-3, "height off by {height:.5} m: {windows:?}");
        assert!(tilt <= 0.5f64.to_radians(), "tilt off by {tilt:.5} rad: {windows:?}");
    }
    // Settled after the first 20 s (the attitude filter converges, the feet sink
    // into their contact springs): the last 40 s add at most 0.1 mm and 1 mrad.
    let (settled, last) = (windows[2], windows[5]);
    assert!(
        last[0] <= settled[0] + 1e-4 && last[1] <= settled[1] + 1e-3,
        "drifting: {windows:?}"
    );
}

/// Walks `steps` of scenario `name` from the sensors alone (the controller's
/// `step_sensors`, never the truth); the distance walked, or how it failed.
fn walk_blind(name: &str, steps: usize, noise: Option<SensorNoise>) -> Result<f64, String> {
    let config = WalkConfig::new(scenario(name, steps));
    let (mut plant, _) = settled(config.robot, &config.scenario.terrain, config.settle, config.plant_dt).unwrap();
    let mut controller = walking_controller(&config, &plant).unwrap();
    let mut sensors = Sensors::new(&plant, noise);
    let t0 = plant.time();
    let duration = controller.stack().gait().end_of_walk() + config.scenario.rest;
    let mut tau = vec![0.0; plant.actuated()];
    let (start_x, height) = (plant.q()[0], plant.q()[2]);
    let mut step = 0;
    while plant.time() - t0 < duration {
        let t = plant.time() - t0;
        if step % 2 == 0 {
            let m = sensors.read(&plant).clone();
            let wrenches = [m.foot_wrench[0], m.foot_wrench[1]];
            let command = controller
                .step_sensors(&m.reading(t, &wrenches))
                .map_err(|e| format!("t = {t:.3}: {e}"))?;
            tau.copy_from_slice(command.tau.as_slice());
        }
        plant.step(&tau).map_err(|e| e.to_string())?;
        if plant.q()[2] - plant.terrain().height_at(plant.q()[0], plant.q()[1]) < 0.7 * height {
            return Err(format!("fell at t = {t:.3} s"));
        }
        step += 1;
    }
    Ok(plant.q()[0] - start_x)
}

/// Blind, realistic sensors (seed 1, `poise walk --state estimated`'s default):
/// G1 walks the scenarios' ten steps on flat ground, up the 5° ramp and along
/// the 10° side slope.
#[test]
fn g1_walks_from_realistic_sensors_alone_on_the_three_terrains() {
    for name in ["g1-walk", "g1-walk-pitch5", "g1-walk-roll10"] {
        let walked =
            walk_blind(name, 10, SensorPreset::Realistic.noise(1e-3, 1)).unwrap_or_else(|e| panic!("{name}: {e}"));
        // Ten 0.2 m steps (the closing one included).
        assert!(walked > 1.9, "{name}: walked {walked:.3} m");
    }
}

/// A reading with a NaN, a wrong size or an old time is a typed error, and the
/// controller takes the next good reading.
#[test]
fn a_bad_reading_is_refused_and_the_next_good_one_works() {
    let config = WalkConfig::new(scenario("g1-stand", 0));
    let (plant, _) = settled(config.robot, "flat", 0.2, config.plant_dt).unwrap();
    let mut controller = walking_controller(&config, &plant).unwrap();
    let mut sensors = Sensors::new(&plant, None);
    let m = sensors.read(&plant).clone();
    let wrenches = [m.foot_wrench[0], m.foot_wrench[1]];
    controller.step_sensors(&m.reading(0.001, &wrenches)).unwrap();
    let mut bad = m.clone();
    bad.imu_angular_velocity.x = f64::NAN;
    assert!(matches!(
        controller.step_sensors(&bad.reading(0.002, &wrenches)),
        Err(WalkingError::Observation(ObservationError::NonFinite(
            "imu_angular_velocity"
        )))
    ));
    let mut short = m.clone();
    short.joint_position = DVector::zeros(3);
    assert!(matches!(
        controller.step_sensors(&short.reading(0.002, &wrenches)),
        Err(WalkingError::Observation(ObservationError::Size { got: 3, .. }))
    ));
    assert!(matches!(
        controller.step_sensors(&m.reading(0.001, &wrenches)),
        Err(WalkingError::Observation(ObservationError::Time { .. }))
    ));
    let mut nan_wrench = wrenches;
    nan_wrench[1][2] = f64::NAN;
    assert!(controller.step_sensors(&m.reading(0.002, &nan_wrench)).is_err());
    let tau = controller
        .step_sensors(&m.reading(0.002, &wrenches))
        .unwrap()
        .tau
        .clone();
    assert!(tau.iter().all(|x| x.is_finite()) && tau.iter().any(|x| *x != 0.0));
}
