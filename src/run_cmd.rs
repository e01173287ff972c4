//! `poise run`: one closed-loop walk (DESIGN §5) with a push, summarised, plotted
//! and optionally logged. `poise` with no arguments runs its defaults.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::Context as _;
use clap::builder::PossibleValuesParser;
use clap::Args;
use poise::humanoid::LipmConfig;
use poise::log::{install_interrupt_flag, McapLogger};
use poise::mpc::{BackendKind, Formulation, Output};
use poise::sim::runner::AXIS_NAMES;
use poise::sim::{run_logger_config, LogObserver};
use poise::sim::{ConstraintMode, Disturbance, NoObserver, Outcome, QpForm, RunConfig, RunResult, Scenario, Scheme};

use crate::figures;

/// What the robot is asked to do and what pushes it: shared by `poise run`,
/// `poise plant` and `poise controller` (the controller needs the references).
#[derive(Args, Debug, Clone)]
pub struct ScenarioArgs {
    /// Scenario: walk-10s (sagittal) or walk-10s-2d (with lateral sway).
    #[arg(long, value_parser = PossibleValuesParser::new(Scenario::NAMES), default_value = "walk-10s")]
    pub scenario: String,
    /// Push along x: none, const:A, const:A:START:END, imp:START:DURATION:A (m/s², s).
    #[arg(long, default_value = "imp:2.4:0.05:0.5")]
    pub push: String,
    /// Push along y (2-D scenarios).
    #[arg(long, default_value = "none")]
    pub push_y: String,
    /// Override the scenario's duration, s.
    #[arg(long, value_parser = crate::limits::positive)]
    pub duration: Option<f64>,
}

/// How the MPC is posed: shared by `poise run` and `poise controller`.
#[derive(Args, Debug, Clone)]
pub struct ControllerArgs {
    /// Controller: a formulation, or Eclip (E with clipping instead of ZMP constraints).
    #[arg(long, value_parser = crate::choice::closed::<Scheme>(), default_value = "D")]
    pub formulation: Scheme,
    /// Tracked output.
    #[arg(long, value_parser = crate::choice::closed::<Output>(), default_value = "cop")]
    pub objective: Output,
    /// ZMP constraints: hard (the paper's protocol) or soft (exact L1 slack).
    #[arg(long, value_parser = crate::choice::closed::<ConstraintMode>(), default_value = "hard")]
    pub constraints: ConstraintMode,
    /// QP form.
    #[arg(long, value_parser = crate::choice::closed::<QpForm>(), default_value = "sparse")]
    pub qp: QpForm,
    /// Backend instead of the QP form's default.
    #[arg(long, value_parser = crate::choice::closed::<BackendKind>())]
    pub backend: Option<BackendKind>,
}

impl Default for ScenarioArgs {
    fn default() -> Self {
        Self {
            scenario: "walk-10s".into(),
            push: "imp:2.4:0.05:0.5".into(),
            push_y: "none".into(),
            duration: None,
        }
    }
}

impl Default for ControllerArgs {
    fn default() -> Self {
        Self {
            formulation: Scheme::Formulation(Formulation::D),
            objective: Output::Cop,
            constraints: ConstraintMode::Hard,
            qp: QpForm::Sparse,
            backend: None,
        }
    }
}

#[derive(Args, Debug, Clone)]
pub struct RunArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    pub controller: ControllerArgs,
    /// Log every tick to this MCAP file (Foxglove-ready JSON channels).
    #[arg(long, value_name = "FILE")]
    pub log: Option<PathBuf>,
    /// Exit non-zero (after writing everything) if the log lost any record.
    #[arg(long)]
    pub log_strict: bool,
    /// Write the traces as JSON.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Write SVG figures into this directory.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
}

impl RunArgs {
    /// The README's main job: walk-10s, D tracking the COP, a 0.5 m/s² impulse at 2.4 s.
    pub fn main_job() -> Self {
        Self {
            scenario: ScenarioArgs::default(),
            controller: ControllerArgs::default(),
            log: Some(PathBuf::from("poise-run.mcap")),
            log_strict: false,
            json: None,
            plot: Some(PathBuf::from("poise-run")),
        }
    }
}

/// Parses the scenario flags into a scenario and one push per axis.
/// What a run stores per MPC tick and axis (its trace), bytes, rounded up.
const TRACE_BYTES_PER_TICK: f64 = 192.0;

pub fn setup_scenario(args: &ScenarioArgs) -> anyhow::Result<(Scenario, Vec<Disturbance>)> {
    let mut scenario = Scenario::by_name(&args.scenario)?;
    if let Some(d) = args.duration {
        scenario.duration = d;
    }
    // Per tick and axis the run keeps its trace (about 20 numbers).
    let ticks = scenario.duration / poise::mpc::Params::default().dt;
    crate::limits::check_memory(
        "the run's trace",
        "--duration",
        ticks,
        TRACE_BYTES_PER_TICK * scenario.axes.len() as f64,
    )?;
    let mut pushes = vec![args.push.parse::<Disturbance>().context("--push")?];
    if scenario.axes.len() > 1 {
        pushes.push(args.push_y.parse::<Disturbance>().context("--push-y")?);
    } else if args.push_y != "none" {
        anyhow::bail!("--push-y needs a 2-D scenario (walk-10s-2d)");
    }
    Ok((scenario, pushes))
}

/// The controller flags as a run config (DESIGN §5 defaults otherwise).
pub fn setup_config(args: &ControllerArgs) -> RunConfig {
    RunConfig::with_controller(LipmConfig {
        scheme: args.formulation,
        objective: args.objective,
        constraints: args.constraints,
        backend: args.backend.unwrap_or(args.qp.backend()),
        ..LipmConfig::default()
    })
}

/// Parses the flags into a scenario, pushes and run config.
pub fn setup(args: &RunArgs) -> anyhow::Result<(Scenario, Vec<Disturbance>, RunConfig)> {
    let (scenario, pushes) = setup_scenario(&args.scenario)?;
    Ok((scenario, pushes, setup_config(&args.controller)))
}

pub fn run(args: &RunArgs) -> anyhow::Result<()> {
    crate::limits::check_outputs(&[args.log.as_deref(), args.json.as_deref()], &[args.plot.as_deref()])?;
    let (scenario, pushes, config) = setup(args)?;
    // Ctrl-C ends the run at the next tick; the log is then finalised as usual.
    let stop = install_interrupt_flag()?;
    let result = match &args.log {
        None => poise::sim::run(&scenario, &pushes, &config, &mut NoObserver, Some(&stop))?,
        Some(path) => {
            let mut log_config = run_logger_config(config.controller.params.n, scenario.axes.len());
            log_config.metadata = BTreeMap::from([
                ("scenario".to_string(), scenario.name.clone()),
                ("formulation".to_string(), config.controller.scheme.label().to_string()),
                ("objective".to_string(), config.controller.objective.label().to_string()),
                (
                    "constraints".to_string(),
                    config.controller.constraints.label().to_string(),
                ),
                ("backend".to_string(), config.controller.backend.label().to_string()),
                (
                    "push".to_string(),
                    pushes.iter().map(|p| p.to_string()).collect::<Vec<_>>().join(", "),
                ),
            ]);
            let logger = McapLogger::create(path, log_config)
                .with_context(|| format!("cannot create the log {}", path.display()))?;
            let mut observer = LogObserver::new(logger);
            let result = poise::sim::run(&scenario, &pushes, &config, &mut observer, Some(&stop))?;
            let summary = observer.into_inner().finish()?;
            println!(
                "wrote {} ({} ticks, {} dropped, {:.1} MB)",
                summary.path.display(),
                summary.written,
                summary.dropped,
                summary.bytes as f64 / 1e6
            );
            crate::plant_log::check_strict(args.log_strict, summary.dropped)?;
            result
        }
    };
    print_summary(&scenario, &pushes, &config, &result);
    if let Some(path) = &args.json {
        let text = serde_json::to_string(&result)?;
        std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    if let Some(dir) = &args.plot {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let name = format!(
            "{} {}",
            config.controller.scheme,
            config.controller.objective.label().to_uppercase()
        );
        figures::write_runs(
            &dir.join("run.svg"),
            &format!("poise run: {} — {name}, push {}", scenario.name, pushes[0]),
            &[(name, &result, config.controller.objective == Output::Cp)],
        )?;
    }
    match &result.outcome {
        Outcome::Failed(f) => anyhow::bail!("the run failed at t = {:.3} s: {}", f.time, f.reason.describe()),
        _ => Ok(()),
    }
}

fn print_summary(scenario: &Scenario, pushes: &[Disturbance], config: &RunConfig, r: &RunResult) {
    let pushes: Vec<String> = pushes
        .iter()
        .enumerate()
        .map(|(i, p)| format!("{}: {p}", AXIS_NAMES[i]))
        .collect();
    println!(
        "{} | {} tracking the {} | {} constraints | backend {} | push {}",
        scenario.name,
        config.controller.scheme,
        config.controller.objective.label().to_uppercase(),
        config.controller.constraints.label(),
        config.controller.backend.label(),
        pushes.join(", ")
    );
    match r.outcome {
        Outcome::Survived => println!("survived {:.2} s", scenario.duration),
        Outcome::Failed(f) => println!("FAILED at t = {:.3} s: {}", f.time, f.reason.describe()),
        Outcome::Interrupted { time } => println!("interrupted at t = {time:.3} s"),
    }
    println!(
        "max SP margin used {:.1}% of the half-width | saturated commands {} of {} ticks",
        100.0 * r.max_sp_usage,
        r.saturated_ticks,
        r.t.len()
    );
    let ticks = &r.tick_time_us;
    println!(
        "controller tick ({} axes): median {:.1} µs, p99 {:.1} µs, max {:.1} µs",
        r.axes.len(),
        ticks.median,
        ticks.p99,
        ticks.max
    );
}
