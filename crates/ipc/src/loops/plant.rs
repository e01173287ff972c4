//! The plant process: the LIPM world of DESIGN §5 served by a controller in
//! another process (DESIGN §8).
//!
//! Lockstep (default): each control tick the plant publishes state k and waits
//! for the command that answers it, then integrates the ten 1 ms steps exactly
//! as the in-process runner does (the same `LipmWorld`), so the traces are the
//! runner's bit for bit. Real time: the plant steps at 1 kHz on the wall clock,
//! publishes every tenth step and applies each answer from the first step after
//! it arrives; an answer missing at the next control tick is a deadline miss and
//! the last command is held.
//!
//! Faults (DESIGN §8): a controller that dies (its lifeline reads dead, at
//! once; or its iceoryx2 node, checked after 2 ms of silence, then every 2 ms)
//! is detected within one control period. The fault is printed and recorded, the dead
//! controller's stale resources are removed, and the plant then waits for a controller
//! to reconnect ([`OnControllerLoss::Wait`]) or ends the run ([`OnControllerLoss::End`]).
//! While it waits, in lockstep, sim time is frozen and the fault's tick holds the COP
//! still (its COP-rate command replaced by zero: `cop_rate_zero`); in real time the
//! robot cannot wait, so the plant balances it itself (`plan_then_capture_point`,
//! [`poise_sim::LossFallback`]): the COP the controller last predicted is followed for
//! up to 0.2 s, then the capture-point balance law tracks the scenario's reference,
//! 1 ms step by 1 ms step, until a controller answers again (tested: 10 s alone
//! mid-walk, then a restarted controller takes over). A live controller whose answer
//! is later than the answer timeout gets `cop_rate_zero` for that tick (lockstep) or
//! has its last command held (real time).

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant, SystemTime};

use poise_mpc_core::{CommandSource, Measurement, QpStatus, Timeline};
use poise_sim::runner::{AxisTick, AxisTrace, Percentiles};
use poise_sim::{
    ConstraintMode, Disturbance, FailReason, Failure, LipmWorld, LossFallback, RunConfig, Scenario, TickObserver,
};

use super::plant_modes::{LIVENESS_AFTER, LIVENESS_EVERY};
use super::{LoopError, Mode, OnControllerLoss, PlantSettings};
use crate::messages::{
    qp_status_from_code, source_from_code, AxisState, ControllerCommand, PlantState, COMMAND_FAILED, STATE_END,
    STATE_FALLBACK_SEEN,
};
use crate::plant::{Answer, PlantEndpoint};

/// One fault the plant saw and what it did about it.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Fault {
    /// `controller_dead`, `controller_gone` or `controller_late`.
    pub kind: &'static str,
    /// Sim time of the tick the fallback was applied to, s.
    pub t: f64,
    pub tick: u64,
    /// From publishing the unanswered state to the detection, ms.
    pub waited_ms: f64,
    /// Wall clock of the detection, ns since the Unix epoch (for tests).
    pub detected_unix_ns: u128,
    /// What replaced the command: `cop_rate_zero` (the LIPM pair in lockstep),
    /// `plan_then_capture_point` (the LIPM pair in real time), `pd_hold` (the
    /// humanoid pair).
    pub fallback: &'static str,
    /// Wall time until a controller answered again, ms (None: never).
    pub reconnected_after_ms: Option<f64>,
}

impl Fault {
    /// A fault detected now at sim time `t`, tick `tick`, for the state published at
    /// `sent`; `fallback` is what replaced the command, `what` says it in the log line.
    pub(super) fn detected(
        kind: &'static str,
        t: f64,
        tick: u64,
        sent: Instant,
        fallback: &'static str,
        what: &str,
    ) -> Fault {
        let waited_ms = sent.elapsed().as_secs_f64() * 1e3;
        eprintln!("plant: FAULT {kind} at t = {t:.4} s (tick {tick}) after {waited_ms:.2} ms; fallback: {what}");
        Fault {
            kind,
            t,
            tick,
            waited_ms,
            detected_unix_ns: unix_ns(),
            fallback,
            reconnected_after_ms: None,
        }
    }
}

/// The plant's counts and timings over one run.
#[derive(Debug, Clone, serde::Serialize)]
pub struct PlantSummary {
    pub mode: Mode,
    pub namespace: String,
    pub ticks: usize,
    /// Plant: from publishing a state to reading its answer, µs.
    pub round_trip_us: Percentiles,
    /// The controller's own time per tick (receive to answer), µs.
    pub controller_compute_us: Percentiles,
    /// Round trip minus the controller's compute time: what the IPC adds, µs.
    pub overhead_us: Percentiles,
    /// Lockstep: answers slower than T; real time: answers missing at the next tick.
    pub deadline_misses: usize,
    /// Real time: 1 ms plant steps that started more than a slot late (the plant
    /// itself stalled, then caught up on the wall clock).
    pub late_slots: usize,
    pub fallback_ticks: usize,
    pub rejected_commands: u64,
    /// Real time: well-formed answers that came after the next state (not applied).
    pub late_answers: u64,
    pub cleaned_nodes_at_start: usize,
    /// The `SCHED_FIFO` priority the loop ran at (None: the default policy).
    pub realtime_priority: Option<i32>,
    pub faults: Vec<Fault>,
}

/// How a plant run ended.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "outcome", rename_all = "snake_case")]
pub enum Ending {
    Survived,
    Failed(Failure),
    Interrupted { time: f64 },
    ControllerLost { time: f64 },
}

/// What [`run_plant`] returns: serialised, the `poise plant --json` document
/// (the ending's fields, then the traces named as `poise run --json` names them).
#[derive(Debug, Clone, serde::Serialize)]
pub struct PlantRun {
    #[serde(flatten)]
    pub ending: Ending,
    /// Tick times t_k of the recorded ticks.
    pub t: Vec<f64>,
    pub axes: Vec<AxisTrace>,
    pub summary: PlantSummary,
}

/// Runs `scenario` with one push per axis on the plant side of `ep` until the
/// run ends, `stop` is set or the controller is lost for good, then tells the
/// controller the run is over (a state flagged [`STATE_END`]). Every recorded
/// tick is shown to `observer`. An error (IPC, or a scenario the world rejects)
/// ends the loop without the end-of-run state.
pub fn run_plant(
    ep: PlantEndpoint,
    scenario: &Scenario,
    pushes: &[Disturbance],
    config: &RunConfig,
    settings: &PlantSettings,
    observer: &mut dyn TickObserver,
    stop: &AtomicBool,
) -> Result<PlantRun, LoopError> {
    settings.validate()?;
    let realtime_priority = super::settings::apply_realtime_priority(settings);
    let ticks = (scenario.duration / config.controller.params.dt).round() as usize;
    let omega = config.controller.params.omega();
    let axis_count = scenario.axes.len();
    let world = LipmWorld::new(scenario, pushes, config)?;
    let cleaned = ep.cleaned_nodes();
    let mut plant = Plant {
        ep,
        world,
        scenario,
        pushes,
        config: *config,
        timelines: scenario
            .axes
            .iter()
            .map(|p| {
                p.sample(
                    config.controller.params.dt,
                    ticks + config.controller.params.n + 1,
                    omega,
                )
            })
            .collect(),
        axes: (0..axis_count).map(|_| AxisTrace::with_capacity(ticks)).collect(),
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
        end_on_loss: settings.on_loss == OnControllerLoss::End,
        connect_timeout: settings.connect_timeout,
        answer_timeout: settings.answer_timeout,
        pace: settings.pace,
        stop,
    };
    let ending = match settings.mode {
        Mode::Lockstep => plant.lockstep(&opts, observer)?,
        Mode::Realtime => plant.realtime(&opts, observer)?,
    };
    let mut run = plant.finish(settings.mode, cleaned, ending)?;
    run.summary.realtime_priority = realtime_priority;
    Ok(run)
}

/// The loop's bounds, from [`PlantSettings`].
pub(super) struct LoopOptions<'a> {
    pub ticks: usize,
    pub end_on_loss: bool,
    pub connect_timeout: Duration,
    pub answer_timeout: Duration,
    pub pace: f64,
    pub stop: &'a AtomicBool,
}

/// The loop's state shared by both modes.
pub(super) struct Plant<'a> {
    pub ep: PlantEndpoint,
    pub world: LipmWorld,
    pub scenario: &'a Scenario,
    pub pushes: &'a [Disturbance],
    pub config: RunConfig,
    timelines: Vec<Timeline>,
    axes: Vec<AxisTrace>,
    t: Vec<f64>,
    rtt_us: Vec<f64>,
    compute_us: Vec<f64>,
    overhead_us: Vec<f64>,
    pub deadline_misses: usize,
    pub late_slots: usize,
    fallback_ticks: usize,
    pub faults: Vec<Fault>,
    /// A controller has answered since the start or the last loss.
    pub connected: bool,
    pub lost_at: Option<Instant>,
}

/// The state at tick k, and what the controller is to measure (DESIGN §5).
pub(super) fn state_of(
    world: &LipmWorld,
    k: usize,
    t: f64,
    flags: u32,
    fallback_seen: bool,
) -> (PlantState, [Measurement; 2]) {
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
pub(super) fn apply(world: &LipmWorld, cmd: &ControllerCommand, applied: &mut [f64; 2]) {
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
    pub(super) fn axis_count(&self) -> usize {
        self.world.axis_count()
    }

    pub(super) fn record_answer(&mut self, sent: Instant, cmd: &ControllerCommand) {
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
        if rtt > self.config.controller.params.dt * 1e6 {
            self.deadline_misses += 1;
        }
    }

    /// A fault whose fallback holds the COP still (`cop_rate_zero`).
    pub(super) fn fault(&mut self, kind: &'static str, k: usize, t: f64, sent: Instant) {
        self.fault_with(kind, k, t, sent, ("cop_rate_zero", "COP rate held at zero"));
    }

    /// A fault with its fallback's (name, description).
    pub(super) fn fault_with(
        &mut self,
        kind: &'static str,
        k: usize,
        t: f64,
        sent: Instant,
        fallback: (&'static str, &str),
    ) {
        let fault = Fault::detected(kind, t, k as u64, sent, fallback.0, fallback.1);
        self.faults.push(fault);
        self.fallback_ticks += 1;
        let cleaned = self.ep.cleanup_dead();
        if cleaned > 0 {
            eprintln!("plant: removed the stale resources of {cleaned} dead node(s)");
        }
        self.connected = false;
        self.lost_at = Some(Instant::now());
    }

    /// The fallback's COP rates at time t of the real-time loop's `world`, saturated.
    pub(super) fn fallback_rates(&self, fallback: &LossFallback, world: &LipmWorld, t: f64, applied: &mut [f64; 2]) {
        for (i, a) in applied.iter_mut().enumerate().take(world.axis_count()) {
            let (rate, _) = fallback.cop_rate(i, t, &world.measure(i, t), &self.timelines[i]);
            *a = world.saturate(i, rate);
        }
    }

    /// Records tick k (with the command's view or the fallback's) and lets the observer see it.
    pub(super) fn observe(
        &mut self,
        observer: &mut dyn TickObserver,
        k: usize,
        t: f64,
        m: &[Measurement; 2],
        cmd: Option<&ControllerCommand>,
        applied: &[f64; 2],
    ) {
        let n = self.axis_count();
        let omega = self.config.controller.params.omega();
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
            trace.push(v);
        }
    }

    /// The runner's rule: a QP not solved under the hard protocol ends the run.
    pub(super) fn judge(&self, t: f64, cmd: &ControllerCommand) -> Option<Failure> {
        if cmd.status == COMMAND_FAILED {
            return Some(Failure {
                time: t,
                reason: FailReason::Controller { axis: 0 },
            });
        }
        for (i, a) in cmd.axes().iter().enumerate() {
            let status = qp_status_from_code(a.qp_status);
            if !status.is_optimal() && self.config.controller.constraints == ConstraintMode::Hard {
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
    pub(super) fn await_answer(&mut self, seq: u64, opts: &LoopOptions) -> Result<(Answer, Instant), LoopError> {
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

    /// Tells the controller the run is over (it exits or waits for the next) and
    /// gathers the result.
    fn finish(mut self, mode: Mode, cleaned: usize, ending: Ending) -> Result<PlantRun, LoopError> {
        let k = self.t.len();
        let (mut last, _) = state_of(
            &self.world,
            k,
            k as f64 * self.config.controller.params.dt,
            STATE_END,
            false,
        );
        self.ep.publish(&mut last)?;
        let summary = PlantSummary {
            mode,
            namespace: self.ep.services().namespace.as_str().to_string(),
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
            realtime_priority: None,
            faults: self.faults,
        };
        Ok(PlantRun {
            ending,
            t: self.t,
            axes: self.axes,
            summary,
        })
    }
}
