//! The plant's two loops (DESIGN §5 and §8): lockstep, deterministic, the
//! in-process runner's order of operations exactly; real time, one 1 ms plant
//! step per wall-clock slot.

use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use poise_mpc_core::Measurement;
use poise_sim::{CopPlan, LipmWorld, LossFallback, TickObserver};

use super::plant::{apply, state_of, Ending, LoopOptions, Plant};
use super::LoopError;
use crate::messages::{ControllerCommand, STATE_RUNNING};
use crate::plant::Answer;
use crate::watchdog::Peer;

/// Lost controllers are judged after this much silence, then this often.
pub(super) const LIVENESS_AFTER: Duration = Duration::from_millis(2);
pub(super) const LIVENESS_EVERY: Duration = Duration::from_millis(2);

/// The real-time plant's fallback once its controller is dead: (name, description).
const BALANCE_FALLBACK: (&str, &str) = (
    "plan_then_capture_point",
    "the last plan continued, then the capture-point balance law",
);

/// The COP plan of axis `i` of `cmd`, if it carries one.
fn plan_of(cmd: &ControllerCommand, i: usize) -> Option<CopPlan> {
    let a = cmd.axes.get(i)?;
    let len = (a.plan_len as usize).min(a.plan_cop.len());
    (len > 0).then(|| CopPlan::from_prediction(cmd.tick as usize, &a.plan_cop[..len]))
}

impl Plant<'_> {
    pub(super) fn lockstep(
        &mut self,
        opts: &LoopOptions,
        observer: &mut dyn TickObserver,
    ) -> Result<Ending, LoopError> {
        let dt = self.config.controller.params.dt;
        let n = self.axis_count();
        let start = Instant::now();
        for k in 0..opts.ticks {
            let t = k as f64 * dt;
            if opts.stop.load(Ordering::Relaxed) {
                return Ok(Ending::Interrupted { time: t });
            }
            if opts.pace > 0.0 {
                let due = start + Duration::from_secs_f64(t * opts.pace);
                std::thread::sleep(due.saturating_duration_since(Instant::now()));
            }
            let (mut state, m) = state_of(&self.world, k, t, STATE_RUNNING, !self.faults.is_empty());
            let seq = self.ep.publish(&mut state)?;
            let (answer, sent) = self.await_answer(seq, opts)?;
            let mut applied = [0.0; 2];
            let cmd = match answer {
                Answer::Command(cmd) => {
                    self.record_answer(sent, &cmd);
                    apply(&self.world, &cmd, &mut applied);
                    Some(cmd)
                }
                Answer::Lost(_) if !self.connected => {
                    // Never connected (or not back) within the connect timeout.
                    return Ok(Ending::ControllerLost { time: t });
                }
                Answer::Lost(peer) => {
                    let kind = if peer == Peer::Dead {
                        "controller_dead"
                    } else {
                        "controller_gone"
                    };
                    self.fault(kind, k, t, sent);
                    if opts.end_on_loss {
                        self.observe(observer, k, t, &m, None, &applied);
                        return Ok(Ending::ControllerLost { time: t });
                    }
                    None
                }
                Answer::Late => {
                    self.fault("controller_late", k, t, sent);
                    // A live but slow controller keeps its connection.
                    self.connected = true;
                    self.lost_at = None;
                    None
                }
            };
            self.observe(observer, k, t, &m, cmd.as_ref(), &applied);
            if let Some(f) = cmd.as_ref().and_then(|c| self.judge(t, c)) {
                return Ok(Ending::Failed(f));
            }
            if let Err(f) = self.world.advance(t, &applied[..n]) {
                return Ok(Ending::Failed(f));
            }
        }
        Ok(Ending::Survived)
    }

    pub(super) fn realtime(
        &mut self,
        opts: &LoopOptions,
        observer: &mut dyn TickObserver,
    ) -> Result<Ending, LoopError> {
        // One plant step per 1 ms slot: a world that integrates one Tsim step per advance.
        let substeps = self.config.substeps;
        let h = self.config.controller.params.dt / substeps as f64;
        let mut step_config = self.config;
        step_config.controller.params.dt = h;
        step_config.substeps = 1;
        let mut world = LipmWorld::new(self.scenario, self.pushes, &step_config)?;
        let n = self.axis_count();
        let slot = Duration::from_secs_f64(h);
        let mut applied = [0.0; 2];
        let mut current: Option<ControllerCommand>;
        // Without a controller the plant balances itself (module `poise_sim::lipm_fallback`).
        // Only a loss clears `current` (the first state was answered before the clock).
        let mut fallback = LossFallback::new(&self.config.controller.params, self.config.controller.pd_max);

        // The first state is answered before the clock starts (either process may start first).
        let (mut state, m) = state_of(&world, 0, 0.0, STATE_RUNNING, false);
        let seq = self.ep.publish(&mut state)?;
        match self.await_answer(seq, opts)? {
            (Answer::Command(cmd), sent) => {
                self.record_answer(sent, &cmd);
                apply(&world, &cmd, &mut applied);
                current = Some(cmd);
                self.observe(observer, 0, 0.0, &m, current.as_ref(), &applied);
                if let Some(f) = self.judge(0.0, &cmd) {
                    return Ok(Ending::Failed(f));
                }
            }
            _ => return Ok(Ending::ControllerLost { time: 0.0 }),
        }

        let start = Instant::now();
        let mut pending: Option<(u64, usize, f64, Instant, [Measurement; 2])> = None;
        let mut last_check = Instant::now();
        for step in 0..opts.ticks * substeps {
            let t = step as f64 * h;
            if opts.stop.load(Ordering::Relaxed) {
                return Ok(Ending::Interrupted { time: t });
            }
            if step % substeps == 0 && step > 0 {
                let k = step / substeps;
                if let Some((_, pk, pt, _, pm)) = pending.take() {
                    // Unanswered for a whole period: the last command is held.
                    self.deadline_misses += 1;
                    self.observe(observer, pk, pt, &pm, current.as_ref(), &applied);
                }
                if !self.connected && self.lost_at.is_some_and(|at| at.elapsed() >= opts.connect_timeout) {
                    return Ok(Ending::ControllerLost { time: t });
                }
                let (mut state, m) = state_of(&world, k, t, STATE_RUNNING, !self.faults.is_empty());
                let seq = self.ep.publish(&mut state)?;
                pending = Some((seq, k, t, Instant::now(), m));
            }
            // The slot's idle time waits for the answer, woken by its event.
            let slot_end = start + slot * (step as u32 + 1);
            if Instant::now() > slot_end {
                // This step starts a whole slot late: the plant itself was stalled.
                self.late_slots += 1;
            }
            loop {
                if let Some((seq, pk, pt, sent, pm)) = pending {
                    if let Some(cmd) = self.ep.poll_command(seq, n as u32) {
                        self.record_answer(sent, &cmd);
                        apply(&world, &cmd, &mut applied);
                        current = Some(cmd);
                        self.observe(observer, pk, pt, &pm, current.as_ref(), &applied);
                        pending = None;
                        if let Some(f) = self.judge(pt, &cmd) {
                            return Ok(Ending::Failed(f));
                        }
                    } else if self.connected
                        && (self.ep.controller_died()
                            || sent.elapsed() >= LIVENESS_AFTER && last_check.elapsed() >= LIVENESS_EVERY)
                    {
                        last_check = Instant::now();
                        if self.ep.controller() != Peer::Alive {
                            self.fault_with("controller_dead", pk, pt, sent, BALANCE_FALLBACK);
                            if opts.end_on_loss {
                                return Ok(Ending::ControllerLost { time: pt });
                            }
                            for i in 0..n {
                                fallback.start(i, current.as_ref().and_then(|c| plan_of(c, i)));
                            }
                            current = None;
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
            if current.is_none() {
                self.fallback_rates(&fallback, &world, t, &mut applied);
            }
            if let Err(f) = world.advance(t, &applied[..n]) {
                return Ok(Ending::Failed(f));
            }
            self.ep.beat_if_due()?;
        }
        if let Some((_, pk, pt, _, pm)) = pending {
            // The last state went unanswered before the run's end.
            self.deadline_misses += 1;
            self.observe(observer, pk, pt, &pm, current.as_ref(), &applied);
        }
        Ok(Ending::Survived)
    }
}
