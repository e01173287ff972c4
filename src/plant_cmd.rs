//! `poise plant`: the LIPM world of DESIGN §5 as its own process, talking to a
//! `poise controller` over iceoryx2 (DESIGN §8, crates/ipc).
//!
//! Lockstep (default): each control tick the plant publishes state k and waits
//! for the command that answers it, then integrates the ten 1 ms steps exactly
//! as the in-process runner does (the same `LipmWorld`), so the traces are the
//! runner's bit for bit. Real time: the plant steps at 1 kHz on the wall clock,
//! publishes every tenth step and applies each answer from the first step after
//! it arrives; an answer missing at the next control tick is a deadline miss and
//! the last command is held.
//!
//! Faults (DESIGN §8): a controller that dies (its iceoryx2 node reads
//! dead: checked after 2 ms of silence, then every 2 ms) is detected within one
//! control period. The fallback is to hold the COP still: the COP-rate command
//! is replaced by zero for the tick (the last feasible command, set to zero), the
//! fault is printed and recorded, the dead controller's stale resources are
//! removed, and the plant then waits for a controller to reconnect
//! (`--on-controller-loss wait`, sim time frozen in lockstep, the fallback held
//! in real time) or ends the run (`end`). A live controller whose answer is later
//! than `--answer-timeout-ms` gets the same fallback for that tick.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant, SystemTime};

use anyhow::Context as _;
use clap::Args;
use poise::ipc::{
    qp_status_from_code, source_from_code, Answer, AxisState, ControllerCommand, Namespace, PlantEndpoint, PlantState,
    COMMAND_FAILED, DEFAULT_NAMESPACE, STATE_END, STATE_FALLBACK_SEEN,
};
use poise::log::{install_interrupt_flag, McapLogger};
use poise::mpc::{CommandSource, Measurement, QpStatus};
use poise::sim::runner::{AxisTick, Percentiles};
use poise::sim::{run_logger_config, LogObserver};
use poise::sim::{Disturbance, FailReason, Failure, LipmWorld, NoObserver, RunConfig, Scenario, TickObserver};

use crate::run_cmd::{setup_scenario, ScenarioArgs};

mod loops;
use loops::{LoopOptions, LIVENESS_AFTER, LIVENESS_EVERY};

#[derive(Args, Debug, Clone)]
pub struct PlantArgs {
    /// Experiment namespace: services are poise/NAME/...
    #[arg(long, default_value = DEFAULT_NAMESPACE)]
    pub namespace: String,
    /// lockstep (deterministic: wait for each answer) or realtime (1 kHz wall clock).
    #[arg(long, default_value = "lockstep")]
    pub mode: String,
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// What to do when the controller is lost: wait (for a reconnection) or end.
    #[arg(long, default_value = "wait")]
    pub on_controller_loss: String,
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

#[derive(Debug, Clone, Copy, PartialEq)]
enum Mode {
    Lockstep,
    Realtime,
}

/// One fault the plant saw and what it did about it.
#[derive(Debug, Clone, serde::Serialize)]
struct Fault {
    kind: &'static str,
    /// Sim time of the tick the fallback was applied to, s.
    t: f64,
    tick: u64,
    /// From publishing the unanswered state to the detection, ms.
    waited_ms: f64,
    /// Wall clock of the detection, ns since the Unix epoch (for tests).
    detected_unix_ns: u128,
    fallback: &'static str,
    /// Wall time until a controller answered again, ms (None: never).
    reconnected_after_ms: Option<f64>,
}

/// Per-tick traces, named as `poise run --json` names them.
#[derive(Debug, Clone, Default, serde::Serialize)]
struct AxisTrace {
    x: Vec<f64>,
    xd: Vec<f64>,
    xdd: Vec<f64>,
    p: Vec<f64>,
    cop_rate_cmd: Vec<f64>,
    cop_rate_applied: Vec<f64>,
    next_cop: Vec<f64>,
    status: Vec<QpStatus>,
    source: Vec<CommandSource>,
    iterations: Vec<u32>,
}

#[derive(Debug, Clone, serde::Serialize)]
struct Summary {
    mode: &'static str,
    namespace: String,
    ticks: usize,
    /// Plant: from publishing a state to reading its answer, µs.
    round_trip_us: Percentiles,
    /// The controller's own time per tick (receive to answer), µs.
    controller_compute_us: Percentiles,
    /// Round trip minus the controller's compute time: what the IPC adds, µs.
    overhead_us: Percentiles,
    /// Lockstep: answers slower than T; real time: answers missing at the next tick.
    deadline_misses: usize,
    /// Real time: 1 ms plant steps that started more than a slot late (the plant
    /// itself stalled, then caught up on the wall clock).
    late_slots: usize,
    fallback_ticks: usize,
    rejected_commands: u64,
    /// Real time: well-formed answers that came after the next state (not applied).
    late_answers: u64,
    cleaned_nodes_at_start: usize,
    faults: Vec<Fault>,
}

#[derive(Debug, serde::Serialize)]
struct PlantOutput {
    #[serde(flatten)]
    outcome: Ending,
    t: Vec<f64>,
    axes: Vec<AxisTrace>,
    summary: Summary,
}

#[derive(Debug, Clone, Copy, serde::Serialize)]
#[serde(tag = "outcome", rename_all = "snake_case")]
enum Ending {
    Survived,
    Failed(Failure),
    Interrupted { time: f64 },
    ControllerLost { time: f64 },
}

/// The loop's state shared by both modes.
struct Plant<'a> {
    ep: PlantEndpoint,
    world: LipmWorld,
    scenario: &'a Scenario,
    pushes: Vec<Disturbance>,
    config: RunConfig,
    timelines: Vec<poise::mpc::Timeline>,
    axes: Vec<AxisTrace>,
    t: Vec<f64>,
    rtt_us: Vec<f64>,
    compute_us: Vec<f64>,
    overhead_us: Vec<f64>,
    deadline_misses: usize,
    late_slots: usize,
    fallback_ticks: usize,
    faults: Vec<Fault>,
    /// A controller has answered since the start or the last loss.
    connected: bool,
    lost_at: Option<Instant>,
}

pub fn run(args: &PlantArgs) -> anyhow::Result<()> {
    let mode = match args.mode.as_str() {
        "lockstep" => Mode::Lockstep,
        "realtime" => Mode::Realtime,
        other => anyhow::bail!("--mode must be lockstep or realtime, got `{other}`"),
    };
    let end_on_loss = match args.on_controller_loss.as_str() {
        "wait" => false,
        "end" => true,
        other => anyhow::bail!("--on-controller-loss must be wait or end, got `{other}`"),
    };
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
    let ticks = (scenario.duration / config.params.dt).round() as usize;
    let omega = config.params.omega();
    let mut plant = Plant {
        ep,
        world: LipmWorld::new(&scenario, &pushes, &config)?,
        scenario: &scenario,
        pushes: pushes.clone(),
        config,
        timelines: scenario
            .axes
            .iter()
            .map(|p| p.sample(config.params.dt, ticks + config.params.n + 1, omega))
            .collect(),
        axes: vec![AxisTrace::default(); scenario.axes.len()],
        t: Vec::with_capacity(ticks),
        rtt_us: Vec::with_capacity(ticks),
        compute_us: Vec::with_capacity(ticks),
        overhead_us: Vec::with_capacity(ticks),
        deadline_misses: 0,
        late_slots: 0,
        fallback_ticks: 0,
        faults: Vec::new(),
        connected: false,
        lost_at: None,
    };
    let opts = LoopOptions {
        ticks,
        end_on_loss,
        connect_timeout: Duration::from_secs_f64(args.connect_timeout),
        answer_timeout: Duration::from_secs_f64(args.answer_timeout_ms / 1e3),
        pace: args.pace.max(0.0),
        stop: &stop,
    };
    let run = |plant: &mut Plant, observer: &mut dyn TickObserver| match mode {
        Mode::Lockstep => plant.lockstep(&opts, observer),
        Mode::Realtime => plant.realtime(&opts, observer),
    };
    let ending = match &args.log {
        None => run(&mut plant, &mut NoObserver)?,
        Some(path) => {
            let mut log_config = run_logger_config(config.params.n, scenario.axes.len());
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
            let ending = run(&mut plant, &mut observer)?;
            let s = observer.into_inner().finish()?;
            println!(
                "wrote {} ({} ticks, {} dropped)",
                s.path.display(),
                s.written,
                s.dropped
            );
            ending
        }
    };
    plant.finish(&args.mode, &ns, cleaned, ending, args.json.as_ref())
}

/// The state at tick k, and what the controller is to measure (DESIGN §5).
fn state_of(world: &LipmWorld, k: usize, t: f64, flags: u32, fallback_seen: bool) -> (PlantState, [Measurement; 2]) {
    let n = world.axis_count();
    let mut s = PlantState {
        tick: k as u64,
        t,
        flags: flags | if fallback_seen { STATE_FALLBACK_SEEN } else { 0 },
        axis_count: n as u32,
        ..PlantState::default()
    };
    let mut m = [Measurement::default(); 2];
    for (i, slot) in m.iter_mut().enumerate().take(n) {
        *slot = world.measure(i, t);
        s.axes[i] = AxisState {
            x: slot.x,
            xd: slot.xd,
            xdd: slot.xdd,
            p: slot.p,
        };
    }
    (s, m)
}

/// The actuator: each axis's command saturated to ±pd_max.
fn apply(world: &LipmWorld, cmd: &ControllerCommand, applied: &mut [f64; 2]) {
    for (i, a) in applied.iter_mut().enumerate().take(world.axis_count()) {
        *a = world.saturate(i, cmd.axes[i].cop_rate);
    }
}

fn unix_ns() -> u128 {
    SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0)
}

impl Plant<'_> {
    fn axis_count(&self) -> usize {
        self.world.axis_count()
    }

    fn record_answer(&mut self, sent: Instant, cmd: &ControllerCommand) {
        if !self.connected {
            // The first answer after (re)connecting includes the wait for the
            // controller: not a round trip.
            if let (Some(at), Some(f)) = (self.lost_at.take(), self.faults.last_mut()) {
                f.reconnected_after_ms = Some(at.elapsed().as_secs_f64() * 1e3);
                eprintln!(
                    "plant: controller reconnected after {:.1} ms",
                    at.elapsed().as_secs_f64() * 1e3
                );
            }
            self.connected = true;
            return;
        }
        let rtt = sent.elapsed().as_secs_f64() * 1e6;
        let compute = cmd.compute_ns as f64 / 1e3;
        self.rtt_us.push(rtt);
        self.compute_us.push(compute);
        self.overhead_us.push(rtt - compute);
        if rtt > self.config.params.dt * 1e6 {
            self.deadline_misses += 1;
        }
    }

    fn fault(&mut self, kind: &'static str, k: usize, t: f64, sent: Instant) {
        let waited_ms = sent.elapsed().as_secs_f64() * 1e3;
        eprintln!(
            "plant: FAULT {kind} at t = {t:.3} s (tick {k}) after {waited_ms:.1} ms; fallback: COP rate held at zero"
        );
        self.faults.push(Fault {
            kind,
            t,
            tick: k as u64,
            waited_ms,
            detected_unix_ns: unix_ns(),
            fallback: "cop_rate_zero",
            reconnected_after_ms: None,
        });
        self.fallback_ticks += 1;
        let cleaned = self.ep.cleanup_dead();
        if cleaned > 0 {
            eprintln!("plant: removed the stale resources of {cleaned} dead node(s)");
        }
        self.connected = false;
        self.lost_at = Some(Instant::now());
    }

    /// Records tick k (with the command's view or the fallback's) and lets the observer see it.
    fn observe(
        &mut self,
        observer: &mut dyn TickObserver,
        k: usize,
        t: f64,
        m: &[Measurement; 2],
        cmd: Option<&ControllerCommand>,
        applied: &[f64; 2],
    ) {
        let n = self.axis_count();
        let omega = self.config.params.omega();
        let view = |i: usize| {
            let tl = &self.timelines[i];
            let k = k.min(tl.pref.len() - 1);
            let c = cmd.map(|c| c.axes[i]).unwrap_or_default();
            let fallback = cmd.is_none();
            AxisTick {
                measurement: m[i],
                cp: m[i].x + m[i].xd / omega,
                pref: tl.pref[k],
                cp_ref: tl.cp_ref[k],
                pmin: tl.pmin[k],
                pmax: tl.pmax[k],
                a_ext: self.world.push_at(i, t),
                u0: c.u0,
                cop_rate_cmd: if fallback { 0.0 } else { c.cop_rate },
                cop_rate_applied: applied[i],
                next_cop: c.next_cop,
                predicted_cop: &[],
                status: if fallback {
                    QpStatus::NotSolved
                } else {
                    qp_status_from_code(c.qp_status)
                },
                source: if fallback {
                    CommandSource::Hold
                } else {
                    source_from_code(c.source)
                },
                iterations: c.iterations,
                solve_time_us: c.solve_time_us,
                primal_residual: f64::NAN,
            }
        };
        let views = [view(0), view(n - 1)];
        observer.on_tick(t, &views[..n]);
        self.t.push(t);
        for (trace, v) in self.axes.iter_mut().zip(&views[..n]) {
            trace.x.push(v.measurement.x);
            trace.xd.push(v.measurement.xd);
            trace.xdd.push(v.measurement.xdd);
            trace.p.push(v.measurement.p);
            trace.cop_rate_cmd.push(v.cop_rate_cmd);
            trace.cop_rate_applied.push(v.cop_rate_applied);
            trace.next_cop.push(v.next_cop);
            trace.status.push(v.status);
            trace.source.push(v.source);
            trace.iterations.push(v.iterations);
        }
    }

    /// The runner's rule: a QP not solved under the hard protocol ends the run.
    fn judge(&self, t: f64, cmd: &ControllerCommand) -> Option<Failure> {
        if cmd.status == COMMAND_FAILED {
            return Some(Failure {
                time: t,
                reason: FailReason::Controller { axis: 0 },
            });
        }
        for (i, a) in cmd.axes().iter().enumerate() {
            let status = qp_status_from_code(a.qp_status);
            if !status.is_optimal() && self.config.constraints == poise::sim::ConstraintMode::Hard {
                return Some(Failure {
                    time: t,
                    reason: FailReason::QpNotSolved { axis: i, status },
                });
            }
        }
        None
    }

    /// Waits for the answer to `seq`: through an absent controller (not yet
    /// connected, or reconnecting) up to the connect timeout.
    fn await_answer(&mut self, seq: u64, opts: &LoopOptions) -> anyhow::Result<(Answer, Instant)> {
        let sent = Instant::now();
        let n = self.axis_count() as u32;
        loop {
            let answer = self
                .ep
                .wait_command(seq, n, opts.answer_timeout, LIVENESS_AFTER, LIVENESS_EVERY)?;
            match answer {
                Answer::Lost(_) if !self.connected => {
                    if sent.elapsed() >= opts.connect_timeout || opts.stop.load(Ordering::Relaxed) {
                        return Ok((answer, sent));
                    }
                    self.ep.cleanup_dead();
                    self.ep.update_connections()?;
                    // No controller: look again in 10 ms (opening and cleaning cost file I/O).
                    std::thread::sleep(Duration::from_millis(10));
                }
                _ => return Ok((answer, sent)),
            }
        }
    }

    fn finish(
        mut self,
        mode: &str,
        ns: &Namespace,
        cleaned: usize,
        ending: Ending,
        json: Option<&PathBuf>,
    ) -> anyhow::Result<()> {
        // Tell the controller the run is over (it exits or waits for the next).
        let k = self.t.len();
        let (mut last, _) = state_of(&self.world, k, k as f64 * self.config.params.dt, STATE_END, false);
        self.ep.publish(&mut last)?;
        let summary = Summary {
            mode: if mode == "lockstep" { "lockstep" } else { "realtime" },
            namespace: ns.as_str().to_string(),
            ticks: self.t.len(),
            round_trip_us: Percentiles::of(&self.rtt_us),
            controller_compute_us: Percentiles::of(&self.compute_us),
            overhead_us: Percentiles::of(&self.overhead_us),
            deadline_misses: self.deadline_misses,
            late_slots: self.late_slots,
            fallback_ticks: self.fallback_ticks,
            rejected_commands: self.ep.rejections.total(),
            late_answers: self.ep.late_answers,
            cleaned_nodes_at_start: cleaned,
            faults: self.faults.clone(),
        };
        match ending {
            Ending::Survived => println!("plant: survived {:.2} s", self.scenario.duration),
            Ending::Failed(f) => println!("plant: FAILED at t = {:.3} s: {}", f.time, f.reason.describe()),
            Ending::Interrupted { time } => println!("plant: interrupted at t = {time:.3} s"),
            Ending::ControllerLost { time } => println!("plant: ended at t = {time:.3} s: controller lost"),
        }
        let p = |x: &Percentiles| format!("median {:.1} µs, p99 {:.1} µs, max {:.1} µs", x.median, x.p99, x.max);
        println!(
            "plant: {} ticks ({mode}), {} deadline misses, {} late answers, {} fallback ticks, {} rejected commands, {} faults",
            summary.ticks,
            summary.deadline_misses,
            summary.late_answers,
            summary.fallback_ticks,
            summary.rejected_commands,
            summary.faults.len()
        );
        if summary.mode == "realtime" {
            println!(
                "plant: {} of {} plant steps started a slot late",
                summary.late_slots,
                summary.ticks * self.config.substeps
            );
        }
        println!("plant: round trip {}", p(&summary.round_trip_us));
        println!("plant: controller compute {}", p(&summary.controller_compute_us));
        println!("plant: IPC overhead {}", p(&summary.overhead_us));
        if let Some(path) = json {
            let out = PlantOutput {
                outcome: ending,
                t: std::mem::take(&mut self.t),
                axes: std::mem::take(&mut self.axes),
                summary,
            };
            std::fs::write(path, serde_json::to_string(&out)?)
                .with_context(|| format!("cannot write {}", path.display()))?;
            println!("wrote {}", path.display());
        }
        Ok(())
    }
}
