//! `poise plant`: the LIPM world of DESIGN §5 as its own process, talking to a
//! `poise controller` over iceoryx2 (DESIGN §8); with `--robot g1`, the
//! multibody plant of a humanoid walk (DESIGN §11) talking to `poise controller
//! --robot g1`. The loops, their fault handling and their results are
//! `poise_ipc::run_plant` and `poise_ipc::run_humanoid_plant`; this command
//! parses, opens the endpoint, attaches the MCAP log (LIPM), prints the summary
//! and writes the JSON.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context as _;
use clap::builder::PossibleValuesParser;
use clap::Args;
use poise::ipc::{
    run_humanoid_plant, run_plant, Ending, HumanoidEnding, HumanoidPlantEndpoint, HumanoidPlantRun, Mode, Namespace,
    OnControllerLoss, PlantEndpoint, PlantRun, PlantSettings, DEFAULT_NAMESPACE,
};
use poise::log::{install_interrupt_flag, McapLogger};
use poise::sim::humanoid::{HumanoidScenario, PelvisPush, WalkConfig};
use poise::sim::multibody::Robot;
use poise::sim::runner::Percentiles;
use poise::sim::{run_logger_config, LogObserver};
use poise::sim::{NoObserver, RunConfig, Scenario};

use crate::run_cmd::{setup_scenario, ScenarioArgs};

/// Every scenario `--scenario` takes: the LIPM ones, and the humanoid ones with `--robot`.
const SCENARIOS: [&str; 6] = [
    Scenario::NAMES[0],
    Scenario::NAMES[1],
    HumanoidScenario::NAMES[0],
    HumanoidScenario::NAMES[1],
    HumanoidScenario::NAMES[2],
    HumanoidScenario::NAMES[3],
];

#[derive(Args, Debug, Clone)]
pub struct PlantArgs {
    /// Experiment namespace: services are poise/NAME/...
    #[arg(long, default_value = DEFAULT_NAMESPACE)]
    pub namespace: String,
    /// lockstep (deterministic: wait for each answer) or realtime (1 kHz wall clock).
    #[arg(long, value_enum, default_value_t = Mode::Lockstep)]
    pub mode: Mode,
    /// The multibody plant of this robot (only `g1` walks) instead of the LIPM
    /// world, served by `poise controller --robot g1`.
    #[arg(long, value_parser = crate::choice::closed::<Robot>())]
    pub robot: Option<Robot>,
    /// Scenario: walk-10s (sagittal) or walk-10s-2d (with lateral sway); with
    /// --robot g1-stand, g1-walk (default), g1-walk-pitch5 or g1-walk-roll10.
    #[arg(long, value_parser = PossibleValuesParser::new(SCENARIOS))]
    pub scenario: Option<String>,
    /// Push along x: none, const:A, const:A:START:END, imp:START:DURATION:A (m/s², s;
    /// default imp:2.4:0.05:0.5); with --robot a pelvis push
    /// FORCE[N]:START:DURATION:DIRECTION, e.g. 60N:2.6:0.1:x (default none).
    #[arg(long)]
    pub push: Option<String>,
    /// Push along y (2-D LIPM scenarios).
    #[arg(long, default_value = "none")]
    pub push_y: String,
    /// Override the LIPM scenario's duration, s.
    #[arg(long)]
    pub duration: Option<f64>,
    /// With --robot: override the scenario's steps (0 stands).
    #[arg(long)]
    pub steps: Option<usize>,
    /// With --robot: put every plant step's applied torques into the JSON.
    #[arg(long)]
    pub torques: bool,
    /// What to do when the controller is lost: wait (for a reconnection) or end. While
    /// waiting, lockstep freezes sim time; real time balances the robot on the plant side
    /// (LIPM: the last plan, then a capture-point law; robot: the posture hold).
    #[arg(long, value_enum, default_value_t = OnControllerLoss::Wait)]
    pub on_controller_loss: OnControllerLoss,
    /// How long to wait for a controller, at the start and after a loss, s.
    #[arg(long, default_value_t = 30.0, value_parser = crate::limits::positive)]
    pub connect_timeout: f64,
    /// Lockstep: an answer later than this from a live controller gets the fallback, ms.
    #[arg(long, default_value_t = 1000.0, value_parser = crate::limits::positive)]
    pub answer_timeout_ms: f64,
    /// Lockstep: publish tick k no earlier than k T PACE of wall time after the
    /// start (1: as slow as real time, to watch it; 0: as fast as the controller).
    /// Pacing changes no result.
    #[arg(long, default_value_t = 0.0, value_parser = pace)]
    pub pace: f64,
    /// Run the plant's loop under SCHED_FIFO at this priority (1-99), as a robot's
    /// low-level loop runs (needs root, CAP_SYS_NICE or an rtprio limit; without
    /// them the loop runs at the default policy and says so).
    #[arg(long, value_name = "1-99")]
    pub rt_priority: Option<i32>,
    /// Log every tick to this MCAP file (the run logger's channels).
    #[arg(long, value_name = "FILE")]
    pub log: Option<PathBuf>,
    /// Exit non-zero (after writing everything) if the log lost any record.
    #[arg(long)]
    pub log_strict: bool,
    /// Write the traces, faults and summary as JSON.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
}

impl PlantArgs {
    fn settings(&self) -> PlantSettings {
        PlantSettings {
            mode: self.mode,
            on_loss: self.on_controller_loss,
            connect_timeout: Duration::from_secs_f64(self.connect_timeout),
            answer_timeout: Duration::from_secs_f64(self.answer_timeout_ms / 1e3),
            pace: self.pace,
            realtime_priority: self.rt_priority,
        }
    }

    /// The LIPM scenario flags (the defaults of `poise run` where not given).
    fn lipm_scenario(&self) -> anyhow::Result<ScenarioArgs> {
        if self.steps.is_some() || self.torques {
            anyhow::bail!("--steps and --torques need --robot");
        }
        let defaults = ScenarioArgs::default();
        Ok(ScenarioArgs {
            scenario: self.scenario.clone().unwrap_or(defaults.scenario),
            push: self.push.clone().unwrap_or(defaults.push),
            push_y: self.push_y.clone(),
            duration: self.duration,
        })
    }

    /// The walk these flags describe, for `robot`.
    fn walk_config(&self, robot: Robot) -> anyhow::Result<WalkConfig> {
        if robot != Robot::G1 {
            anyhow::bail!("only `--robot g1` walks (got `{robot}`)");
        }
        if self.duration.is_some() || self.push_y != "none" || self.log.is_some() {
            anyhow::bail!("--duration, --push-y and --log are the LIPM plant's (with --robot use --steps and --push)");
        }
        let name = self.scenario.as_deref().unwrap_or("g1-walk");
        let push = self
            .push
            .as_deref()
            .map(str::parse::<PelvisPush>)
            .transpose()
            .map_err(anyhow::Error::msg)?;
        let mut scenario = HumanoidScenario::preset(name)
            .with_context(|| {
                format!(
                    "scenario `{name}` is not a humanoid one ({})",
                    HumanoidScenario::NAMES.join(", ")
                )
            })?
            .with_push(push);
        if let Some(steps) = self.steps {
            scenario.steps = steps;
        }
        let mut config = WalkConfig::new(scenario);
        config.robot = robot;
        Ok(config)
    }
}

pub fn run(args: &PlantArgs) -> anyhow::Result<()> {
    crate::limits::check_outputs(&[args.log.as_deref(), args.json.as_deref()], &[])?;
    if let Some(robot) = args.robot {
        return run_humanoid(args, robot);
    }
    let (scenario, pushes) = setup_scenario(&args.lipm_scenario()?)?;
    // Bad settings are refused before any service is opened.
    args.settings().validate()?;
    let ns = Namespace::new(&args.namespace)?;
    let config = RunConfig::default();
    let stop = install_interrupt_flag()?;
    let ep = PlantEndpoint::open(&ns, Duration::from_secs(5))
        .with_context(|| format!("cannot open the services of namespace `{}`", ns.as_str()))?;
    let cleaned = ep.cleaned_nodes();
    if cleaned > 0 {
        eprintln!("plant: removed the stale resources of {cleaned} dead node(s)");
    }
    eprintln!(
        "plant: namespace `{}`, {} mode, waiting for a controller",
        ns.as_str(),
        args.mode
    );
    let settings = args.settings();
    let result = match &args.log {
        None => run_plant(ep, &scenario, &pushes, &config, &settings, &mut NoObserver, &stop)?,
        Some(path) => {
            let mut log_config = run_logger_config(config.controller.params.n, scenario.axes.len());
            if args.mode == Mode::Realtime {
                // The wall clock paces the plant: never block it, count what is lost.
                log_config.when_full = poise::log::WhenFull::Drop;
            }
            log_config.metadata = BTreeMap::from([
                ("scenario".to_string(), scenario.name.clone()),
                ("process".to_string(), format!("poise plant ({} mode)", args.mode)),
                ("namespace".to_string(), ns.as_str().to_string()),
                (
                    "push".to_string(),
                    pushes.iter().map(|p| p.to_string()).collect::<Vec<_>>().join(", "),
                ),
            ]);
            let logger = McapLogger::create(path, log_config)
                .with_context(|| format!("cannot create the log {}", path.display()))?;
            let mut observer = LogObserver::new(logger);
            let result = run_plant(ep, &scenario, &pushes, &config, &settings, &mut observer, &stop)?;
            let s = observer.into_inner().finish()?;
            println!(
                "wrote {} ({} ticks, {} dropped)",
                s.path.display(),
                s.written,
                s.dropped
            );
            crate::plant_log::check_strict(args.log_strict, s.dropped)?;
            result
        }
    };
    print_summary(&scenario, &config, &result);
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string(&result)?)
            .with_context(|| format!("cannot write {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    // A run the plant ended without its controller is a failure (a run that lost its
    // controller and took a new one back ends as it ends).
    match result.ending {
        Ending::ControllerLost { time } => anyhow::bail!("the controller was lost (run ended at t = {time:.3} s)"),
        Ending::Failed(f) => anyhow::bail!("the run failed at t = {:.3} s: {}", f.time, f.reason.describe()),
        Ending::Survived | Ending::Interrupted { .. } => Ok(()),
    }
}

/// `poise plant --robot`: the humanoid walk's plant. Exits non-zero (after the
/// summary and the JSON) when the robot fell or the controller was lost.
fn run_humanoid(args: &PlantArgs, robot: Robot) -> anyhow::Result<()> {
    let config = args.walk_config(robot)?;
    // Bad settings are refused before any service is opened.
    args.settings().validate()?;
    let ns = Namespace::new(&args.namespace)?;
    let stop = install_interrupt_flag()?;
    let ep = HumanoidPlantEndpoint::open_for(&ns, Duration::from_secs(5))
        .with_context(|| format!("cannot open the services of namespace `{}`", ns.as_str()))?;
    if ep.cleaned_nodes() > 0 {
        eprintln!(
            "plant: removed the stale resources of {} dead node(s)",
            ep.cleaned_nodes()
        );
    }
    eprintln!(
        "plant: {} {} on the multibody plant, namespace `{}`, {} mode, waiting for a controller",
        robot,
        config.scenario.name,
        ns.as_str(),
        args.mode
    );
    let result = run_humanoid_plant(ep, &config, &args.settings(), args.torques, &stop)?;
    print_humanoid_summary(&result);
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string(&result)?)
            .with_context(|| format!("cannot write {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    match &result.ending {
        HumanoidEnding::Fell { time, .. } => anyhow::bail!("the robot fell at t = {time:.3} s"),
        HumanoidEnding::ControllerLost { time } => {
            anyhow::bail!("the controller was lost (run ended at t = {time:.3} s)")
        }
        HumanoidEnding::Survived | HumanoidEnding::Interrupted { .. } => Ok(()),
    }
}

fn print_humanoid_summary(r: &HumanoidPlantRun) {
    let summary = &r.summary;
    match &r.ending {
        HumanoidEnding::Survived => println!("plant: survived {:.2} s", r.duration),
        HumanoidEnding::Fell { time, reason } => println!("plant: FELL at t = {time:.3} s: {reason:?}"),
        HumanoidEnding::Interrupted { time } => println!("plant: interrupted at t = {time:.3} s"),
        HumanoidEnding::ControllerLost { time } => match r.held_until {
            Some(held) => {
                println!("plant: ended at t = {time:.3} s: controller lost, safe hold applied until t = {held:.3} s")
            }
            None => println!("plant: ended at t = {time:.3} s: controller lost"),
        },
    }
    let p = |x: &Percentiles| format!("median {:.1} µs, p99 {:.1} µs, max {:.1} µs", x.median, x.p99, x.max);
    println!(
        "plant: {} ticks answered ({}), {} deadline misses, {} late answers, {} rejected commands, {} faults",
        summary.ticks,
        summary.mode,
        summary.deadline_misses,
        summary.late_answers,
        summary.rejected_commands,
        summary.faults.len()
    );
    if summary.mode == Mode::Realtime {
        println!("plant: {} plant steps started a slot late", summary.late_slots);
    }
    println!("plant: round trip {}", p(&summary.round_trip_us));
    println!("plant: controller compute {}", p(&summary.controller_compute_us));
    println!("plant: IPC overhead {}", p(&summary.overhead_us));
}

fn print_summary(scenario: &Scenario, config: &RunConfig, r: &PlantRun) {
    let summary = &r.summary;
    match r.ending {
        Ending::Survived => println!("plant: survived {:.2} s", scenario.duration),
        Ending::Failed(f) => println!("plant: FAILED at t = {:.3} s: {}", f.time, f.reason.describe()),
        Ending::Interrupted { time } => println!("plant: interrupted at t = {time:.3} s"),
        Ending::ControllerLost { time } => println!("plant: ended at t = {time:.3} s: controller lost"),
    }
    let p = |x: &Percentiles| format!("median {:.1} µs, p99 {:.1} µs, max {:.1} µs", x.median, x.p99, x.max);
    println!(
        "plant: {} ticks ({}), {} deadline misses, {} late answers, {} fallback ticks, {} rejected commands, {} faults",
        summary.ticks,
        summary.mode,
        summary.deadline_misses,
        summary.late_answers,
        summary.fallback_ticks,
        summary.rejected_commands,
        summary.faults.len()
    );
    if summary.mode == Mode::Realtime {
        println!(
            "plant: {} of {} plant steps started a slot late",
            summary.late_slots,
            summary.ticks * config.substeps
        );
    }
    println!("plant: round trip {}", p(&summary.round_trip_us));
    println!("plant: controller compute {}", p(&summary.controller_compute_us));
    println!("plant: IPC overhead {}", p(&summary.overhead_us));
}

/// A pacing factor: finite, 0 to 1000 (1000 T of wall time per tick is already
/// 10 s at 100 Hz).
fn pace(s: &str) -> Result<f64, String> {
    crate::limits::in_range(s, 0.0, 1000.0)
}
