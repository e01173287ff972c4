//! `poise sim`: drop a vendored robot holding its PD standing posture from 2 cm onto
//! a terrain with the multibody plant (DESIGN §10) and print how it settles:
//! penetration, foot slip, contact force against weight, real-time factor.
//!
//! [`simulate`] takes a per-step callback that sees the whole plant (q, the wbc Data
//! after kinematics, per-point contact forces), which is where a logger plugs in.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context as _;
use clap::Args;
use poise::humanoid::PdPosture;
use poise::sim::multibody::{standing_on, ContactGeometry, MultibodyPlant, PlantConfig, Robot, Terrain};

use crate::plant_log::PlantLog;
use crate::plot::{Figure, HLine, Panel, Series};

#[derive(Args, Debug, Clone)]
pub struct SimArgs {
    /// Robot.
    #[arg(long, value_parser = crate::choice::closed::<Robot>(), default_value = "g1")]
    pub robot: Robot,
    /// Terrain: flat, pitch5 (5° ramp rising along +x) or roll10 (10° side slope).
    #[arg(long, value_parser = clap::builder::PossibleValuesParser::new(Terrain::PRESETS), default_value = "flat")]
    pub terrain: String,
    /// Simulated time, s.
    #[arg(long, default_value_t = 2.0)]
    pub duration: f64,
    /// Time step, s.
    #[arg(long, default_value_t = 5e-4)]
    pub dt: f64,
    /// Drop height of the lowest contact point above the terrain, m.
    #[arg(long, default_value_t = 0.02)]
    pub drop: f64,
    /// Write SVG figures into this directory.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Write an MCAP log for Foxglove's 3D panel: the robot (URDF on
    /// /robot_description), its link transforms (/tf), joint states and contact
    /// forces (see README, "Viewing a multibody run in Foxglove").
    #[arg(long, value_name = "FILE.mcap")]
    pub log: Option<PathBuf>,
    /// Log every N-th plant step (10: 200 Hz at the default 0.5 ms).
    #[arg(long, default_value_t = 10, value_name = "N")]
    pub log_every: usize,
}

/// What one drop produced, per step and in summary.
pub struct SimResult {
    pub steps: usize,
    pub wall_s: f64,
    pub t: Vec<f64>,
    /// Total normal contact force over the weight.
    pub load: Vec<f64>,
    /// Deepest penetration (m).
    pub penetration: Vec<f64>,
    /// Largest horizontal travel of a foot's contact-point centroid since its
    /// touch-down (m).
    pub slip: Vec<f64>,
    pub com_z: Vec<f64>,
    /// First time a non-foot link touched the terrain.
    pub non_foot_at: Option<f64>,
    /// Point-steps in which the friction limit was hit.
    pub sliding_point_steps: usize,
}

/// Build the plant for `args`, drop the robot and step it with the PD posture for
/// `args.duration`, calling `each_step` after every step.
pub fn simulate(
    args: &SimArgs,
    mut each_step: impl FnMut(&MultibodyPlant),
) -> anyhow::Result<(MultibodyPlant, SimResult)> {
    let robot = args.robot;
    let terrain = Terrain::preset(&args.terrain)
        .with_context(|| format!("unknown terrain `{}` (flat, pitch5, roll10)", args.terrain))?;
    if !(args.duration.is_finite() && args.duration > 0.0) {
        anyhow::bail!("--duration must be positive");
    }
    let model = robot.model()?;
    let config = PlantConfig {
        dt: args.dt,
        imu_link: Some(robot.imu_link().to_string()),
        ..PlantConfig::default()
    };
    let mut plant = MultibodyPlant::new(model, &ContactGeometry::of(robot), terrain, &config)?;
    let q = standing_on(robot, &mut plant)?;
    let pd = PdPosture::new(plant.model(), q.clone());
    plant.reset_above_terrain(&q, args.drop)?;
    let steps = (args.duration / args.dt).round() as usize;
    let weight = plant.mass() * plant.model().gravity.norm();
    let nfeet = plant.feet().len();
    let mut touch: Vec<Option<(f64, f64)>> = vec![None; nfeet];
    let mut r = SimResult {
        steps,
        wall_s: 0.0,
        t: Vec::with_capacity(steps),
        load: Vec::with_capacity(steps),
        penetration: Vec::with_capacity(steps),
        slip: Vec::with_capacity(steps),
        com_z: Vec::with_capacity(steps),
        non_foot_at: None,
        sliding_point_steps: 0,
    };
    let mut tau = vec![0.0; plant.actuated()];
    let start = Instant::now();
    for _ in 0..steps {
        pd.torque(plant.q(), plant.v(), &mut tau);
        plant.step(&tau)?;
        each_step(&plant);
        let contacts = plant.contacts();
        let mut slip: f64 = 0.0;
        for (k, t) in touch.iter_mut().enumerate() {
            // The centroid of the foot's contact points: rocking on the sole moves
            // the ankle but not this much.
            let (mut x, mut y, mut m) = (0.0, 0.0, 0.0);
            for c in contacts.iter().filter(|c| c.foot == Some(k)) {
                x += c.position.x;
                y += c.position.y;
                m += 1.0;
            }
            let at = (x / m, y / m);
            let loaded = contacts.iter().any(|c| c.foot == Some(k) && c.normal_force > 0.0);
            match *t {
                None if loaded => *t = Some(at),
                Some(t0) => slip = slip.max((at.0 - t0.0).hypot(at.1 - t0.1)),
                None => {}
            }
        }
        r.t.push(plant.time());
        r.load
            .push(contacts.iter().map(|c| c.normal_force).sum::<f64>() / weight);
        r.penetration.push(contacts.iter().map(|c| c.depth).fold(0.0, f64::max));
        r.slip.push(slip);
        r.com_z.push(plant.com().z);
        r.sliding_point_steps += contacts.iter().filter(|c| c.sliding).count();
        if r.non_foot_at.is_none() && plant.non_foot_contact() {
            r.non_foot_at = Some(plant.time());
        }
    }
    r.wall_s = start.elapsed().as_secs_f64();
    Ok((plant, r))
}

pub fn run(args: &SimArgs) -> anyhow::Result<()> {
    let robot = args.robot;
    let records = (args.duration / args.dt / args.log_every.max(1) as f64).ceil() as usize + 1;
    let metadata = [
        ("command", "poise sim"),
        ("robot", robot.name()),
        ("terrain", args.terrain.as_str()),
    ]
    .map(|(k, v)| (k.to_string(), v.to_string()))
    .into();
    let mut log = PlantLog::new(args.log.clone(), robot.urdf(), args.log_every, records, metadata)?;
    let (plant, r) = simulate(args, |plant| log.record(plant))?;
    log.check()?;
    print_summary(args, &plant, &r);
    log.finish(args.dt)?;
    if let Some(dir) = &args.plot {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let path = dir.join("sim.svg");
        figure(args, &r)
            .write(&path)
            .with_context(|| format!("cannot write {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

fn print_summary(args: &SimArgs, plant: &MultibodyPlant, r: &SimResult) {
    let p = plant.contact_params();
    let weight = plant.mass() * plant.model().gravity.norm();
    let n = r.t.len();
    let tail = (n / 10).max(1);
    let mean = |x: &[f64]| x[n - tail..].iter().sum::<f64>() / tail as f64;
    println!(
        "poise sim: {} on {}, dropped from {:.1} cm, {:.2} s at dt {:.2} ms ({} steps), {} contact points",
        args.robot,
        args.terrain,
        100.0 * args.drop,
        plant.time(),
        1e3 * plant.dt(),
        r.steps,
        plant.contacts().len()
    );
    println!(
        "mass {:.2} kg, weight {:.1} N | contact k {:.1} kN/m, c {:.1} N s/m, mu {}",
        plant.mass(),
        weight,
        p.stiffness / 1e3,
        p.damping,
        p.mu
    );
    println!(
        "settled (last {:.2} s): contact force {:.1}% of weight, penetration {:.2} mm (max {:.2} mm during the drop)",
        tail as f64 * plant.dt(),
        100.0 * mean(&r.load),
        1e3 * mean(&r.penetration),
        1e3 * r.penetration.iter().fold(0.0f64, |a, &b| a.max(b))
    );
    // Settling time: from then on the feet carry the weight within ±5 %.
    let settled = r
        .load
        .iter()
        .rposition(|l| (l - 1.0).abs() > 0.05)
        .map_or(0.0, |k| r.t[k]);
    if settled < plant.time() {
        println!("contact force within ±5 % of weight from t = {settled:.3} s on");
    } else {
        println!("contact force not within ±5 % of weight at the end");
    }
    println!(
        "slip: largest foot travel since touch-down {:.2} mm; friction limit hit in {} point-steps",
        1e3 * r.slip.last().copied().unwrap_or(0.0),
        r.sliding_point_steps
    );
    let speed = plant.com_velocity().norm();
    match r.non_foot_at {
        None => println!(
            "{}: no non-foot contact; COM height {:.3} m, COM speed {:.1} mm/s",
            if speed < 0.05 {
                "on its feet"
            } else {
                "on its feet but still moving"
            },
            plant.com().z,
            1e3 * speed
        ),
        Some(t) => println!("FELL: a non-foot link touched the terrain at t = {t:.3} s"),
    }
    println!(
        "real-time factor {:.1}x ({:.1} ms wall for {:.2} s, {:.2} µs per step)",
        plant.time() / r.wall_s,
        1e3 * r.wall_s,
        plant.time(),
        1e6 * r.wall_s / r.steps.max(1) as f64
    );
}

fn figure(args: &SimArgs, r: &SimResult) -> Figure {
    let pts = |y: &[f64], scale: f64| r.t.iter().zip(y).map(|(&t, &v)| (t, v * scale)).collect::<Vec<_>>();
    Figure::new(format!(
        "poise sim: {} on {}, dropped from {:.1} cm",
        args.robot,
        args.terrain,
        100.0 * args.drop
    ))
    .with_size(900, 260)
    .with_panel(
        Panel::new("Total normal contact force", "t (s)", "force / weight")
            .with_series(Series::new("Σ f_n / m g", pts(&r.load, 1.0)))
            .with_hline(HLine::new(1.0, "weight")),
    )
    .with_panel(
        Panel::new("Deepest penetration", "t (s)", "mm")
            .with_series(Series::new("max depth", pts(&r.penetration, 1e3))),
    )
    .with_panel(
        Panel::new("Foot slip since touch-down", "t (s)", "mm")
            .with_series(Series::new("largest foot travel", pts(&r.slip, 1e3))),
    )
    .with_panel(Panel::new("COM height", "t (s)", "m").with_series(Series::new("COM z", pts(&r.com_z, 1.0))))
}
