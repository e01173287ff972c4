//! The controller process: the MPC of DESIGN §5 answering a plant in another
//! process (DESIGN §8).
//!
//! It serves states as they come, in either plant mode: each valid state is
//! measured into the scenario's `LipmController` (the same code as the
//! in-process runner) and answered through the command blackboard. The tick —
//! receive, step, answer — allocates nothing (§9; `tests/ipc_alloc.rs`). When the
//! plant goes quiet for the plant check period the controller judges the plant's
//! node: dead or gone, it says so once, removes the stale resources and idles in
//! blocking waits (after at most `DEFAULT_SPIN` of polling) until a plant comes
//! back or the idle limit passes. A state flagged as the end of the run ends the
//! loop (unless serving).

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use poise_humanoid::LipmController;
use poise_sim::runner::Percentiles;
use poise_sim::{RunConfig, Scenario};

use super::{tick, ControllerSettings, LoopError};
use crate::controller::{ControllerEndpoint, Incoming};
use crate::messages::{CommandMessage, StateMessage};
use crate::messages::{COMMAND_FAILED, STATE_END};
use crate::watchdog::{monotonic_ns, Peer, Rejections};

/// Counts and timings over the controller's life.
#[derive(Debug, Clone)]
pub struct ControllerRun {
    /// States answered.
    pub ticks: usize,
    /// Answers flagged `COMMAND_FAILED`.
    pub failed: usize,
    /// Receive to answer, µs (the first tick of each run left out).
    pub compute_us: Percentiles,
    /// Publication to answer (the state's age plus the compute time), µs.
    pub response_us: Percentiles,
    /// Ticks answered later than T after the state's publication.
    pub deadline_misses: usize,
    pub plant_losses: usize,
    /// States the endpoint rejected, by reason.
    pub rejections: Rejections,
    /// A state flagged as the end of a run was seen.
    pub ended: bool,
}

/// Answers the states arriving at `ep` with `scenario`'s `LipmController` under
/// `config` until a run ends (see [`ControllerSettings::serve`]), `stop` is set or
/// no plant has been seen for [`ControllerSettings::max_idle`]. A new run id
/// rebuilds the controller (allocates, once per run); each tick in between is
/// [`tick`], allocation-free.
pub fn run_controller(
    mut ep: ControllerEndpoint,
    scenario: &Scenario,
    config: &RunConfig,
    settings: &ControllerSettings,
    stop: &AtomicBool,
) -> Result<ControllerRun, LoopError> {
    settings.validate()?;
    let mut controller = LipmController::new(&scenario.axes, scenario.duration, &config.controller)?;
    let mut book = ServeBook::new(controller.ticks() + 16);
    let mut run_id = 0;
    while !stop.load(Ordering::Relaxed) {
        match ep.wait_state(settings.plant_check)? {
            Incoming::State(state) => {
                let received = Instant::now();
                book.state_seen(received);
                if state.flags & STATE_END != 0 {
                    if book.run_ended(settings.serve) {
                        break;
                    }
                    continue;
                }
                if state.run_id != run_id {
                    if run_id != 0 {
                        // A new plant run: start from fresh MPCs (allocates; once per run).
                        controller = LipmController::new(&scenario.axes, scenario.duration, &config.controller)?;
                    }
                    run_id = state.run_id;
                    book.new_run();
                }
                let cmd = tick(&mut controller, &state, received);
                ep.answer(&cmd)?;
                let period_us = config.controller.params.dt * 1e6;
                book.answered(cmd.status == COMMAND_FAILED, state.sent_ns, cmd.compute_ns, period_us);
            }
            Incoming::Quiet => {
                if book.quiet(&ep, settings.max_idle) {
                    break;
                }
            }
        }
    }
    Ok(book.finish(ep.rejections))
}

/// What both controller loops keep over their life: the answers and their timings,
/// the plant's comings and goings, and whether a run ended. Allocates only in
/// [`ServeBook::new`].
pub(super) struct ServeBook {
    ticks: usize,
    failed: usize,
    compute_us: Vec<f64>,
    response_us: Vec<f64>,
    deadline_misses: usize,
    plant_losses: usize,
    /// The next answer is a run's first (it may have waited for the controller to be
    /// built or started): not timed.
    first_of_run: bool,
    quiet_since: Instant,
    idle: bool,
    seen_plant: bool,
    ended: bool,
}

impl ServeBook {
    /// Room for `capacity` timed answers.
    pub(super) fn new(capacity: usize) -> Self {
        Self {
            ticks: 0,
            failed: 0,
            compute_us: Vec::with_capacity(capacity),
            response_us: Vec::with_capacity(capacity),
            deadline_misses: 0,
            plant_losses: 0,
            first_of_run: true,
            quiet_since: Instant::now(),
            idle: false,
            seen_plant: false,
            ended: false,
        }
    }

    /// A state arrived at `at`: the plant is there (said once after a loss).
    pub(super) fn state_seen(&mut self, at: Instant) {
        self.quiet_since = at;
        self.seen_plant = true;
        if self.idle && self.plant_losses > 0 {
            eprintln!("controller: a plant is back");
        }
        self.idle = false;
    }

    /// A state flagged as the end of a run: whether the loop stops (it serves the
    /// next run when `serve`).
    pub(super) fn run_ended(&mut self, serve: bool) -> bool {
        self.ended = true;
        if serve {
            eprintln!("controller: run over, serving the next");
        }
        !serve
    }

    /// A new run begins; its first answer is not timed.
    pub(super) fn new_run(&mut self) {
        self.first_of_run = true;
    }

    /// An answer to a state published at `sent_ns` (monotonic), computed in
    /// `compute_ns`; later than `period_us` after the publication is a deadline miss.
    pub(super) fn answered(&mut self, failed: bool, sent_ns: u64, compute_ns: u64, period_us: f64) {
        self.ticks += 1;
        self.failed += usize::from(failed);
        let response = monotonic_ns().saturating_sub(sent_ns) as f64 / 1e3;
        let first = std::mem::replace(&mut self.first_of_run, false);
        self.deadline_misses += usize::from(!first && response > period_us);
        if !first && self.compute_us.len() < self.compute_us.capacity() {
            self.compute_us.push(compute_ns as f64 / 1e3);
            self.response_us.push(response);
        }
    }

    /// No state for a plant-check period: judges the plant's node (dead or gone:
    /// said once, its stale resources removed, the controller idles). Returns
    /// whether the idle limit has passed.
    pub(super) fn quiet<S: StateMessage, C: CommandMessage>(
        &mut self,
        ep: &ControllerEndpoint<S, C>,
        max_idle: Option<Duration>,
    ) -> bool {
        let lost = ep.plant();
        if lost == Peer::Alive {
            self.quiet_since = Instant::now();
            return false;
        }
        if !self.idle && self.seen_plant {
            let what = if lost == Peer::Dead { "dead" } else { "gone" };
            eprintln!("controller: plant {what}; idling until one comes back");
            let cleaned = ep.cleanup_dead();
            if cleaned > 0 {
                eprintln!("controller: removed the stale resources of {cleaned} dead node(s)");
            }
            self.plant_losses += 1;
        }
        self.idle = true;
        match max_idle {
            Some(limit) if self.quiet_since.elapsed() >= limit => {
                eprintln!("controller: no plant for {:.1} s, exiting", limit.as_secs_f64());
                true
            }
            _ => false,
        }
    }

    /// The counts and percentiles, with the endpoint's rejections.
    pub(super) fn finish(self, rejections: Rejections) -> ControllerRun {
        ControllerRun {
            ticks: self.ticks,
            failed: self.failed,
            compute_us: Percentiles::of(&self.compute_us),
            response_us: Percentiles::of(&self.response_us),
            deadline_misses: self.deadline_misses,
            plant_losses: self.plant_losses,
            rejections,
            ended: self.ended,
        }
    }
}
