//! [`TwoAxisMpc`]: the x and y axes of a biped stepped in parallel, x on the caller's
//! thread and y on a worker thread of its own.
//!
//! The two axes of the LIPM are independent (DESIGN §2), so a robot runs two [`Mpc`]s,
//! and a tick costs the sum of both. Right after a push both axes run their solver at
//! once; that tick decides the p99 (DESIGN §9), and on two cores it need not cost more
//! than the slower axis. `TwoAxisMpc` is that: the same two `Mpc`s, the same commands
//! bit for bit (a test checks it), and half the wall time on the hard ticks.
//!
//! # Real time
//!
//! The worker thread is spawned in [`TwoAxisMpc::new`]; after that a tick allocates
//! nothing and takes no lock, on either thread (a counting-allocator test covers both).
//! The hand-off is one atomic state word:
//!
//! * the caller copies y's measurement and preview into buffers the worker owns
//!   (3 N values), publishes the job (release store) and unparks the worker;
//! * it steps x meanwhile, then waits for the word to return to idle (acquire load),
//!   spinning, and yielding once the wait exceeds [`TwoAxisSettings::caller_spin`];
//! * between jobs the worker spins for [`TwoAxisSettings::worker_spin`] (the next tick
//!   then starts at once) and then parks, so an idle controller costs no core. Waking a
//!   parked worker is a futex wake: tens of microseconds on a VM, paid only by y.
//!
//! # Failure
//!
//! Per-axis input errors are each axis's own [`StepError`]; neither stops the other
//! axis. Should the worker panic (no code path of `Mpc::step` does; this is the defined
//! fallback), y reports [`AxisError::WorkerLost`] from then on and x keeps working.

use std::cell::UnsafeCell;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicU8, Ordering};
use std::sync::Arc;
use std::thread::{self, JoinHandle};
use std::time::{Duration, Instant};

use crate::control::mpc::{Command, Measurement, Mpc, MpcConfig, MpcSetupError, Preview, StepError};

poise_settings::settings! {
    /// How the two threads wait for each other. `worker_spin` is handed to the worker
    /// thread when it is spawned, so it is fixed at setup.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    pub struct TwoAxisSettings => TwoAxisSetupError {
        /// How long the idle worker spins for the next job before it parks (default 1 ms).
        /// A tick that starts within it finds the worker awake; a longer spin buys a
        /// faster start at 100 Hz for a busier core.
        [setup] pub worker_spin: Duration = Duration::from_millis(1),
        /// How long the caller, done with x, spins for y before it yields its core between
        /// checks (default 5 ms: y takes at most about as long as x).
        pub caller_spin: Duration = Duration::from_millis(5),
    }
}

impl TwoAxisSettings {
    /// Every pair of spins is valid: a zero spin parks or yields at once.
    pub fn validate(&self) -> Result<(), TwoAxisSetupError> {
        Ok(())
    }
}

/// Error building a [`TwoAxisMpc`].
#[derive(Debug, thiserror::Error)]
pub enum TwoAxisSetupError {
    #[error("x axis: {0}")]
    X(MpcSetupError),
    #[error("y axis: {0}")]
    Y(MpcSetupError),
    #[error("could not spawn the y axis's worker thread: {0}")]
    Spawn(std::io::Error),
    /// A settings update changed `worker_spin`, fixed when the worker was spawned.
    #[error(transparent)]
    SetupFieldChanged(#[from] poise_settings::SetupFieldChanged),
}

/// Why an axis of a [`TwoAxisMpc`] tick has no command.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum AxisError {
    /// The axis's own input error; its controller is unchanged (as for [`Mpc::step`]).
    #[error(transparent)]
    Step(#[from] StepError),
    /// The y axis's worker thread panicked; y cannot be stepped any more.
    #[error("the y axis's worker thread is gone (it panicked); only x can be stepped")]
    WorkerLost,
}

/// The commands of one [`TwoAxisMpc::step`], one per axis.
#[derive(Debug, Clone, Copy)]
pub struct TwoAxisCommands<'a> {
    pub x: Result<Command<'a>, AxisError>,
    pub y: Result<Command<'a>, AxisError>,
}

/// The x and y controllers of a biped, y stepped on a worker thread (module docs).
pub struct TwoAxisMpc {
    x: Mpc,
    shared: Arc<Shared>,
    worker: Option<JoinHandle<()>>,
    settings: TwoAxisSettings,
}

/// The slot belongs to the caller while `state` is IDLE or LOST, to the worker while it
/// is JOB; STOP asks the worker to leave. STARTING: the worker thread has not yet run
/// (its start-up allocates, so `new` waits for it to pass).
const IDLE: u8 = 0;
const JOB: u8 = 1;
const LOST: u8 = 2;
const STOP: u8 = 3;
const STARTING: u8 = 4;

struct Shared {
    state: AtomicU8,
    slot: UnsafeCell<Slot>,
}

// SAFETY: `slot` is only accessed by the side that owns it under the protocol of
// `state` (see the constants); ownership passes with a release store that the other
// side reads with an acquire load, so every access to the slot happens-before the
// next owner's. `Slot` is `Send` (an `Mpc` is), which is what moving it between
// threads requires.
unsafe impl Sync for Shared {}

/// The y axis's controller and the inputs and result of its current job.
struct Slot {
    mpc: Mpc,
    measurement: Measurement,
    reference: Vec<f64>,
    pmin: Vec<f64>,
    pmax: Vec<f64>,
    result: Result<(), StepError>,
    /// Reset y's controller (instead of stepping it).
    reset: bool,
    #[cfg(test)]
    panic_next: bool,
}

impl Slot {
    fn run(&mut self) {
        #[cfg(test)]
        if self.panic_next {
            panic!("injected by a test");
        }
        if self.reset {
            self.mpc.reset();
            self.result = Ok(());
            return;
        }
        let preview = Preview {
            reference: &self.reference,
            pmin: &self.pmin,
            pmax: &self.pmax,
        };
        self.result = self.mpc.step(&self.measurement, &preview).map(|_| ());
    }
}

impl TwoAxisMpc {
    /// Builds both controllers (they may differ, e.g. in their bounds' preview or
    /// weights, but share nothing) and spawns y's worker thread.
    pub fn new(x: MpcConfig, y: MpcConfig, settings: TwoAxisSettings) -> Result<Self, TwoAxisSetupError> {
        let x = Mpc::new(x).map_err(TwoAxisSetupError::X)?;
        let y = Mpc::new(y).map_err(TwoAxisSetupError::Y)?;
        let n = y.horizon();
        let shared = Arc::new(Shared {
            state: AtomicU8::new(STARTING),
            slot: UnsafeCell::new(Slot {
                mpc: y,
                measurement: Measurement::default(),
                reference: vec![0.0; n],
                pmin: vec![0.0; n],
                pmax: vec![0.0; n],
                result: Ok(()),
                reset: false,
                #[cfg(test)]
                panic_next: false,
            }),
        });
        let worker = {
            let shared = Arc::clone(&shared);
            let spin = settings.worker_spin;
            thread::Builder::new()
                .name("poise-mpc-y".into())
                .spawn(move || work(&shared, spin))
                .map_err(TwoAxisSetupError::Spawn)?
        };
        while shared.state.load(Ordering::Acquire) == STARTING {
            thread::yield_now();
        }
        Ok(Self {
            x,
            shared,
            worker: Some(worker),
            settings,
        })
    }

    /// Both axes with the same config (the usual biped).
    pub fn symmetric(config: MpcConfig, settings: TwoAxisSettings) -> Result<Self, TwoAxisSetupError> {
        Self::new(config, config, settings)
    }

    /// One tick of both axes: y on the worker while x runs here. Each axis's command
    /// is the one its `Mpc::step` gives. Allocation-free.
    pub fn step(
        &mut self,
        mx: &Measurement,
        px: &Preview<'_>,
        my: &Measurement,
        py: &Preview<'_>,
    ) -> TwoAxisCommands<'_> {
        let y_sent = self.send(|slot| {
            let n = slot.reference.len();
            for (name, buf) in [("reference", py.reference), ("pmin", py.pmin), ("pmax", py.pmax)] {
                if buf.len() != n {
                    return Err(StepError::PreviewLength {
                        name,
                        expected: n,
                        got: buf.len(),
                    });
                }
            }
            slot.measurement = *my;
            slot.reference.copy_from_slice(py.reference);
            slot.pmin.copy_from_slice(py.pmin);
            slot.pmax.copy_from_slice(py.pmax);
            slot.reset = false;
            Ok(())
        });
        let x_result = self.x.step(mx, px).map(|_| ());
        let y_result = match y_sent {
            Ok(true) => self.wait(),
            Ok(false) => Err(AxisError::WorkerLost),
            Err(e) => Err(AxisError::Step(e)),
        };
        TwoAxisCommands {
            x: x_result.map(|()| self.x.ready_command()).map_err(AxisError::Step),
            y: y_result.and_then(|()| self.y().map(Mpc::ready_command).ok_or(AxisError::WorkerLost)),
        }
    }

    /// Resets both controllers ([`Mpc::reset`]).
    pub fn reset(&mut self) {
        self.x.reset();
        if let Ok(true) = self.send(|slot| {
            slot.reset = true;
            Ok::<(), StepError>(())
        }) {
            let _ = self.wait();
        }
    }

    /// The x axis's controller.
    pub fn x(&self) -> &Mpc {
        &self.x
    }

    /// The y axis's controller (None once its worker is lost).
    pub fn y(&self) -> Option<&Mpc> {
        match self.shared.state.load(Ordering::Acquire) {
            // SAFETY: IDLE, and `&self` excludes a `step` in progress: the slot is ours.
            IDLE => Some(unsafe { &(*self.shared.slot.get()).mpc }),
            _ => None,
        }
    }

    /// Fills the slot with `fill` and hands it to the worker. Ok(false): the worker is
    /// lost; Err: `fill` refused (the slot stays ours).
    fn send<E>(&mut self, fill: impl FnOnce(&mut Slot) -> Result<(), E>) -> Result<bool, E> {
        if self.shared.state.load(Ordering::Acquire) != IDLE {
            return Ok(false);
        }
        // SAFETY: IDLE: the worker does not touch the slot until the JOB store below,
        // and `&mut self` excludes every other access from this side.
        fill(unsafe { &mut *self.shared.slot.get() })?;
        self.shared.state.store(JOB, Ordering::Release);
        if let Some(worker) = &self.worker {
            worker.thread().unpark();
        }
        Ok(true)
    }

    /// Waits for the job sent to finish; its result.
    fn wait(&self) -> Result<(), AxisError> {
        let started = Instant::now();
        loop {
            match self.shared.state.load(Ordering::Acquire) {
                // SAFETY: IDLE again: the worker handed the slot back.
                IDLE => return unsafe { (*self.shared.slot.get()).result }.map_err(AxisError::Step),
                LOST => return Err(AxisError::WorkerLost),
                _ if started.elapsed() < self.settings.caller_spin => std::hint::spin_loop(),
                _ => thread::yield_now(),
            }
        }
    }

    #[cfg(test)]
    fn inject_worker_panic(&mut self) {
        // SAFETY: as in `send`; only called between ticks.
        assert_eq!(self.shared.state.load(Ordering::Acquire), IDLE);
        unsafe { (*self.shared.slot.get()).panic_next = true };
    }
}

impl Drop for TwoAxisMpc {
    fn drop(&mut self) {
        // Mid-job only if x's step unwound out of `step`: let the job finish first, or
        // the worker's IDLE store would overwrite STOP.
        while self.shared.state.load(Ordering::Acquire) == JOB {
            thread::yield_now();
        }
        self.shared.state.store(STOP, Ordering::Release);
        if let Some(worker) = self.worker.take() {
            worker.thread().unpark();
            let _ = worker.join();
        }
    }
}

/// The worker thread: waits for a job (spinning for `spin`, then parked), runs it and
/// hands the slot back; leaves on STOP or after a panic (then LOST).
fn work(shared: &Shared, spin: Duration) {
    shared.state.store(IDLE, Ordering::Release);
    loop {
        let mut idle_since: Option<Instant> = None;
        loop {
            match shared.state.load(Ordering::Acquire) {
                JOB => break,
                STOP => return,
                _ => {}
            }
            if idle_since.get_or_insert_with(Instant::now).elapsed() < spin {
                std::hint::spin_loop();
            } else {
                // Spurious wake-ups just loop; an unpark that comes before the park
                // makes it return at once, so no job is missed.
                thread::park();
            }
        }
        // SAFETY: JOB: the caller handed us the slot and waits for IDLE.
        let slot = unsafe { &mut *shared.slot.get() };
        let outcome = catch_unwind(AssertUnwindSafe(|| slot.run()));
        let next = if outcome.is_ok() { IDLE } else { LOST };
        shared.state.store(next, Ordering::Release);
        if next == LOST {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::footsteps::FootstepPlan;

    #[test]
    fn a_lost_worker_leaves_x_working() {
        let config = MpcConfig::default().horizon(50);
        let mut pair = TwoAxisMpc::symmetric(config, TwoAxisSettings::default()).unwrap();
        let p = config.params;
        let plan = FootstepPlan::walk_10s().sample(p.dt, 100, p.omega());
        let preview = Preview {
            reference: &plan.pref[1..51],
            pmin: &plan.pmin[1..51],
            pmax: &plan.pmax[1..51],
        };
        let m = Measurement::default();
        let ok = pair.step(&m, &preview, &m, &preview);
        assert!(ok.x.is_ok() && ok.y.is_ok());
        pair.inject_worker_panic();
        for _ in 0..3 {
            let cmds = pair.step(&m, &preview, &m, &preview);
            assert!(cmds.x.is_ok());
            assert_eq!(cmds.y.unwrap_err(), AxisError::WorkerLost);
        }
        assert!(pair.y().is_none());
        pair.reset();
    }
}
