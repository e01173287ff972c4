//! `poise walk`: G1 on the multibody plant under the humanoid stack (DESIGN §11):
//! footstep plan → MPC (100 Hz) → WBC (1 kHz) → plant (2 kHz), on one of the
//! scenarios, with an optional pelvis push. Prints survived or failed with the
//! reason, the distance walked, the COP margin used, foot slip and landing errors,
//! and the tick-time percentiles of MPC, WBC and plant; optionally writes a
//! Foxglove MCAP of the robot and the paper-style per-axis plots. Ctrl-C or SIGTERM
//! ends the walk at the next plant step and writes all of that for the part walked
//! (exit 0, as `poise run`; a second signal exits at once with 130).

use std::path::PathBuf;

use anyhow::Context as _;
use clap::Args;
use poise::humanoid::{StepAdaptation, WalkingController};
use poise::log::install_interrupt_flag;
use poise::mpc::{BackendKind, Output};
use poise::sim::humanoid::{
    estimate_sample, run_walk, HumanoidScenario, PelvisPush, StateSource, WalkConfig, WalkObserver, WalkResult,
};
use poise::sim::multibody::{MultibodyPlant, Robot, SensorPreset};
use poise::sim::Scheme;

use crate::plant_log::PlantLog;
use crate::plot::{Figure, Panel, Series};

/// What the walking controller reads (`poise walk`, `poise bench-humanoid`).
#[derive(Args, Debug, Clone)]
pub struct StateArgs {
    /// What the controller reads: `truth` (the plant's q, v and foot wrenches) or
    /// `estimated` (the plant's sensors through the state estimator).
    #[arg(long, value_enum, default_value = "truth")]
    pub state: StateSource,
    /// The sensors of `--state estimated`: ideal, realistic or harsh.
    #[arg(long, value_enum, default_value = "realistic")]
    pub sensors: SensorPreset,
    /// The sensors' noise seed.
    #[arg(long, default_value_t = 1)]
    pub sensor_seed: u64,
}

impl StateArgs {
    pub fn apply(&self, config: &mut WalkConfig) {
        config.state = self.state;
        config.sensors = self.sensors;
        config.sensor_seed = self.sensor_seed;
    }
}

/// Footstep adaptation (`poise walk --stepping`, `poise bench-humanoid --stepping`).
#[derive(Args, Debug, Clone)]
pub struct SteppingArgs {
    /// Footstep adaptation (DESIGN §14): `on` lets the MPC choose the next two
    /// footsteps and re-targets the swing foot; `off` walks the plan's footsteps.
    #[arg(long, value_enum, default_value = "off")]
    pub stepping: OnOff,
    /// With `--stepping on`: W of ½ W δ² per adapted footstep (1/m²).
    #[arg(long, default_value_t = StepAdaptation::default().step_weight)]
    pub step_weight: f64,
    /// With `--stepping on`: W_c of ½ W_c (δ − δ_last)², the cost of moving a
    /// footstep from where the last MPC tick put it (1/m²).
    #[arg(long, default_value_t = StepAdaptation::default().change_weight)]
    pub step_change_weight: f64,
    /// With `--stepping on`: the smallest footstep offset the swing foot follows, m.
    #[arg(long, default_value_t = StepAdaptation::default().aim_threshold)]
    pub aim_threshold: f64,
}

/// A switch.
#[derive(clap::ValueEnum, Debug, Clone, Copy, PartialEq, Eq)]
pub enum OnOff {
    On,
    Off,
}

impl SteppingArgs {
    /// The adaptation these flags ask for (`None`: off).
    pub fn adaptation(&self) -> anyhow::Result<Option<StepAdaptation>> {
        if !(self.step_weight.is_finite() && self.step_weight > 0.0) {
            anyhow::bail!("--step-weight must be finite and > 0 (got {})", self.step_weight);
        }
        if !(self.step_change_weight.is_finite() && self.step_change_weight >= 0.0) {
            anyhow::bail!(
                "--step-change-weight must be finite and >= 0 (got {})",
                self.step_change_weight
            );
        }
        if !(self.aim_threshold.is_finite() && self.aim_threshold >= 0.0) {
            anyhow::bail!("--aim-threshold must be finite and >= 0 (got {})", self.aim_threshold);
        }
        Ok((self.stepping == OnOff::On).then(|| StepAdaptation {
            step_weight: self.step_weight,
            change_weight: self.step_change_weight,
            aim_threshold: self.aim_threshold,
            ..StepAdaptation::default()
        }))
    }
}

#[derive(Args, Debug, Clone)]
pub struct WalkArgs {
    /// Robot (only `g1` walks).
    #[arg(long, value_parser = crate::choice::closed::<Robot>(), default_value = "g1")]
    pub robot: Robot,
    /// g1-stand, g1-walk, g1-walk-pitch5 or g1-walk-roll10.
    #[arg(
        long,
        value_parser = clap::builder::PossibleValuesParser::new(HumanoidScenario::NAMES),
        default_value = "g1-walk",
    )]
    pub scenario: String,
    /// MPC formulation.
    #[arg(long, value_parser = crate::choice::closed::<Scheme>(), default_value = "D")]
    pub formulation: Scheme,
    /// Tracking objective.
    #[arg(long, value_parser = crate::choice::closed::<Output>(), default_value = "cop")]
    pub objective: Output,
    /// The MPC's QP backend.
    #[arg(long, value_parser = crate::choice::closed::<BackendKind>(), default_value = "riccati")]
    pub backend: BackendKind,
    /// The MPC's horizon N (T = 10 ms steps).
    #[arg(long, default_value_t = 250)]
    pub horizon: usize,
    /// MPC solver iterations per WBC tick (a hard QP is spread over several ticks), or
    /// `whole` to solve each QP in the tick it starts.
    #[arg(long, default_value = "3", value_name = "N|whole")]
    pub mpc_iterations: String,
    #[command(flatten)]
    pub state: StateArgs,
    #[command(flatten)]
    pub stepping: SteppingArgs,
    /// Pelvis push FORCE[N]:START:DURATION:DIRECTION (x, y, -x, -y or DEGdeg), e.g. 60N:2.6:0.1:x.
    #[arg(long)]
    pub push: Option<String>,
    /// Write a Foxglove MCAP of the robot (3D panel) here.
    #[arg(long, value_name = "FILE.mcap")]
    pub log: Option<PathBuf>,
    /// Record every N-th plant step into the MCAP (2 kHz / N).
    #[arg(long, default_value_t = 20, value_name = "N")]
    pub log_every: usize,
    /// Exit non-zero (after writing everything) if the log lost any record.
    #[arg(long)]
    pub log_strict: bool,
    /// How the MCAP encodes the robot: foxglove (JSON, Foxglove's schemas) or ros2
    /// (a ROS 2 bag: CDR messages that `ros2 bag play` replays).
    #[arg(long, default_value = "foxglove", value_parser = ["foxglove", "ros2"], value_name = "FORMAT")]
    pub log_format: String,
    /// Write COM, COP, CP and SP per axis (walk.svg) into this directory.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Write the whole result, traces included, as JSON.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
}

impl WalkArgs {
    /// The library config these flags describe.
    pub fn config(&self) -> anyhow::Result<WalkConfig> {
        if self.robot != Robot::G1 {
            anyhow::bail!("only `--robot g1` walks (got `{}`)", self.robot);
        }
        let push = self
            .push
            .as_deref()
            .map(str::parse::<PelvisPush>)
            .transpose()
            .map_err(anyhow::Error::msg)?;
        let scenario = HumanoidScenario::preset(&self.scenario)
            .with_context(|| {
                format!(
                    "unknown scenario `{}` ({})",
                    self.scenario,
                    HumanoidScenario::NAMES.join(", ")
                )
            })?
            .with_push(push);
        let mut config = WalkConfig::new(scenario);
        config.scheme = self.formulation;
        config.objective = self.objective;
        config.backend = self.backend;
        config.horizon = self.horizon;
        self.state.apply(&mut config);
        config.stepping = self.stepping.adaptation()?;
        config.mpc_iterations_per_tick = match self.mpc_iterations.as_str() {
            "whole" => None,
            n => match n.parse::<u32>() {
                Ok(n) if n > 0 => Some(n),
                _ => anyhow::bail!("--mpc-iterations must be a positive whole number or `whole` (got `{n}`)"),
            },
        };
        Ok(config)
    }
}

/// Records the robot into the MCAP, if asked for, with the estimate beside the
/// truth when the controller reads its sensors.
struct McapObserver {
    log: PlantLog,
    estimated: bool,
    /// Set by Ctrl-C or SIGTERM: the walk ends at the next plant step, and its log
    /// and outputs are written as after any other ending.
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
}

impl WalkObserver for McapObserver {
    fn on_step(&mut self, plant: &MultibodyPlant, controller: &WalkingController) {
        let estimate = self.estimated.then(|| estimate_sample(plant, controller));
        self.log.record(plant, estimate);
    }

    fn stop_requested(&self) -> bool {
        self.stop.load(std::sync::atomic::Ordering::Relaxed)
    }
}

pub fn run(args: &WalkArgs) -> anyhow::Result<()> {
    crate::limits::check_outputs(&[args.log.as_deref(), args.json.as_deref()], &[args.plot.as_deref()])?;
    let config = args.config()?;
    let metadata = [
        ("command", "poise walk"),
        ("scenario", args.scenario.as_str()),
        ("formulation", args.formulation.label()),
    ]
    .map(|(k, v)| (k.to_string(), v.to_string()))
    .into();
    let log = PlantLog::new(
        args.log.clone(),
        Robot::G1.urdf(),
        args.log_every,
        20_000,
        metadata,
        &args.log_format,
    )?;
    let mut observer = McapObserver {
        log,
        estimated: config.state == StateSource::Estimated,
        stop: install_interrupt_flag()?,
    };
    let result = run_walk(&config, &mut observer)?;
    observer.log.check()?;
    print_summary(&result);
    observer.log.finish(config.plant_dt, args.log_strict)?;
    if let Some(dir) = &args.plot {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let path = dir.join("walk.svg");
        figure(&result)
            .write(&path)
            .with_context(|| format!("cannot write {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    if let Some(path) = &args.json {
        let text = serde_json::to_string(&result)?;
        std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    match &result.outcome {
        poise::sim::humanoid::WalkOutcome::Fell { time, reason } => {
            anyhow::bail!("the walk failed at t = {time:.3} s: {}", reason.describe())
        }
        _ => Ok(()),
    }
}

fn print_summary(r: &WalkResult) {
    let c = &r.config;
    let state = match c.state {
        StateSource::Truth => String::new(),
        StateSource::Estimated => format!(", from {:?} sensors (estimated state)", c.sensors).to_lowercase(),
    };
    println!(
        "poise walk: G1, {} on {}, {} {}{}{state}",
        c.scenario.name,
        c.scenario.terrain,
        c.scheme,
        c.objective.label().to_uppercase(),
        c.scenario.push.map(|p| format!(", push {p}")).unwrap_or_default()
    );
    match &r.outcome {
        poise::sim::humanoid::WalkOutcome::Survived => {
            println!("SURVIVED {:.2} s", r.duration)
        }
        poise::sim::humanoid::WalkOutcome::Fell { time, reason } => {
            println!("FAILED at t = {time:.3} s: {}", reason.describe())
        }
        poise::sim::humanoid::WalkOutcome::Interrupted { time } => {
            println!("INTERRUPTED at t = {time:.3} s")
        }
    }
    println!(
        "walked {:.3} m; COP margin used (|COP − centre| / half-extent of the loaded soles) {:.0} % max, {:.0} % p95; largest stance-foot slip {:.1} mm; {} landings, largest error {:.1} cm",
        r.distance,
        100.0 * r.cop_margin_used,
        100.0 * r.cop_margin_p95,
        1e3 * r.max_foot_slip,
        r.landings.len(),
        100.0 * r.max_landing_error()
    );
    println!(
        "tick times (µs, median / p99 / max): MPC {:.0} / {:.0} / {:.0}, WBC {:.0} / {:.0} / {:.0}, controller (MPC + WBC + observation) {:.0} / {:.0} / {:.0}, plant step {:.1} / {:.1} / {:.1}",
        r.mpc_us.median,
        r.mpc_us.p99,
        r.mpc_us.max,
        r.wbc_us.median,
        r.wbc_us.p99,
        r.wbc_us.max,
        r.controller_us.median,
        r.controller_us.p99,
        r.controller_us.max,
        r.plant_us.median,
        r.plant_us.p99,
        r.plant_us.max
    );
    println!("closed loop: {:.2}x real time on one core", r.real_time_factor);
}

/// COM, COP (measured and commanded), CP and the SP bounds per axis, as the
/// paper's figures.
fn figure(r: &WalkResult) -> Figure {
    let tr = &r.trace;
    let series = |axis: usize, f: &dyn Fn(usize) -> f64| -> Vec<(f64, f64)> {
        let _ = axis;
        tr.t.iter()
            .enumerate()
            .map(|(i, &t)| (t, f(i)))
            .filter(|p| p.1.is_finite())
            .collect()
    };
    let mut fig = Figure::new(format!(
        "poise walk: G1 {} on {}, {} {}",
        r.config.scenario.name,
        r.config.scenario.terrain,
        r.config.scheme,
        r.config.objective.label().to_uppercase()
    ))
    .with_size(900, 320);
    for (axis, name) in [(0, "x (sagittal)"), (1, "y (lateral)")] {
        fig = fig.with_panel(
            Panel::new(format!("{name}: COM, COP, CP and SP"), "t (s)", "m")
                .with_series(Series::new("SP min", series(axis, &|i| tr.pmin[i][axis])))
                .with_series(Series::new("SP max", series(axis, &|i| tr.pmax[i][axis])))
                .with_series(Series::new("COP ref", series(axis, &|i| tr.pref[i][axis])))
                .with_series(Series::new("COP (measured)", series(axis, &|i| tr.cop[i][axis])))
                .with_series(Series::new("COP (commanded)", series(axis, &|i| tr.cop_cmd[i][axis])))
                .with_series(Series::new("CP", series(axis, &|i| tr.cp[i][axis])))
                .with_series(Series::new("COM", series(axis, &|i| tr.com[i][axis]))),
        );
    }
    fig
}
