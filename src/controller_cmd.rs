//! `poise controller`: the MPC of DESIGN §5 as its own process, answering a
//! `poise plant` over iceoryx2 (DESIGN §8); with `--robot g1`, the walking
//! controller (DESIGN §12) answering `poise plant --robot g1`. The loops and
//! their allocation-free ticks are `poise_ipc::run_controller` and
//! `poise_ipc::run_humanoid_controller`; this command parses, opens the endpoint
//! and prints the summary.

use std::time::Duration;

use anyhow::Context as _;
use clap::Args;
use poise::ipc::{
    run_controller, run_humanoid_controller, ControllerEndpoint, ControllerRun, ControllerSettings,
    HumanoidControllerEndpoint, Namespace, DEFAULT_NAMESPACE,
};
use poise::sim::humanoid::{HumanoidScenario, WalkConfig};
use poise::sim::multibody::Robot;

use crate::run_cmd::{setup_config, setup_scenario, ControllerArgs, ScenarioArgs};

#[derive(Args, Debug, Clone)]
pub struct ControllerCmdArgs {
    /// Experiment namespace: services are poise/NAME/...
    #[arg(long, default_value = DEFAULT_NAMESPACE)]
    pub namespace: String,
    /// The walking controller of this robot (only `g1` walks) instead of the LIPM
    /// MPC, for `poise plant --robot g1`: the walk (steps, step length) and the
    /// standing posture come with the plant's first state; --formulation,
    /// --objective and --backend apply, the scenario flags do not.
    #[arg(long, value_parser = crate::choice::closed::<Robot>())]
    pub robot: Option<Robot>,
    /// The scenario whose references are tracked (the push flags are the plant's and are ignored here).
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    pub controller: ControllerArgs,
    /// Silence after which the plant's liveness is checked, ms.
    #[arg(long, default_value_t = 50.0, value_parser = crate::limits::positive)]
    pub plant_check_ms: f64,
    /// Exit after this long without a plant, s (0: never).
    #[arg(long, default_value_t = 0.0, value_parser = crate::limits::non_negative)]
    pub max_idle: f64,
    /// Keep serving after a run ends (default: exit with the plant's last state).
    #[arg(long)]
    pub serve: bool,
}

impl ControllerCmdArgs {
    fn settings(&self) -> ControllerSettings {
        ControllerSettings {
            plant_check: Duration::from_secs_f64(self.plant_check_ms / 1e3),
            max_idle: (self.max_idle > 0.0).then(|| Duration::from_secs_f64(self.max_idle)),
            serve: self.serve,
        }
    }
}

/// `poise controller --robot`: the walking controller, configured as `poise walk`
/// configures it by default (the walk itself comes from the plant).
fn run_humanoid(args: &ControllerCmdArgs, robot: Robot) -> anyhow::Result<()> {
    if robot != Robot::G1 {
        anyhow::bail!("only `--robot g1` walks (got `{robot}`)");
    }
    let scenario = HumanoidScenario::preset("g1-stand").context("the g1-stand scenario")?;
    let mut config = WalkConfig::new(scenario);
    config.robot = robot;
    config.scheme = args.controller.formulation;
    config.objective = args.controller.objective;
    if let Some(backend) = args.controller.backend {
        config.backend = backend;
    }
    let ns = Namespace::new(&args.namespace)?;
    let stop = poise::log::install_interrupt_flag()?;
    let ep = HumanoidControllerEndpoint::open_for(&ns, Duration::from_secs(5))
        .with_context(|| format!("cannot open the services of namespace `{}`", ns.as_str()))?;
    eprintln!(
        "controller: namespace `{}`, {robot} walking controller ({} tracking the {}), waiting for a plant",
        ns.as_str(),
        config.scheme,
        config.objective.label().to_uppercase()
    );
    let s = run_humanoid_controller(ep, &config, &args.settings(), &stop)?;
    print_summary(&format!("{robot} walking controller"), "1 ms", &s);
    Ok(())
}

pub fn run(args: &ControllerCmdArgs) -> anyhow::Result<()> {
    if let Some(robot) = args.robot {
        return run_humanoid(args, robot);
    }
    let (scenario, _) = setup_scenario(&args.scenario)?;
    let config = setup_config(&args.controller);
    let ns = Namespace::new(&args.namespace)?;
    let stop = poise::log::install_interrupt_flag()?;
    let ep = ControllerEndpoint::open(&ns, Duration::from_secs(5))
        .with_context(|| format!("cannot open the services of namespace `{}`", ns.as_str()))?;
    if ep.cleaned_nodes() > 0 {
        eprintln!(
            "controller: removed the stale resources of {} dead node(s)",
            ep.cleaned_nodes()
        );
    }
    eprintln!(
        "controller: namespace `{}`, {} tracking the {}, waiting for a plant",
        ns.as_str(),
        config.controller.scheme,
        config.controller.objective.label().to_uppercase()
    );
    let result = run_controller(ep, &scenario, &config, &args.settings(), &stop)?;
    let what = format!(
        "{} | {} tracking the {}",
        scenario.name,
        config.controller.scheme,
        config.controller.objective.label().to_uppercase()
    );
    print_summary(&what, "T", &result);
    Ok(())
}

/// The controller's run: `what` it ran, and its deadline (`period`).
fn print_summary(what: &str, period: &str, s: &ControllerRun) {
    let (c, resp, r) = (&s.compute_us, &s.response_us, s.rejections);
    println!(
        "controller: {what} | {} ticks answered, {} failed, run {}",
        s.ticks,
        s.failed,
        if s.ended { "ended" } else { "not ended" }
    );
    println!(
        "controller: state published to answer written median {:.1} µs, p99 {:.1} µs, max {:.1} µs | {} deadline misses (> {period})",
        resp.median, resp.p99, resp.max, s.deadline_misses
    );
    println!(
        "controller: compute median {:.1} µs, p99 {:.1} µs, max {:.1} µs | faults: rejected states {} (non-finite {}, counts {}, stale seq {}), plant losses {}",
        c.median, c.p99, c.max, r.total(), r.non_finite, r.bad_count, r.stale_sequence, s.plant_losses
    );
}
