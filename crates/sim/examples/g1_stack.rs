//! G1 on the multibody plant driven by the humanoid stack (MPC D at 100 Hz + WBC at
//! 1 kHz), standing (0 steps) or walking `steps` steps of 0.2 m, with an optional
//! 50 ms sagittal pelvis push 2 s in. Work in progress (issue 8): standing holds
//! (`crates/sim/tests/humanoid.rs`); pushes and walking do not yet.
//! `cargo run --release -p poise-sim --example g1_stack -- [steps] [impulse N·s]`

use nalgebra::Vector3;
use poise_sim::humanoid::{GaitPlan, HumanoidStack, Phase, RobotState, Side, StackConfig};
use poise_sim::multibody::{MultibodyPlant, PdPosture, PlantConfig, Robot, Terrain};
use poise_sim::StepTiming;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let steps: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(0);
    let impulse: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let model = Robot::G1.model().unwrap();
    let config = PlantConfig {
        imu_link: Some(Robot::G1.imu_link().into()),
        ..PlantConfig::default()
    };
    let mut plant = MultibodyPlant::new(
        model.clone(),
        &Robot::G1.contacts(),
        Terrain::preset(&std::env::var("TERRAIN").unwrap_or("flat".into())).unwrap(),
        &config,
    )
    .unwrap();
    let q0 = Robot::G1.standing_on(&mut plant).unwrap();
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
    let timing = StepTiming {
        weight_shift: 0.4,
        ..StepTiming::default()
    };
    let mut gait = GaitPlan::straight(steps, 0.2, width, timing, [0.085, 0.025]);
    for p in gait.initial.iter_mut().chain(gait.steps.iter_mut()) {
        p[0] += x0;
    }
    let duration = gait.end_of_walk() + 4.0;
    let mut stack_config = StackConfig::new(gait.clone(), duration);
    // Experiment overrides (unset: the stack's defaults).
    {
        let get = |name: &str| std::env::var(name).ok().and_then(|s| s.parse::<f64>().ok());
        let c = &mut stack_config;
        if let Some(v) = get("WBC_MU") {
            c.wbc.friction = v;
        }
        if let Some(v) = get("WBC_FMIN") {
            c.wbc.min_normal_force = v;
        }
        if let Some(v) = get("WBC_AM_W") {
            c.wbc.weights.angular_momentum = v;
        }
        if let Some(v) = get("WBC_AM_K") {
            c.wbc.angular_momentum_damping = v;
        }
        if let Some(v) = get("WBC_COP_W") {
            c.wbc.weights.cop = v;
        }
        if let Some(v) = get("WBC_CONTACT_DAMP") {
            c.wbc.contact_damping = v;
        }
        if let Some(v) = get("WBC_SWING_KP") {
            c.wbc.swing_kp = v;
            c.wbc.swing_kd = 2.0 * v.sqrt();
        }
        if let Some(v) = get("WBC_COM_KP") {
            c.wbc.com_kp = v;
            c.wbc.com_kd = 2.0 * v.sqrt();
        }
        if let Some(v) = get("MPC_R") {
            c.mpc.params.r = v;
        }
        if let Some(v) = get("MPC_PDMAX") {
            c.mpc.pd_max = v;
        }
        if let Some(v) = get("DFILT") {
            c.disturbance_filter = v;
        }
        if let Some(v) = get("TD_FORCE") {
            c.touchdown_force = v;
        }
        if let Some(v) = get("SS_MIN_FORCE") {
            c.single_support_min_force = v;
        }
    }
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
    let debug = std::env::var("DEBUG").is_ok();
    // DEBUG_EVERY: print every this many plant steps (0.5 ms each; default 20 = 10 ms),
    // DEBUG_FROM / DEBUG_TO: only between these times, s.
    let env_f = |name: &str, default: f64| std::env::var(name).ok().and_then(|s| s.parse().ok()).unwrap_or(default);
    let debug_every = env_f("DEBUG_EVERY", 20.0).max(1.0) as usize;
    let (debug_from, debug_to) = (env_f("DEBUG_FROM", f64::NEG_INFINITY), env_f("DEBUG_TO", f64::INFINITY));
    let mut times = Vec::new();
    let mut was_single = false;
    let mut max_err: f64 = 0.0;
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
                foot_force: [plant.foot_load(0), plant.foot_load(1)],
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
        // At each lift-off (double → single support) and at the end of the walk:
        // each sole centre's offset from its planned place (the foot that landed
        // last, after its double support; the lifting foot, after its whole stance).
        {
            let t = plant.time() - t_start;
            let single = matches!(gait.phase_at(t), Phase::Single { .. });
            let end = (t - gait.end_of_walk() - 0.5).abs() < 0.25 * plant.dt();
            if (single && !was_single) || end {
                let mut line = format!("L {t:.3}");
                for side in Side::BOTH {
                    let k = side.index();
                    let c = plant.data().o_m_f[plant.feet()[k].frame].act_point(&centers[k]);
                    let p = gait.foot_target(side, t - 1e-3);
                    let e = ((c.x - p[0]).powi(2) + (c.y - p[1]).powi(2)).sqrt();
                    line += &format!(" {side:?} err {:.3} (dx {:+.3} dy {:+.3})", e, c.x - p[0], c.y - p[1]);
                    max_err = max_err.max(e);
                }
                println!("{line}");
            }
            was_single = single;
        }
        let t_now = plant.time() - t_start;
        if debug && k % debug_every == 0 && t_now >= debug_from && t_now <= debug_to {
            let c = plant.cop().map(|c| [c.x, c.y]).unwrap_or([f64::NAN; 2]);
            let p = stack.cop_command();
            let (x, v, a) = (plant.com(), plant.com_velocity(), plant.com_acceleration());
            let ff: Vec<[f64; 6]> = plant
                .feet()
                .iter()
                .map(|f| {
                    let m = &plant.data().o_m_f[f.frame];
                    let r = nalgebra::Rotation3::from_matrix_unchecked(m.rotation).euler_angles();
                    [m.translation.x, m.translation.y, m.translation.z, r.0, r.1, r.2]
                        .map(|v| (v * 1000.0).round() / 1000.0)[..6]
                        .try_into()
                        .unwrap()
                })
                .collect();
            let eul = {
                let q = plant.q();
                nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[6], q[3], q[4], q[5]))
                    .euler_angles()
            };
            let cs: Vec<String> = plant
                .contacts()
                .iter()
                .filter(|c| c.foot.is_some())
                .map(|c| {
                    format!(
                        "{:.0}/{:.0}{}",
                        c.normal_force,
                        c.force.xy().norm(),
                        if c.sliding { "S" } else { "" }
                    )
                })
                .collect();
            let w = stack.wbc().output();
            let wf: Vec<String> = w
                .forces
                .iter()
                .flatten()
                .map(|f| format!("{:.0}/{:.0}", f.z, f.xy().norm()))
                .collect();
            println!(
                "C {:.3} plant {:?} wbcL {:?} wbc tz {:+.1} {:+.1} am_err {:+.1?}",
                plant.time() - t_start,
                cs,
                wf,
                w.wrench[0][5],
                w.wrench[1][5],
                w.errors.angular_momentum_rate.as_slice()
            );
            let m = stack.mpc_commands();
            let d = stack.disturbance();
            println!(
                "M {:.3} x: rate {:+.3} next {:+.4} {:?} {:?} d {:+.2} | y: rate {:+.3} next {:+.4} {:?} {:?} d {:+.2}",
                plant.time() - t_start,
                m[0].cop_rate_cmd,
                m[0].next_cop,
                m[0].status,
                m[0].source,
                d[0],
                m[1].cop_rate_cmd,
                m[1].next_cop,
                m[1].status,
                m[1].source,
                d[1]
            );
            println!(
                "F {:.3} L {:?} R {:?} base rpy {:+.3} {:+.3} {:+.3}",
                plant.time() - t_start,
                ff[0],
                ff[1],
                eul.0,
                eul.1,
                eul.2
            );
            println!(
                "D {:.3} y {:+.4} yd {:+.3} ydd {:+.2} copy {:+.4} pcy {:+.4} | x {:+.4} xd {:+.3} copx {:+.4} pcx {:+.4}",
                plant.time() - t_start, x.y, v.y, a.y, c[1], p[1], x.x, v.x, c[0], p[0]
            );
        }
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
    println!("max landing error {max_err:.3} m");
    times.sort_by(|a, b| a.partial_cmp(b).unwrap());
    println!(
        "stack tick median {:.0} µs p99 {:.0} µs",
        times[times.len() / 2],
        times[times.len() * 99 / 100]
    );
}
