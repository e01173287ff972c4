//! `poise plant`: the LIPM world of DESIGN §5 as its own process, talking to a
//! `poise controller` over iceoryx2 (DESIGN §8). The loop, its fault handling
//! and its result are `poise_ipc::run_plant`; this command parses, opens the
//! endpoint, attaches the MCAP log, prints the summary and writes the JSON.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context as _;
use clap::Args;
use poise::ipc::{
    run_plant, Ending, Mode, Namespace, OnControllerLoss, PlantEndpoint, PlantRun, PlantSettings, DEFAULT_NAMESPACE,
};
use poise::log::{install_interrupt_flag, McapLogger};
use poise::sim::runner::Percentiles;
use poise::sim::{run_logger_config, LogObserver};
use poise::sim::{NoObserver, RunConfig, Scenario};

use crate::run_cmd::{setup_scenario, ScenarioArgs};

#[derive(Args, Debug, Clone)]
pub struct PlantArgs {
    /// Experiment namespace: services are poise/NAME/...
    #[arg(long, default_value = DEFAULT_NAMESPACE)]
    pub namespace: String,
    /// lockstep (deterministic: wait for each answer) or realtime (1 kHz wall clock).
    #[arg(long, value_enum, default_value_t = Mode::Lockstep)]
    pub mode: Mode,
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// What to do when the controller is lost: wait (for a reconnection) or end.
    #[arg(long, value_enum, default_value_t = OnControllerLoss::Wait)]
    pub on_controller_loss: OnControllerLoss,
    /// How long to wait for a controller, at the start and after a loss, s.
    #[arg(long, default_value_t = 30.0)]
    pub connect_timeout: f64,
    /// Lockstep: an answer later than this from a live controller gets the fallback, ms.
    #[arg(long, default_value_t = 1000.0)]
    pub answer_timeout_ms: f64,
    /// Lockstep: publish tick k no earlier than k T PACE of wall time after the
    /// start (1: as slow as real time, to watch it; 0: as fast as the controller).
    /// Pacing changes no result.
    #[arg(long, default_value_t = 0.0)]
    pub pace: f64,
    /// Log every tick to this MCAP file (the run logger's channels).
    #[arg(long, value_name = "FILE")]
    pub log: Option<PathBuf>,
    /// Write the traces, faults and summary as JSON.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
}

pub fn run(args: &PlantArgs) -> anyhow::Result<()> {
    let (scenario, pushes) = setup_scenario(&args.scenario)?;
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
    let settings = PlantSettings {
        mode: args.mode,
        on_loss: args.on_controller_loss,
        connect_timeout: Duration::from_secs_f64(args.connect_timeout),
        answer_timeout: Duration::from_secs_f64(args.answer_timeout_ms / 1e3),
        pace: args.pace,
    };
    let result = match &args.log {
        None => run_plant(ep, &scenario, &pushes, &config, &settings, &mut NoObserver, &stop)?,
        Some(path) => {
            let mut log_config = run_logger_config(config.controller.params.n, scenario.axes.len());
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
            result
        }
    };
    print_summary(&scenario, &config, &result);
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string(&result)?)
            .with_context(|| format!("cannot write {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    Ok(())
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
