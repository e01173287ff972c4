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
use std::time::Instant;

use poise_humanoid::LipmController;
use poise_sim::runner::Percentiles;
use poise_sim::{RunConfig, Scenario};

use super::{tick, ControllerSettings, LoopError};
use crate::controller::{ControllerEndpoint, Incoming};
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
    let mut ticks = 0;
    let mut failed = 0;
    let mut compute_us = Vec::with_capacity(controller.ticks() + 16);
    let mut response_us = Vec::with_capacity(controller.ticks() + 16);
    let mut deadline_misses = 0;
    let mut plant_losses = 0;
    let mut run_id = 0;
    let mut first_of_run = true;
    let mut quiet_since = Instant::now();
    let mut idle = false;
    let mut seen_plant = false;
    let mut ended = false;
    while !stop.load(Ordering::Relaxed) {
        match ep.wait_state(settings.plant_check)? {
            Incoming::State(state) => {
                let received = Instant::now();
                quiet_since = received;
                seen_plant = true;
                if idle && plant_losses > 0 {
                    eprintln!("controller: a plant is back");
                }
                idle = false;
                if state.flags & STATE_END != 0 {
                    ended = true;
                    if settings.serve {
                        eprintln!("controller: run over, serving the next");
                        continue;
                    }
                    break;
                }
                if state.run_id != run_id {
                    if run_id != 0 {
                        // A new plant run: start from fresh MPCs (allocates; once per run).
                        controller = LipmController::new(&scenario.axes, scenario.duration, &config.controller)?;
                    }
                    run_id = state.run_id;
                    first_of_run = true;
                }
                let cmd = tick(&mut controller, &state, received);
                ep.answer(&cmd)?;
                ticks += 1;
                failed += usize::from(cmd.status == COMMAND_FAILED);
                let response = monotonic_ns().saturating_sub(state.sent_ns) as f64 / 1e3;
                // The first state of a run may have waited for this controller to start.
                let first = std::mem::replace(&mut first_of_run, false);
                deadline_misses += usize::from(!first && response > config.controller.params.dt * 1e6);
                if !first && compute_us.len() < compute_us.capacity() {
                    compute_us.push(cmd.compute_ns as f64 / 1e3);
                    response_us.push(response);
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
                        plant_losses += 1;
                    }
                    idle = true;
                    if let Some(max_idle) = settings.max_idle {
                        if quiet_since.elapsed() >= max_idle {
                            eprintln!("controller: no plant for {:.1} s, exiting", max_idle.as_secs_f64());
                            break;
                        }
                    }
                }
            },
        }
    }
    Ok(ControllerRun {
        ticks,
        failed,
        compute_us: Percentiles::of(&compute_us),
        response_us: Percentiles::of(&response_us),
        deadline_misses,
        plant_losses,
        rejections: ep.rejections,
        ended,
    })
}
