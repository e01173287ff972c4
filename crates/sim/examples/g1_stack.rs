//! G1 on the multibody plant driven by the humanoid stack (MPC D at 100 Hz + WBC at
//! 1 kHz), standing (0 steps) or walking `steps` steps of 0.2 m, with an optional
//! 50 ms sagittal pelvis push 2 s in. Work in progress (issue 8): standing holds
//! (`crates/sim/tests/humanoid.rs`); pushes and walking do not yet.
//! `cargo run --release -p poise-sim --example g1_stack -- [steps] [impulse N·s]`

use nalgebra::Vector3;
use poise_sim::humanoid::{GaitPlan, HumanoidStack, RobotState, StackConfig};
use poise_sim::multibody::{MultibodyPlant, PdPosture, PlantConfig, Robot, Terrain};
use poise_sim::{RunConfig, StepTiming};
use poise_wbc::WbcConfig;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let steps: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(0);
    let impulse: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let model = Robot::G1.model().unwrap();
    let q0 = Robot::G1.standing(&model);
    let config = PlantConfig {
        imu_link: Some(Robot::G1.imu_link().into()),
        ..PlantConfig::default()
    };
    let mut plant = MultibodyPlant::new(model.clone(), &Robot::G1.contacts(), Terrain::flat(), &config).unwrap();
    plant.reset_above_terrain(&q0, 0.002).unwrap();
    let pd = PdPosture::new(&model, q0.clone());
    let mut tau = vec![0.0; plant.actuated()];
    for _ in 0..1000 {
        pd.torque(plant.q(), plant.v(), &mut tau);
        plant.step(&tau).unwrap();
    }
    // Feet of the settled robot.
    let centers: Vec<Vector3<f64>> = poise_wbc::WbcConfig::default()
        .feet
        .iter()
        .map(|f| {
            let mut c = f.corners.iter().sum::<Vector3<f64>>() / 4.0;
            c.z = f.corners[0].z;
            c
        })
        .collect();
    let feet: Vec<Vector3<f64>> = plant
        .feet()
        .iter()
        .zip(&centers)
        .map(|(f, c)| plant.data().o_m_f[f.frame].act_point(c))
        .collect();
    let width = feet[0].y - feet[1].y;
    let x0 = 0.5 * (feet[0].x + feet[1].x);
    let mut gait = GaitPlan::straight(steps, 0.2, width, StepTiming::default(), [0.085, 0.025]);
    for p in gait.initial.iter_mut().chain(gait.steps.iter_mut()) {
        p[0] += x0;
    }
    let duration = gait.end_of_walk() + 4.0;
    let stack_config = StackConfig {
        mpc: {
            let mut c = RunConfig::default();
            c.params.r = std::env::var("R").ok().and_then(|s| s.parse().ok()).unwrap_or(1e-6);
            c
        },
        wbc: WbcConfig::default(),
        gait: gait.clone(),
        duration,
        swing_apex: 0.05,
        wbc_dt: 1e-3,
    };
    let mut stack = HumanoidStack::new(model.clone(), &plant.q().clone(), stack_config).unwrap();
    println!("zc {:.3} width {width:.3}", stack.com_height());
    let t_start = plant.time();
    if impulse > 0.0 {
        plant
            .add_push(
                "pelvis",
                Vector3::new(impulse / 0.05, 0.0, 0.0),
                Vector3::zeros(),
                t_start + 2.0,
                0.05,
            )
            .unwrap();
    }
    let z0 = plant.com().z;
    let mut times = Vec::new();
    let steps_total = ((duration - 0.5) / plant.dt()) as usize;
    for k in 0..steps_total {
        if k % 2 == 0 {
            let (q, v) = (plant.q().clone(), plant.v().clone());
            let s = RobotState {
                t: plant.time() - t_start,
                q: &q,
                v: &v,
                com: plant.com(),
                com_velocity: plant.com_velocity(),
                com_acceleration: plant.com_acceleration(),
                cop: plant.cop(),
            };
            let t0 = std::time::Instant::now();
            match stack.step(&s) {
                Ok(t) => tau.copy_from_slice(t.as_slice()),
                Err(e) => {
                    println!("stack error at {:.3}: {e}", s.t);
                    break;
                }
            }
            times.push(t0.elapsed().as_secs_f64() * 1e6);
        }
        plant.step(&tau).unwrap();
        if k % 1000 == 0 {
            println!(
                "t {:.2} com {:.3?} cop {:.3?} status {:?}",
                plant.time() - t_start,
                plant.com().as_slice(),
                plant.cop().map(|c| [c.x, c.y]),
                stack.wbc().output().status
            );
        }
        if plant.com().z < 0.6 * z0 || plant.non_foot_contact() {
            println!("FELL at t {:.3}", plant.time() - t_start);
            break;
        }
    }
    let feet: Vec<Vector3<f64>> = plant
        .feet()
        .iter()
        .map(|f| plant.data().o_m_f[f.frame].translation)
        .collect();
    println!(
        "final feet {:.3?} {:.3?} com {:.3?}",
        feet[0].as_slice(),
        feet[1].as_slice(),
        plant.com().as_slice()
    );
    times.sort_by(|a, b| a.partial_cmp(b).unwrap());
    println!(
        "stack tick median {:.0} µs p99 {:.0} µs",
        times[times.len() / 2],
        times[times.len() * 99 / 100]
    );
}
