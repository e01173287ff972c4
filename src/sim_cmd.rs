//! `poise sim`: drop a vendored robot holding its PD standing posture from 2 cm onto
//! a terrain with the multibody plant (DESIGN §10) and print how it settles:
//! penetration, foot slip, contact force against weight, real-time factor. The drop
//! is `poise_sim::multibody::drop_test`; this command parses, logs, prints and plots.
//! Ctrl-C or SIGTERM ends the drop at the next plant step, and what was run is
//! summarised, logged and plotted (exit 0, as `poise run`).

use std::num::NonZeroUsize;
use std::path::PathBuf;

use anyhow::Context as _;
use clap::Args;
use poise::sim::multibody::{drop_test, DropResult, DropTest, MultibodyPlant, Robot, Terrain};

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
    #[arg(long, default_value_t = 2.0, value_parser = crate::limits::positive)]
    pub duration: f64,
    /// Time step, s (1 µs to 1 s).
    #[arg(long, default_value_t = 5e-4, value_parser = crate::limits::time_step)]
    pub dt: f64,
    /// Drop height of the lowest contact point above the terrain, m (0 to 10).
    #[arg(long, default_value_t = 0.02, value_parser = drop_height)]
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
    /// Exit non-zero (after writing everything) if the log lost any record.
    #[arg(long)]
    pub log_strict: bool,
    /// How the MCAP encodes the robot: foxglove (JSON, Foxglove's schemas) or ros2
    /// (a ROS 2 bag: CDR messages that `ros2 bag play` replays).
    #[arg(long, default_value = "foxglove", value_parser = ["foxglove", "ros2"], value_name = "FORMAT")]
    pub log_format: String,
}

impl SimArgs {
    /// The drop these flags ask for.
    pub fn drop_test(&self) -> anyhow::Result<DropTest> {
        let terrain = Terrain::preset(&self.terrain)
            .with_context(|| format!("unknown terrain `{}` (flat, pitch5, roll10)", self.terrain))?;
        Ok(DropTest {
            robot: self.robot,
            terrain,
            duration: self.duration,
            dt: self.dt,
            drop: self.drop,
        })
    }
}

pub fn run(args: &SimArgs) -> anyhow::Result<()> {
    crate::limits::check_outputs(&[args.log.as_deref()], &[args.plot.as_deref()])?;
    let robot = args.robot;
    // The drop test keeps five numbers per plant step.
    crate::limits::check_memory("the drop test's trace", "--duration", args.duration / args.dt, 40.0)?;
    let test = args.drop_test()?;
    let every = NonZeroUsize::new(args.log_every).unwrap_or(NonZeroUsize::MIN);
    let records = poise::sim::multibody::PlantLog::records_for(args.duration, args.dt, every);
    let metadata = [
        ("command", "poise sim"),
        ("robot", robot.name()),
        ("terrain", args.terrain.as_str()),
    ]
    .map(|(k, v)| (k.to_string(), v.to_string()))
    .into();
    let mut log = PlantLog::new(
        args.log.clone(),
        robot.urdf(),
        args.log_every,
        records,
        metadata,
        &args.log_format,
    )?;
    // Ctrl-C or SIGTERM ends the drop at the next plant step; the summary, the log
    // and the plot are written for the part run (exit 0, as `poise run` and `walk`).
    let stop = poise::log::install_interrupt_flag()?;
    let (plant, r) = drop_test(&test, |plant| {
        log.record(plant, None);
        if stop.load(std::sync::atomic::Ordering::Relaxed) {
            std::ops::ControlFlow::Break(())
        } else {
            std::ops::ControlFlow::Continue(())
        }
    })?;
    log.check()?;
    if r.interrupted {
        println!("INTERRUPTED at t = {:.3} s (of {} s)", plant.time(), args.duration);
    }
    print_summary(args, &plant, &r);
    log.finish(args.dt, args.log_strict)?;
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

fn print_summary(args: &SimArgs, plant: &MultibodyPlant, r: &DropResult) {
    let p = plant.contact_params();
    let weight = plant.mass() * plant.model().gravity.norm();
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
        r.tail() as f64 * plant.dt(),
        100.0 * r.settled_mean(&r.load),
        1e3 * r.settled_mean(&r.penetration),
        1e3 * r.max_penetration()
    );
    let settled = r.load_settled_from(0.05);
    if settled < plant.time() {
        println!("contact force within ±5 % of weight from t = {settled:.3} s on");
    } else {
        println!("contact force not within ±5 % of weight at the end");
    }
    println!(
        "slip: largest foot travel since touch-down {:.2} mm; friction limit hit in {} point-steps",
        1e3 * r.final_slip(),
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

fn figure(args: &SimArgs, r: &DropResult) -> Figure {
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

/// A drop height: finite, 0 to 10 m (a negative one starts the robot inside the
/// ground, and the contact springs throw it up).
fn drop_height(s: &str) -> Result<f64, String> {
    crate::limits::in_range(s, 0.0, 10.0)
}
