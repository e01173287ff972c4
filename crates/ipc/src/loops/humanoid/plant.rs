//! The plant process of the humanoid pair: the multibody plant of a walk, served
//! by a walking controller in another process (see the module above).
//!
//! Lockstep (default): each control tick the plant publishes the state and waits
//! for its answer, then applies the answer's torques for the tick's plant steps
//! in `run_walk`'s order, so the applied torques are the in-process walk's bit for
//! bit. Real time: one plant step per 0.5 ms wall-clock slot; each answer is
//! applied from the first step after it arrives, even one that answers the
//! previous state after the next was published (the newest torques the plant
//! has); an answer missing at the next control tick is a deadline miss (the last
//! torques are held).

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use poise_humanoid::SafeHold;
use poise_sim::humanoid::{start_walk, FallReason, WalkConfig, WalkRules, WalkStart};
use poise_sim::multibody::MultibodyPlant;
use poise_sim::runner::Percentiles;

use super::{LIVENESS_AFTER, LIVENESS_EVERY};
use crate::loops::{Fault, LoopError, Mode, OnControllerLoss, PlantSettings, PlantSummary};
use crate::messages::{
    HumanoidCommand, HumanoidState, COMMAND_FAILED, COMMAND_WBC_UNSOLVED, MAX_DOF, STATE_END, STATE_FALLBACK_SEEN,
    STATE_HOLD, STATE_RUNNING,
};
use crate::plant::{Answer, HumanoidPlantEndpoint};
use crate::watchdog::Peer;

/// How a humanoid plant run ended.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(tag = "outcome", rename_all = "snake_case")]
pub enum HumanoidEnding {
    Survived,
    /// DESIGN §11's rules (or a controller that answered `COMMAND_FAILED`).
    Fell {
        time: f64,
        reason: FallReason,
    },
    Interrupted {
        time: f64,
    },
    ControllerLost {
        time: f64,
    },
}

/// The safe hold (`poise_humanoid::SafeHold` onto the standing posture) as
/// applied: its first plant step (the state it engaged at and the torques, pure
/// damping there) and its last (the PD target reached and the torques).
#[derive(Debug, Clone, serde::Serialize)]
pub struct HoldSample {
    pub t: f64,
    pub q: Vec<f64>,
    pub v: Vec<f64>,
    pub tau: Vec<f64>,
    pub last_t: f64,
    pub last_target: Vec<f64>,
    pub last_tau: Vec<f64>,
}

/// What [`run_humanoid_plant`] returns: serialised, the `poise plant --robot
/// --json` document.
#[derive(Debug, Clone, serde::Serialize)]
pub struct HumanoidPlantRun {
    #[serde(flatten)]
    pub ending: HumanoidEnding,
    /// Simulated time after the controller took over, s.
    pub duration: f64,
    /// The robot's sizes.
    pub nq: usize,
    pub nv: usize,
    pub na: usize,
    /// The standing posture (the safe hold's reference), nq entries.
    pub posture: Vec<f64>,
    /// Plant time of the last plant step applied on the hold (None: never held), s
    /// after the controller took over.
    pub held_until: Option<f64>,
    pub hold: Option<HoldSample>,
    /// The torques applied at every plant step (`MultibodyPlant::applied_torque`),
    /// `na` entries per step one after the other, when asked for; empty otherwise.
    pub applied_torque: Vec<f64>,
    pub summary: PlantSummary,
}

/// The loop's state: the endpoint, the plant, the rules and the bookkeeping.
struct Run<'a> {
    ep: HumanoidPlantEndpoint,
    config: &'a WalkConfig,
    settings: &'a PlantSettings,
    stop: &'a AtomicBool,
    start: WalkStart,
    rules: WalkRules,
    hold_pd: SafeHold,
    state: HumanoidState,
    tau: Vec<f64>,
    stance: [bool; 2],
    sole_centers: [nalgebra::Vector3<f64>; 2],
    record: bool,
    applied: Vec<f64>,
    holding: Option<Instant>,
    /// While holding: the first state published after the loss. Only an answer to it
    /// or a later one takes the robot back; the lost controller's last answers, still
    /// on their way when it died, are dropped.
    hold_from_seq: u64,
    /// While holding: when the plant last cleaned up after the lost controller.
    last_cleanup: Instant,
    held_until: Option<f64>,
    hold: Option<HoldSample>,
    rtt_us: Vec<f64>,
    compute_us: Vec<f64>,
    overhead_us: Vec<f64>,
    deadline_misses: usize,
    late_slots: usize,
    fallback_ticks: usize,
    faults: Vec<Fault>,
    connected: bool,
    ticks: usize,
}

/// Runs the walk of `config` on the plant side of `ep` until it ends, a failure
/// rule fires, `stop` is set or the controller is lost, then tells the controller
/// the run is over (a state flagged [`STATE_END`]). With `record_torques` every
/// plant step's applied torques are returned.
pub fn run_humanoid_plant(
    ep: HumanoidPlantEndpoint,
    config: &WalkConfig,
    settings: &PlantSettings,
    record_torques: bool,
    stop: &AtomicBool,
) -> Result<HumanoidPlantRun, LoopError> {
    settings.validate()?;
    let realtime_priority = super::super::settings::apply_realtime_priority(settings);
    let start = start_walk(config)?;
    let plant = &start.plant;
    let (nq, nv, na) = (plant.model().nq, plant.model().nv, plant.actuated());
    if nq > MAX_DOF || nv > MAX_DOF {
        return Err(LoopError::RobotTooLarge { nq, nv, max: MAX_DOF });
    }
    let steps = (start.duration / config.plant_dt).round() as usize;
    let state = HumanoidState {
        nq: nq as u32,
        nv: nv as u32,
        na: na as u32,
        steps: config.scenario.steps as u32,
        step_length: config.scenario.step_length,
        ..HumanoidState::default()
    };
    let mut state = state;
    state.standing[..nq].copy_from_slice(plant.q().as_slice());
    let mut rules = WalkRules::new(plant);
    // Room for every landing (two per step, the closing step and slack), so that a
    // touch-down does not allocate in the loop.
    rules.landings.reserve(2 * config.scenario.steps + 8);
    let mut run = Run {
        hold_pd: SafeHold::new(plant.model(), start.posture.clone()),
        rules,
        sole_centers: start.controller.stack().sole_centers(),
        ep,
        config,
        settings,
        stop,
        state,
        tau: vec![0.0; na],
        stance: [true, true],
        record: record_torques,
        applied: Vec::with_capacity(if record_torques { steps * na } else { 0 }),
        holding: None,
        hold_from_seq: 0,
        last_cleanup: Instant::now(),
        held_until: None,
        hold: None,
        rtt_us: Vec::with_capacity(steps),
        compute_us: Vec::with_capacity(steps),
        overhead_us: Vec::with_capacity(steps),
        deadline_misses: 0,
        late_slots: 0,
        fallback_ticks: 0,
        faults: Vec::new(),
        connected: false,
        ticks: 0,
        start,
    };
    let ending = match settings.mode {
        Mode::Lockstep => run.lockstep(steps)?,
        Mode::Realtime => run.realtime(steps)?,
    };
    let mut done = run.finish(ending)?;
    done.summary.realtime_priority = realtime_priority;
    Ok(done)
}

impl Run<'_> {
    fn wbc_every(&self) -> usize {
        (self.config.wbc_dt / self.config.plant_dt).round() as usize
    }

    fn time(&self) -> f64 {
        self.start.plant.time() - self.start.t_start
    }

    /// Fills the state of tick `k` from the plant and publishes it.
    fn publish(&mut self, k: usize, flags: u32) -> Result<u64, LoopError> {
        let plant: &MultibodyPlant = &self.start.plant;
        let s = &mut self.state;
        s.tick = k as u64;
        s.t = plant.time() - self.start.t_start;
        s.flags = flags | if self.faults.is_empty() { 0 } else { STATE_FALLBACK_SEEN };
        s.q[..plant.q().len()].copy_from_slice(plant.q().as_slice());
        s.v[..plant.v().len()].copy_from_slice(plant.v().as_slice());
        for (f, w) in s.foot_wrenches.iter_mut().enumerate() {
            w.copy_from_slice(plant.foot_wrench(f).as_slice());
        }
        Ok(self.ep.publish(&mut self.state)?)
    }

    /// Takes an answer: its torques and stance for the coming plant steps, the
    /// WBC rule, the round-trip timings.
    fn take(&mut self, sent: Instant, cmd: &HumanoidCommand) -> Option<HumanoidEnding> {
        // A late answer (real time: to an older state) is applied but is no round trip.
        if self.connected && cmd.seq == self.ep.seq() {
            let rtt = sent.elapsed().as_secs_f64() * 1e6;
            let compute = cmd.compute_ns as f64 / 1e3;
            self.rtt_us.push(rtt);
            self.compute_us.push(compute);
            self.overhead_us.push(rtt - compute);
            if rtt > self.config.wbc_dt * 1e6 {
                self.deadline_misses += 1;
            }
        }
        // The first answer includes the wait for the controller: not a round trip.
        self.connected = true;
        self.ticks += 1;
        let t = self.state.t;
        if cmd.status == COMMAND_FAILED {
            let message = "the controller could not compute a command".to_string();
            return Some(HumanoidEnding::Fell {
                time: t,
                reason: FallReason::Controller { message },
            });
        }
        let na = self.tau.len();
        self.tau.copy_from_slice(&cmd.tau[..na]);
        self.stance = cmd.stance();
        self.rules
            .after_tick(cmd.flags & COMMAND_WBC_UNSOLVED == 0)
            .map(|reason| HumanoidEnding::Fell { time: t, reason })
    }

    /// The controller is lost at tick `k`: the fault is recorded and the safe
    /// hold starts.
    fn lose(&mut self, kind: &'static str, sent: Instant) {
        let (t, k) = (self.state.t, self.state.tick);
        let fault = Fault::detected(kind, t, k, sent, "pd_hold", "PD hold on the standing posture");
        self.faults.push(fault);
        self.fallback_ticks += 1;
        let cleaned = self.ep.cleanup_dead();
        if cleaned > 0 {
            eprintln!("plant: removed the stale resources of {cleaned} dead node(s)");
        }
        self.connected = false;
        self.holding = Some(Instant::now());
        self.hold_from_seq = self.ep.seq() + 1;
    }

    /// While holding, every 10 ms: the lost controller's stale resources are
    /// removed and its blackboard let go (so that a restarted controller can
    /// create its own), and a new subscriber is connected to the states.
    fn look_for_controller(&mut self) -> Result<(), LoopError> {
        if self.last_cleanup.elapsed() >= Duration::from_millis(10) {
            self.last_cleanup = Instant::now();
            self.ep.cleanup_dead();
            self.ep.update_connections()?;
        }
        Ok(())
    }

    /// A controller answered a state published while holding: the hold ends,
    /// and its commands are applied from now on (its first answer is no round
    /// trip).
    fn rejoin(&mut self) {
        if let (Some(since), Some(f)) = (self.holding.take(), self.faults.last_mut()) {
            let after = since.elapsed().as_secs_f64() * 1e3;
            f.reconnected_after_ms = Some(after);
            eprintln!("plant: a controller took the robot back after {after:.1} ms on the safe hold");
        }
        self.hold_pd.release();
        self.connected = false;
    }

    /// One plant step with the current torques (the hold's, when holding), then
    /// the failure rules.
    fn step(&mut self) -> Option<HumanoidEnding> {
        if self.holding.is_some() {
            let t = self.time();
            let plant = &self.start.plant;
            self.hold_pd.torque(t, plant.q(), plant.v(), &mut self.tau);
            match &mut self.hold {
                None => {
                    // The first hold step (allocates once, on the fault path).
                    self.hold = Some(HoldSample {
                        t,
                        q: plant.q().as_slice().to_vec(),
                        v: plant.v().as_slice().to_vec(),
                        tau: self.tau.clone(),
                        last_t: t,
                        last_target: self.hold_pd.target().as_slice().to_vec(),
                        last_tau: self.tau.clone(),
                    });
                }
                Some(h) => {
                    h.last_t = t;
                    h.last_target.copy_from_slice(self.hold_pd.target().as_slice());
                    h.last_tau.copy_from_slice(&self.tau);
                }
            }
        }
        let t = self.time();
        if let Err(e) = self.start.plant.step(&self.tau) {
            let message = e.to_string();
            return Some(HumanoidEnding::Fell {
                time: t,
                reason: FallReason::Plant { message },
            });
        }
        let t = self.time();
        if self.holding.is_some() {
            self.held_until = Some(t);
        }
        if self.record {
            self.applied
                .extend_from_slice(self.start.plant.applied_torque().as_slice());
        }
        let stack = self.start.controller.stack();
        let t_plan = t - stack.plan_start();
        self.rules
            .after_step(
                &self.start.plant,
                t,
                self.stance,
                &self.sole_centers,
                stack.gait(),
                t_plan,
            )
            .map(|reason| HumanoidEnding::Fell { time: t, reason })
    }

    /// While holding: the end of the wait (`End` at once, `Wait` after the
    /// connect timeout).
    fn hold_over(&self) -> bool {
        self.holding.is_some_and(|since| {
            self.settings.on_loss == OnControllerLoss::End || since.elapsed() >= self.settings.connect_timeout
        })
    }

    /// Waits for the answer to `seq`: through an absent controller (not yet
    /// connected) up to the connect timeout.
    fn await_answer(&mut self, seq: u64) -> Result<(Answer<HumanoidCommand>, Instant), LoopError> {
        let sent = Instant::now();
        let na = self.tau.len() as u32;
        loop {
            let answer = self
                .ep
                .wait_command(seq, na, self.settings.answer_timeout, LIVENESS_AFTER, LIVENESS_EVERY)?;
            match answer {
                Answer::Lost(_) if !self.connected => {
                    if sent.elapsed() >= self.settings.connect_timeout || self.stop.load(Ordering::Relaxed) {
                        return Ok((answer, sent));
                    }
                    self.ep.cleanup_dead();
                    self.ep.update_connections()?;
                    // No controller yet: look again in 10 ms (opening and cleaning cost file I/O).
                    std::thread::sleep(Duration::from_millis(10));
                }
                _ => return Ok((answer, sent)),
            }
        }
    }

    fn lockstep(&mut self, steps: usize) -> Result<HumanoidEnding, LoopError> {
        let every = self.wbc_every();
        let wall = Instant::now();
        for step in 0..steps {
            let t = self.time();
            if self.stop.load(Ordering::Relaxed) {
                return Ok(HumanoidEnding::Interrupted { time: t });
            }
            if step % every == 0 {
                let k = step / every;
                if self.settings.pace > 0.0 {
                    let due = wall + Duration::from_secs_f64(t * self.settings.pace);
                    std::thread::sleep(due.saturating_duration_since(Instant::now()));
                }
                if self.holding.is_some() {
                    self.look_for_controller()?;
                    // A controller that answered a hold state (any of them: the plant
                    // does not wait for it) takes the robot back from this tick; its
                    // answer, to an older state, is not applied.
                    self.ep.set_accept_late(true);
                    let from = self.hold_from_seq;
                    let answered = self
                        .ep
                        .poll_command(self.ep.seq(), self.tau.len() as u32)
                        .is_some_and(|cmd| cmd.seq >= from);
                    self.ep.set_accept_late(false);
                    if answered {
                        self.rejoin();
                    }
                }
                if self.holding.is_some() {
                    if self.hold_over() {
                        return Ok(HumanoidEnding::ControllerLost { time: t });
                    }
                    // Watchers see the robot hold; a controller may answer.
                    self.publish(k, STATE_RUNNING | STATE_HOLD)?;
                } else {
                    let seq = self.publish(k, STATE_RUNNING)?;
                    match self.await_answer(seq)? {
                        (Answer::Command(cmd), sent) => {
                            if let Some(end) = self.take(sent, &cmd) {
                                return Ok(end);
                            }
                        }
                        (Answer::Lost(_), _) if !self.connected => {
                            return Ok(HumanoidEnding::ControllerLost { time: t });
                        }
                        (Answer::Lost(peer), sent) => {
                            let kind = if peer == Peer::Dead {
                                "controller_dead"
                            } else {
                                "controller_gone"
                            };
                            self.lose(kind, sent);
                        }
                        (Answer::Late, sent) => self.lose("controller_late", sent),
                    }
                }
            }
            if let Some(end) = self.step() {
                return Ok(end);
            }
        }
        Ok(match self.holding {
            Some(_) => HumanoidEnding::ControllerLost { time: self.time() },
            None => HumanoidEnding::Survived,
        })
    }

    fn realtime(&mut self, steps: usize) -> Result<HumanoidEnding, LoopError> {
        let every = self.wbc_every();
        let na = self.tau.len() as u32;
        let slot = Duration::from_secs_f64(self.config.plant_dt);
        // The first state is answered before the clock starts (either process may start first).
        let seq = self.publish(0, STATE_RUNNING)?;
        match self.await_answer(seq)? {
            (Answer::Command(cmd), sent) => {
                if let Some(end) = self.take(sent, &cmd) {
                    return Ok(end);
                }
            }
            _ => return Ok(HumanoidEnding::ControllerLost { time: 0.0 }),
        }
        // An answer to the previous state that lands after this one's publication
        // is applied: the newest torques the plant has.
        self.ep.set_accept_late(true);
        let wall = Instant::now();
        let mut pending: Option<(u64, Instant)> = None;
        // Since when no answer has come: the publication of the oldest unanswered
        // state (a state replaced by the next one unanswered does not restart it).
        let mut silent_since: Option<Instant> = None;
        let mut last_check = Instant::now();
        for step in 0..steps {
            let t = self.time();
            if self.stop.load(Ordering::Relaxed) {
                return Ok(HumanoidEnding::Interrupted { time: t });
            }
            if self.hold_over() {
                return Ok(HumanoidEnding::ControllerLost { time: t });
            }
            if step % every == 0 && step > 0 {
                let k = step / every;
                if pending.take().is_some() && self.holding.is_none() {
                    // Unanswered for a whole period: the last torques are held.
                    self.deadline_misses += 1;
                }
                if self.holding.is_some() {
                    // A controller that answers takes the robot back.
                    self.look_for_controller()?;
                    let seq = self.publish(k, STATE_RUNNING | STATE_HOLD)?;
                    pending = Some((seq, Instant::now()));
                    silent_since = None;
                } else {
                    let seq = self.publish(k, STATE_RUNNING)?;
                    let now = Instant::now();
                    pending = Some((seq, now));
                    silent_since.get_or_insert(now);
                }
            }
            // The slot's idle time waits for the answer, woken by its event.
            let slot_end = wall + slot * (step as u32 + 1);
            if Instant::now() > slot_end {
                // This step starts a whole slot late: the plant itself was stalled.
                self.late_slots += 1;
            }
            loop {
                if self.connected && self.holding.is_none() && self.ep.controller_died() {
                    // The lifeline: a death seen at once, answer pending or not.
                    let sent = pending.take().map_or_else(Instant::now, |(_, sent)| sent);
                    self.lose("controller_dead", sent);
                }
                if let Some((seq, sent)) = pending {
                    let (holding, from) = (self.holding.is_some(), self.hold_from_seq);
                    let answer = self.ep.poll_command(seq, na).filter(|cmd| !holding || cmd.seq >= from);
                    if let Some(cmd) = answer {
                        if cmd.seq == seq {
                            pending = None;
                        }
                        silent_since = None;
                        if self.holding.is_some() {
                            self.rejoin();
                        }
                        if let Some(end) = self.take(sent, &cmd) {
                            return Ok(end);
                        }
                    } else if self.holding.is_none()
                        && silent_since.is_some_and(|at| at.elapsed() >= LIVENESS_AFTER)
                        && last_check.elapsed() >= LIVENESS_EVERY
                    {
                        last_check = Instant::now();
                        let peer = self.ep.controller();
                        if peer != Peer::Alive {
                            let kind = if peer == Peer::Dead {
                                "controller_dead"
                            } else {
                                "controller_gone"
                            };
                            self.lose(kind, sent);
                            pending = None;
                        }
                    }
                }
                let now = Instant::now();
                if now >= slot_end {
                    break;
                }
                if pending.is_none() {
                    std::thread::sleep(slot_end - now);
                    break;
                }
                self.ep.wait_event((slot_end - now).min(LIVENESS_EVERY))?;
            }
            if let Some(end) = self.step() {
                return Ok(end);
            }
            self.ep.beat_if_due()?;
        }
        if pending.is_some() {
            // The last state went unanswered before the run's end.
            self.deadline_misses += 1;
        }
        Ok(match self.holding {
            Some(_) => HumanoidEnding::ControllerLost { time: self.time() },
            None => HumanoidEnding::Survived,
        })
    }

    /// Tells the controller the run is over and gathers the result.
    fn finish(mut self, ending: HumanoidEnding) -> Result<HumanoidPlantRun, LoopError> {
        let k = self.state.tick as usize + 1;
        self.publish(k, STATE_END)?;
        let plant = &self.start.plant;
        let summary = PlantSummary {
            mode: self.settings.mode,
            namespace: self.ep.services().namespace.as_str().to_string(),
            ticks: self.ticks,
            round_trip_us: Percentiles::of(&self.rtt_us),
            controller_compute_us: Percentiles::of(&self.compute_us),
            overhead_us: Percentiles::of(&self.overhead_us),
            deadline_misses: self.deadline_misses,
            late_slots: self.late_slots,
            fallback_ticks: self.fallback_ticks,
            rejected_commands: self.ep.rejections.total(),
            late_answers: self.ep.late_answers,
            cleaned_nodes_at_start: self.ep.cleaned_nodes(),
            realtime_priority: None,
            faults: self.faults,
        };
        Ok(HumanoidPlantRun {
            ending,
            duration: plant.time() - self.start.t_start,
            nq: plant.model().nq,
            nv: plant.model().nv,
            na: plant.actuated(),
            posture: self.start.posture.as_slice().to_vec(),
            held_until: self.held_until,
            hold: self.hold,
            applied_torque: self.applied,
            summary,
        })
    }
}
