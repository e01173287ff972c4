//! The controller's end: wait for a state, answer it through the command
//! blackboard, judge the plant's liveness (DESIGN §8).
//!
//! The tick path ([`ControllerEndpoint::wait_state`] with a state pending,
//! [`ControllerEndpoint::answer`]) allocates nothing (§9, `tests/alloc.rs`):
//! receiving a sample and updating a blackboard entry do not allocate in
//! iceoryx2 0.10, publishing a sample would.

use std::time::{Duration, Instant};

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::writer::{EntryHandleMut, Writer};
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::blackboard;

use crate::error::IpcError;
use crate::lifeline::Lifeline;
use crate::messages::{CommandMessage, ControllerCommand, PlantState, StateMessage, ROLE_CONTROLLER};
use crate::service::{open_command, open_services_for, Ipc, Namespace, Services, COMMAND_KEY};
use crate::watchdog::{peer_state, wait_for, Heartbeater, Peer, Rejections, SeqGuard};
use crate::HEARTBEAT_PERIOD;

/// How long a new controller (or plant: `PlantEndpoint::open_for`) waits for the live
/// holder of its namespace's lifeline to let go before it is refused.
pub(crate) const OCCUPIED_WAIT: Duration = Duration::from_millis(500);

/// The controller's ports on the services of one namespace, for state messages
/// `S` and command messages `C` (the LIPM pair by default; the humanoid pair is
/// [`HumanoidControllerEndpoint`]).
pub struct ControllerEndpoint<S: StateMessage = PlantState, C: CommandMessage = ControllerCommand> {
    services: Services<S>,
    state: Subscriber<Ipc, S, ()>,
    state_ready: Listener<Ipc>,
    command_ready: Notifier<Ipc>,
    command: EntryHandleMut<Ipc, u64, C>,
    _command_writer: Writer<Ipc, u64>,
    _command_service: blackboard::PortFactory<Ipc, u64>,
    heartbeat: Heartbeater,
    guard: SeqGuard,
    /// How long a wait polls before it blocks (default [`DEFAULT_SPIN`]): a blocked
    /// process is woken by the kernel in tens of µs (more on a loaded machine), a
    /// polling one sees the peer's write at once. Zero never polls.
    spin: Duration,
    /// States rejected so far, by reason.
    pub rejections: Rejections,
    /// Held while the endpoint lives (None where `/dev/shm` cannot hold one);
    /// dropped last, after the ports.
    _lifeline: Option<Lifeline>,
}

/// What [`ControllerEndpoint::wait_state`] ended with.
// Boxing the large variant would allocate per tick (DESIGN §9); it is moved, not copied around.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Incoming<S = PlantState> {
    /// The newest valid state; older pending ones were skipped.
    State(S),
    /// Nothing new before the timeout.
    Quiet,
}

/// The humanoid pair's controller endpoint.
pub type HumanoidControllerEndpoint = ControllerEndpoint<crate::HumanoidState, crate::HumanoidCommand>;

impl ControllerEndpoint {
    /// The LIPM pair's controller endpoint: [`ControllerEndpoint::open_for`] with
    /// [`PlantState`] and [`ControllerCommand`].
    pub fn open(ns: &Namespace, timeout: Duration) -> Result<Self, IpcError> {
        Self::open_for(ns, timeout)
    }
}

impl<S: StateMessage, C: CommandMessage> ControllerEndpoint<S, C> {
    /// Opens or creates the services of `ns` and the controller's ports. A dead
    /// controller's writer still registered with the command blackboard is
    /// removed by the node's dead-node cleanup; until then creating the writer is
    /// retried up to `timeout`.
    pub fn open_for(ns: &Namespace, timeout: Duration) -> Result<Self, IpcError> {
        // First, so that a second controller of the namespace is refused before it
        // touches the services. A short wait covers a controller that is just leaving
        // (a dead one lets go at once); waiting `timeout` made a second controller a
        // silent standby that took over after the first's END and idled.
        let lifeline = match Lifeline::hold(ns, timeout.min(OCCUPIED_WAIT)) {
            Ok(l) => Some(l),
            Err(e @ IpcError::Occupied { .. }) => return Err(e),
            Err(e) => {
                eprintln!("controller: no lifeline ({e}); the plant will judge this controller by its node alone");
                None
            }
        };
        let services = open_services_for::<S>(ns, "controller", timeout)?;
        let state = services.state_subscriber()?;
        let state_ready = services.listener(&services.state_ready, "state_ready")?;
        let command_ready = services.notifier(&services.command_ready, "command_ready")?;
        let deadline = Instant::now() + timeout;
        // A blackboard still held by a plant that has not yet noticed the death of
        // the previous controller keeps that controller's claim on the entry: let
        // go and retry until the plant has let go too (see `crate::plant`).
        let (service, writer, command) = loop {
            let attempt = || -> Result<_, IpcError> {
                let service = open_command::<C>(&services.node, &services.namespace, true)?;
                let writer = service
                    .writer_builder()
                    .create()
                    .map_err(|e| IpcError::setup("command writer", e))?;
                let entry = writer
                    .entry::<C>(&COMMAND_KEY)
                    .map_err(|e| IpcError::setup("command entry", e))?;
                Ok((service, writer, entry))
            };
            match attempt() {
                Ok(ports) => break ports,
                Err(e) if Instant::now() >= deadline => return Err(e),
                Err(_) => {
                    services.node.try_cleanup_dead_nodes();
                    std::thread::sleep(Duration::from_millis(5));
                }
            }
        };
        let heartbeat = services.common_ports()?.heartbeat;
        Ok(Self {
            services,
            state,
            state_ready,
            command_ready,
            command,
            _command_writer: writer,
            _command_service: service,
            heartbeat: Heartbeater::new(heartbeat, ROLE_CONTROLLER),
            guard: SeqGuard::default(),
            spin: crate::DEFAULT_SPIN,
            rejections: Rejections::default(),
            _lifeline: lifeline,
        })
    }

    /// Sets how long [`Self::wait_state`] polls before it blocks.
    pub fn set_spin(&mut self, spin: Duration) {
        self.spin = spin;
    }

    pub fn services(&self) -> &Services<S> {
        &self.services
    }

    /// Dead nodes cleaned when this endpoint's node was created.
    pub fn cleaned_nodes(&self) -> usize {
        self.services.cleaned_nodes
    }

    /// Takes every pending state and keeps the newest valid one; malformed or
    /// not-newer states are rejected and counted.
    pub fn poll_state(&mut self) -> Result<Option<S>, IpcError> {
        let mut newest = None;
        while let Some(sample) = self
            .state
            .receive()
            .map_err(|e| IpcError::transfer("receive state", e))?
        {
            let s = *sample;
            let judged = s.validate().and_then(|()| self.guard.accept(s.run_id(), s.seq()));
            match judged {
                Ok(()) => newest = Some(s),
                Err(why) => self.rejections.count(&why),
            }
        }
        Ok(newest)
    }

    /// Waits up to `timeout` for a new state: polls for at most the spin time, then
    /// blocks on the plant's event (so an idle controller does not spin a core),
    /// sending heartbeats meanwhile. Allocation-free.
    pub fn wait_state(&mut self, timeout: Duration) -> Result<Incoming<S>, IpcError> {
        let start = Instant::now();
        let spin = self.spin.min(timeout);
        while start.elapsed() < spin {
            if let Some(s) = self.poll_state()? {
                return Ok(Incoming::State(s));
            }
            std::hint::spin_loop();
        }
        loop {
            if let Some(s) = self.poll_state()? {
                return Ok(Incoming::State(s));
            }
            let waited = start.elapsed();
            if waited >= timeout {
                return Ok(Incoming::Quiet);
            }
            self.beat_if_due()?;
            wait_for(&self.state_ready, (timeout - waited).min(HEARTBEAT_PERIOD))?;
        }
    }

    /// Writes the answer to the blackboard and wakes the plant. Allocation-free.
    pub fn answer(&mut self, command: &C) -> Result<(), IpcError> {
        self.command.update_with_copy(*command);
        self.command_ready
            .notify()
            .map_err(|e| IpcError::transfer("notify command", e))?;
        Ok(())
    }

    /// Whether a plant is publishing and alive.
    pub fn plant(&self) -> Peer {
        let mut ids = Vec::with_capacity(2);
        self.services.state.dynamic_config().list_publishers(|p| {
            ids.push(p.node_id);
            CallbackProgression::Continue
        });
        peer_state(&self.services.node, &ids)
    }

    /// Removes the resources of dead nodes (a killed plant's publisher).
    pub fn cleanup_dead(&self) -> usize {
        self.services.node.try_cleanup_dead_nodes().cleanups as usize
    }

    /// Publishes a heartbeat when the last is older than [`HEARTBEAT_PERIOD`].
    /// Publishing allocates, so this runs in the waits, not in the tick.
    pub fn beat_if_due(&mut self) -> Result<(), IpcError> {
        self.heartbeat.beat_if_due(self.guard.last().1)
    }
}
