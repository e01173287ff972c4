//! The humanoid stack of DESIGN §11 (gait → MPC D at 100 Hz → WBC at 1 kHz) holds G1
//! standing on the multibody plant: the first closed loop of the full chain. Walking
//! is issue 8's remaining work; this checks the chain's plumbing and its statics:
//! the COM stays put over the sole centres, the measured COP stays under it, and every
//! WBC tick solves.

use nalgebra::Vector3;
use poise_sim::humanoid::{GaitPlan, HumanoidStack, RobotState, StackConfig};
use poise_sim::multibody::{MultibodyPlant, PdPosture, PlantConfig, Robot, Terrain};
use poise_sim::StepTiming;
use poise_wbc::{WbcConfig, WbcStatus};

#[test]
fn g1_stands_under_the_mpc_and_the_whole_body_controller() {
    let model = Robot::G1.model().unwrap();
    let q0 = Robot::G1.standing(&model);
    let config = PlantConfig {
        imu_link: Some(Robot::G1.imu_link().into()),
        ..PlantConfig::default()
    };
    let mut plant = MultibodyPlant::new(model.clone(), &Robot::G1.contacts(), Terrain::flat(), &config).unwrap();
    plant.reset_above_terrain(&q0, 0.002).unwrap();
    // Land with the PD posture first (0.5 s).
    let pd = PdPosture::new(&model, q0.clone());
    let mut tau = vec![0.0; plant.actuated()];
    for _ in 0..1000 {
        pd.torque(plant.q(), plant.v(), &mut tau);
        plant.step(&tau).unwrap();
    }
    // The gait of standing: both sole centres, no step.
    let wbc = WbcConfig::default();
    let centre = |k: usize| {
        let c = &wbc.feet[k].corners;
        let mut m = c.iter().sum::<Vector3<f64>>() / 4.0;
        m.z = c[0].z;
        plant.data().o_m_f[plant.feet()[k].frame].act_point(&m)
    };
    let (left, right) = (centre(0), centre(1));
    let mut gait = GaitPlan::straight(0, 0.2, left.y - right.y, StepTiming::default(), [0.085, 0.025]);
    gait.initial = [[left.x, left.y], [right.x, right.y]];
    let stack_config = StackConfig::new(gait, 5.0);
    let mut stack = HumanoidStack::new(model, &plant.q().clone(), stack_config).unwrap();
    let t0 = plant.time();
    let target = 0.5 * (left + right);
    let mut solved = 0;
    for k in 0..3000 {
        if k % 2 == 0 {
            let (q, v) = (plant.q().clone(), plant.v().clone());
            let state = RobotState {
                t: plant.time() - t0,
                q: &q,
                v: &v,
                com: plant.com(),
                com_velocity: plant.com_velocity(),
                com_acceleration: plant.com_acceleration(),
                cop: plant.cop(),
                foot_force: [plant.foot_load(0), plant.foot_load(1)],
            };
            tau.copy_from_slice(stack.step(&state).unwrap().as_slice());
            solved += usize::from(stack.wbc().output().status == WbcStatus::Solved);
        }
        plant.step(&tau).unwrap();
        assert!(
            !plant.non_foot_contact(),
            "non-foot contact at {:.3} s",
            plant.time() - t0
        );
    }
    assert_eq!(solved, 1500, "every WBC tick solves");
    // After 1.5 s the COM rests over the middle of the soles, the COP under it.
    let (com, cop) = (plant.com(), plant.cop().unwrap());
    assert!(
        (com.xy() - target.xy()).norm() < 0.01,
        "COM {com} vs sole centres {target}"
    );
    assert!((cop.xy() - com.xy()).norm() < 0.005, "COP {cop} vs COM {com}");
    assert!(
        plant.com_velocity().norm() < 0.01,
        "COM still moving: {}",
        plant.com_velocity()
    );
    assert!((stack.com_height() - (com.z - target.z)).abs() < 0.01);
}
