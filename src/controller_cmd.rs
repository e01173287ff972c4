//! `poise controller`: the MPC of DESIGN §5 as its own process, answering a
//! `poise plant` over iceoryx2 (DESIGN §8, crates/ipc).
//!
//! It serves states as they come, in either plant mode: each valid state is
//! measured into the scenario's `LipmController` (the same code as the
//! in-process runner) and answered through the command blackboard. The tick —
//! receive, step, answer — allocates nothing (§9; `tests/ipc_alloc.rs`). When the
//! plant goes quiet for `--plant-check-ms` the controller judges the plant's node:
//! dead or gone, it says so once, removes the stale resources and idles in
//! blocking waits (after at most `DEFAULT_SPIN` of polling) until a plant comes back or `--max-idle` passes.
//! A state flagged as the end of the run ends the process (unless `--serve`).

use std::time::{Duration, Instant};

use anyhow::Context as _;
use clap::Args;
use poise::humanoid::LipmController;
use poise::ipc::{ControllerEndpoint, Incoming, Namespace, Peer, COMMAND_FAILED, DEFAULT_NAMESPACE, STATE_END};
use poise::sim::runner::Percentiles;
use poise::sim::{RunConfig, Scenario};

use crate::run_cmd::{setup_config, setup_scenario, ControllerArgs, ScenarioArgs};

#[derive(Args, Debug, Clone)]
pub struct ControllerCmdArgs {
    /// Experiment namespace: services are poise/NAME/...
    #[arg(long, default_value = DEFAULT_NAMESPACE)]
    pub namespace: String,
    /// The scenario whose references are tracked (the push flags are the plant's and are ignored here).
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    #[command(flatten)]
    pub controller: ControllerArgs,
    /// Silence after which the plant's liveness is checked, ms.
    #[arg(long, default_value_t = 50.0)]
    pub plant_check_ms: f64,
    /// Exit after this long without a plant, s (0: never).
    #[arg(long, default_value_t = 0.0)]
    pub max_idle: f64,
    /// Keep serving after a run ends (default: exit with the plant's last state).
    #[arg(long)]
    pub serve: bool,
}

/// Counts and timings over the controller's life.
struct Stats {
    ticks: usize,
    failed: usize,
    /// Receive to answer, µs.
    compute_us: Vec<f64>,
    /// Publication to answer (the state's age plus the compute time), µs.
    response_us: Vec<f64>,
    /// Ticks answered later than T after the state's publication.
    deadline_misses: usize,
    plant_losses: usize,
}

pub fn run(args: &ControllerCmdArgs) -> anyhow::Result<()> {
    let (scenario, _) = setup_scenario(&args.scenario)?;
    let config = setup_config(&args.controller)?;
    let ns = Namespace::new(&args.namespace)?;
    let stop = poise::log::install_interrupt_flag()?;
    let mut ep = ControllerEndpoint::open(&ns, Duration::from_secs(5))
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
        config.scheme,
        config.objective.label().to_uppercase()
    );
    let mut controller = LipmController::new(&scenario.axes, scenario.duration, &config.controller())?;
    let mut stats = Stats {
        ticks: 0,
        failed: 0,
        compute_us: Vec::with_capacity(controller.ticks() + 16),
        response_us: Vec::with_capacity(controller.ticks() + 16),
        deadline_misses: 0,
        plant_losses: 0,
    };
    let mut run_id = 0;
    let mut first_of_run = true;
    let check_after = Duration::from_secs_f64(args.plant_check_ms / 1e3);
    let mut quiet_since = Instant::now();
    let mut idle = false;
    let mut seen_plant = false;
    let mut ended = false;
    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
        match ep.wait_state(check_after)? {
            Incoming::State(state) => {
                let received = Instant::now();
                quiet_since = received;
                seen_plant = true;
                if idle && stats.plant_losses > 0 {
                    eprintln!("controller: a plant is back");
                }
                idle = false;
                if state.flags & STATE_END != 0 {
                    ended = true;
                    if args.serve {
                        eprintln!("controller: run over, serving the next");
                        continue;
                    }
                    break;
                }
                if state.run_id != run_id {
                    if run_id != 0 {
                        // A new plant run: start from fresh MPCs (allocates; once per run).
                        controller = LipmController::new(&scenario.axes, scenario.duration, &config.controller())?;
                    }
                    run_id = state.run_id;
                    first_of_run = true;
                }
                let cmd = poise::ipc_tick::tick(&mut controller, &state, received);
                ep.answer(&cmd)?;
                stats.ticks += 1;
                stats.failed += usize::from(cmd.status == COMMAND_FAILED);
                let response_us = poise::ipc::monotonic_ns().saturating_sub(state.sent_ns) as f64 / 1e3;
                // The first state of a run may have waited for this controller to start.
                let first = std::mem::replace(&mut first_of_run, false);
                stats.deadline_misses += usize::from(!first && response_us > config.params.dt * 1e6);
                if !first && stats.compute_us.len() < stats.compute_us.capacity() {
                    stats.compute_us.push(cmd.compute_ns as f64 / 1e3);
                    stats.response_us.push(response_us);
                }
            }
            Incoming::Quiet => match ep.plant() {
                Peer::Alive => quiet_since = Instant::now(),
                lost => {
                    if !idle && seen_plant {
                        let what = if lost == Peer::Dead { "dead" } else { "gone" };
                        eprintln!("controller: plant {what}; idling until one comes back");
                        let cleaned = ep.cleanup_dead();
                        if cleaned > 0 {
                            eprintln!("controller: removed the stale resources of {cleaned} dead node(s)");
                        }
                        stats.plant_losses += 1;
                    }
                    idle = true;
                    if args.max_idle > 0.0 && quiet_since.elapsed().as_secs_f64() >= args.max_idle {
                        eprintln!("controller: no plant for {:.1} s, exiting", args.max_idle);
                        break;
                    }
                }
            },
        }
    }
    print_summary(&scenario, &config, &stats, &ep, ended);
    Ok(())
}

fn print_summary(scenario: &Scenario, config: &RunConfig, s: &Stats, ep: &ControllerEndpoint, ended: bool) {
    let c = Percentiles::of(&s.compute_us);
    let resp = Percentiles::of(&s.response_us);
    let r = ep.rejections;
    println!(
        "controller: {} | {} tracking the {} | {} ticks answered, {} failed, run {}",
        scenario.name,
        config.scheme,
        config.objective.label().to_uppercase(),
        s.ticks,
        s.failed,
        if ended { "ended" } else { "not ended" }
    );
    println!(
        "controller: state published to answer written median {:.1} µs, p99 {:.1} µs, max {:.1} µs | {} deadline misses (> T)",
        resp.median, resp.p99, resp.max, s.deadline_misses
    );
    println!(
        "controller: compute median {:.1} µs, p99 {:.1} µs, max {:.1} µs | faults: rejected states {} (non-finite {}, counts {}, stale seq {}), plant losses {}",
        c.median, c.p99, c.max, r.total(), r.non_finite, r.bad_count, r.stale_sequence, s.plant_losses
    );
}
