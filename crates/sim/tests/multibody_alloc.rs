//! The multibody plant's step, its error paths and the sensor read allocate nothing
//! after construction (DESIGN §9, §10): a counting global allocator around them.

use nalgebra::Vector3;
use poise_humanoid::PdPosture;
use poise_sim::multibody::*;

#[global_allocator]
static ALLOCATOR: poise_test_support::CountingAllocator = poise_test_support::CountingAllocator;
use poise_test_support::{allocations_in, assert_the_counter_counts};

#[test]
fn plant_step_and_sensors_do_not_allocate() {
    assert_the_counter_counts();

    let model = Robot::G1.model().unwrap();
    let q = Robot::G1.standing(&model);
    let pd = PdPosture::new(&model, q.clone());
    let config = PlantConfig {
        joint_damping: 0.1,
        ..PlantConfig::default()
    };
    let terrain = Terrain::new(vec![
        Plane::flat(0.0),
        Plane::new(0.0, 0.05, 0.02, nalgebra::Vector2::new(0.5, 0.0)).unwrap(),
    ])
    .unwrap();
    let mut plant = MultibodyPlant::new(model, &ContactGeometry::of(Robot::G1), terrain, &config).unwrap();
    plant.reset_above_terrain(&q, 0.01).unwrap();
    plant
        .add_push("torso_link", Vector3::new(20.0, 0.0, 0.0), Vector3::zeros(), 0.01, 0.05)
        .unwrap();
    let mut sensors = Sensors::new(&plant, Some(SensorNoise::default()));
    let mut tau = vec![0.0; plant.actuated()];
    let mut bad = tau.clone();
    bad[0] = f64::NAN;

    let mut loaded = 0;
    let ((), n) = allocations_in(|| {
        for _ in 0..200 {
            pd.torque(plant.q(), plant.v(), &mut tau);
            plant.step(&tau).unwrap();
            std::hint::black_box(sensors.read(&plant));
            std::hint::black_box((
                plant.cop(),
                plant.foot_cops(),
                plant.com_acceleration(),
                plant.non_foot_contact(),
            ));
            loaded += plant.contacts().iter().filter(|c| c.in_contact).count();
            assert!(plant.step(&bad).is_err());
            assert!(plant.step(&tau[1..]).is_err());
            assert!(plant.set_dt(0.0).is_err());
            let params = *plant.contact_params();
            plant.set_contact_params(params.mu(0.7)).unwrap();
            assert!(plant.set_contact_params(params.stiffness(-1.0)).is_err());
            plant.set_contact_params(params).unwrap();
        }
    });
    assert_eq!(n, 0, "200 steps allocated {n} times");
    assert!(loaded > 0, "the feet touched down during the counted steps");
}
