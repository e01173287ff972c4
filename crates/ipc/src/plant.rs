//! The plant's end: publish the state, read the command that answers it, judge
//! the controller's liveness (DESIGN §8).
//!
//! The plant opens the command blackboard only once a controller has created it,
//! and lets go of it when the controller is lost ([`PlantEndpoint::cleanup_dead`]).
//! iceoryx2 0.10's dead-node cleanup removes a killed writer's port but not its
//! claim on the entry (a flag in the shared memory), so a restarted controller
//! could never write to the old blackboard; once the plant has let go, the old
//! service is destroyed and the new controller creates a fresh one.

use std::time::{Duration, Instant};

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::reader::{BlackboardValue, EntryHandle, Reader};
use iceoryx2::port::update_connections::UpdateConnections as _;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::blackboard;

use crate::error::IpcError;
use crate::lifeline::{Holder, Lifeline, LifelineWatch, Role};
use crate::messages::{CommandMessage, ControllerCommand, PlantState, StateMessage, ROLE_PLANT};
use crate::service::{open_command, open_services_for, Ipc, Namespace, Services, COMMAND_KEY};
use crate::watchdog::{monotonic_ns, peer_state, wait_for_either, Heartbeater, Peer, Rejections};
use crate::HEARTBEAT_PERIOD;

/// The plant's ports on the services of one namespace, for state messages `S`
/// and command messages `C` (the LIPM pair by default; the humanoid pair is
/// [`HumanoidPlantEndpoint`]).
pub struct PlantEndpoint<S: StateMessage = PlantState, C: CommandMessage = ControllerCommand> {
    services: Services<S>,
    state: Publisher<Ipc, S, ()>,
    state_ready: Notifier<Ipc>,
    command_ready: Listener<Ipc>,
    command: Option<CommandReader<C>>,
    heartbeat: Heartbeater,
    run_id: u64,
    seq: u64,
    /// Commands rejected so far, by reason.
    pub rejections: Rejections,
    /// Well-formed answers to an older state that arrived after a newer state was
    /// published (real-time mode): not malformed; acted on only with
    /// [`PlantEndpoint::set_accept_late`].
    pub late_answers: u64,
    accept_late: bool,
    last_accepted: u64,
    /// How long a wait polls before it blocks (default [`DEFAULT_SPIN`]): a blocked
    /// process is woken by the kernel in tens of µs (more on a loaded machine), a
    /// polling one sees the peer's write at once. Zero never polls.
    spin: Duration,
    /// The watch on the controller's lifeline (None where `/dev/shm` cannot hold one).
    lifeline: Option<LifelineWatch>,
    /// The plant's own lifeline, held so that a second plant of the namespace is refused.
    _plant_lifeline: Option<Lifeline>,
}

/// The plant's hold on the command blackboard. Fields drop in this order, the
/// service last.
struct CommandReader<C: CommandMessage> {
    entry: EntryHandle<Ipc, u64, C>,
    _reader: Reader<Ipc, u64>,
    factory: blackboard::PortFactory<Ipc, u64>,
    last: Option<BlackboardValue<C>>,
}

/// The humanoid pair's plant endpoint.
pub type HumanoidPlantEndpoint = PlantEndpoint<crate::HumanoidState, crate::HumanoidCommand>;

/// What [`PlantEndpoint::wait_command`] ended with.
// Boxing the large variant would allocate per tick (DESIGN §9); it is moved, not copied around.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Answer<C = ControllerCommand> {
    /// The command answering the state, validated.
    Command(C),
    /// No answer in time, and the controller is alive (or cannot be judged).
    Late,
    /// The controller's node is dead, or no controller is connected.
    Lost(Peer),
}

impl PlantEndpoint {
    /// The LIPM pair's plant endpoint: [`PlantEndpoint::open_for`] with
    /// [`PlantState`] and [`ControllerCommand`].
    pub fn open(ns: &Namespace, timeout: Duration) -> Result<Self, IpcError> {
        Self::open_for(ns, timeout)
    }
}

impl<S: StateMessage, C: CommandMessage> PlantEndpoint<S, C> {
    /// Opens or creates the services of `ns` (waiting up to `timeout` for
    /// transient races) and the plant's ports. A new run id is drawn from the
    /// clock and the pid, so that a controller tells a restarted plant's run from
    /// the previous one.
    ///
    /// A second plant of a namespace whose plant lives is refused with
    /// [`IpcError::Occupied`] (after 0.5 s, or `timeout` if shorter, in case the first
    /// is just leaving) before it touches the services.
    pub fn open_for(ns: &Namespace, timeout: Duration) -> Result<Self, IpcError> {
        let wait = timeout.min(crate::controller::OCCUPIED_WAIT);
        let plant_lifeline = match Lifeline::hold_as(ns, Role::Plant, wait) {
            Ok(l) => Some(l),
            Err(e @ IpcError::Occupied { .. }) => return Err(e),
            Err(e) => {
                eprintln!("plant: no plant lifeline ({e}); a second plant of the namespace cannot be refused");
                None
            }
        };
        let services = open_services_for::<S>(ns, "plant", timeout)?;
        let state = services.state_publisher()?;
        let state_ready = services.notifier(&services.state_ready, "state_ready")?;
        let command_ready = services.listener(&services.command_ready, "command_ready")?;
        let heartbeat = services.common_ports()?.heartbeat;
        let run_id = (monotonic_ns() << 16) ^ u64::from(std::process::id());
        let lifeline = LifelineWatch::start(ns)
            .inspect_err(|e| eprintln!("plant: no lifeline watch ({e}); controllers are judged by their node alone"))
            .ok();
        Ok(Self {
            services,
            state,
            state_ready,
            command_ready,
            command: None,
            heartbeat: Heartbeater::new(heartbeat, ROLE_PLANT),
            run_id,
            seq: 0,
            rejections: Rejections::default(),
            late_answers: 0,
            accept_late: false,
            last_accepted: 0,
            spin: crate::DEFAULT_SPIN,
            lifeline,
            _plant_lifeline: plant_lifeline,
        })
    }

    /// Sets how long [`Self::wait_command`] polls before it blocks.
    pub fn set_spin(&mut self, spin: Duration) {
        self.spin = spin;
    }

    /// Whether [`Self::poll_command`] returns a late answer (to an older state of
    /// this run, newer than the last accepted) instead of only counting it. The
    /// humanoid plant in real time applies the newest command it has: torques one
    /// tick old beat torques many ticks old. Off by default (the LIPM pair).
    pub fn set_accept_late(&mut self, accept: bool) {
        self.accept_late = accept;
    }

    pub fn run_id(&self) -> u64 {
        self.run_id
    }

    /// The seq of the last published state.
    pub fn seq(&self) -> u64 {
        self.seq
    }

    /// Dead nodes cleaned when this endpoint's node was created.
    pub fn cleaned_nodes(&self) -> usize {
        self.services.cleaned_nodes
    }

    pub fn services(&self) -> &Services<S> {
        &self.services
    }

    /// Stamps `state` with the run id, the next seq and the send time, publishes
    /// it and wakes the controller. Returns the seq.
    pub fn publish(&mut self, state: &mut S) -> Result<u64, IpcError> {
        self.seq += 1;
        state.stamp(self.run_id, self.seq, monotonic_ns());
        self.state
            .send_copy(*state)
            .map_err(|e| IpcError::transfer("publish state", e))?;
        self.state_ready
            .notify()
            .map_err(|e| IpcError::transfer("notify state", e))?;
        Ok(self.seq)
    }

    /// Opens the command blackboard when a controller has created it and holds
    /// a writer on it; lets go of it otherwise. Returns whether it is held.
    fn connect_command(&mut self) -> bool {
        if self.command.is_none() {
            let Ok(factory) = open_command::<C>(&self.services.node, &self.services.namespace, false) else {
                return false;
            };
            let Ok(reader) = factory.reader_builder().create() else {
                return false;
            };
            let Ok(entry) = reader.entry::<C>(&COMMAND_KEY) else {
                return false;
            };
            self.command = Some(CommandReader {
                entry,
                _reader: reader,
                factory,
                last: None,
            });
        }
        true
    }

    /// The command answering `seq`, if one newer than the last read was written.
    /// A new write that is malformed (judged with `expected`: the axis count or
    /// the actuated joints of the state), of another run, or answers an older or
    /// unknown seq is rejected and counted (never returned).
    pub fn poll_command(&mut self, seq: u64, expected: u32) -> Option<C> {
        if !self.connect_command() {
            return None;
        }
        let c = self.command.as_mut()?;
        if let Some(last) = &c.last {
            if c.entry.is_up_to_date(last) {
                return None;
            }
        }
        let value = c.entry.get();
        let cmd = *value;
        let previous = c.last.replace(value).map(|v| *v);
        if previous.is_some_and(|p| p.run_id() == cmd.run_id() && p.seq() == cmd.seq() && cmd.seq() != seq) {
            // The same answer seen again (the generation counter may over-report).
            return None;
        }
        if cmd.run_id() == 0 && cmd.seq() == 0 {
            return None; // the blackboard's initial value
        }
        let judged = if cmd.run_id() != self.run_id || cmd.seq() <= self.last_accepted || cmd.seq() > seq {
            // Another run, a seq that went backwards, or an answer to a state never sent.
            Err(crate::Invalid::StaleSequence {
                got: cmd.seq(),
                last: self.last_accepted,
            })
        } else {
            cmd.validate(expected)
        };
        match judged {
            Ok(()) if cmd.seq() < seq => {
                self.last_accepted = cmd.seq();
                self.late_answers += 1;
                self.accept_late.then_some(cmd)
            }
            Ok(()) => {
                self.last_accepted = cmd.seq();
                Some(cmd)
            }
            Err(why) => {
                self.rejections.count(&why);
                None
            }
        }
    }

    /// Waits up to `timeout` for the answer to `seq`. From `liveness_after` of
    /// silence on, checks every `check_every` whether the controller still lives,
    /// and returns [`Answer::Lost`] as soon as it does not. Sends heartbeats while
    /// it waits.
    pub fn wait_command(
        &mut self,
        seq: u64,
        expected: u32,
        timeout: Duration,
        liveness_after: Duration,
        check_every: Duration,
    ) -> Result<Answer<C>, IpcError> {
        let start = Instant::now();
        let mut next_check = liveness_after;
        let spin = self.spin.min(timeout).min(liveness_after);
        while start.elapsed() < spin {
            if let Some(cmd) = self.poll_command(seq, expected) {
                return Ok(Answer::Command(cmd));
            }
            std::hint::spin_loop();
        }
        loop {
            if let Some(cmd) = self.poll_command(seq, expected) {
                return Ok(Answer::Command(cmd));
            }
            let waited = start.elapsed();
            if self.controller_died() {
                // The answer may have landed just before the controller died.
                if let Some(cmd) = self.poll_command(seq, expected) {
                    return Ok(Answer::Command(cmd));
                }
                return Ok(Answer::Lost(Peer::Dead));
            }
            if waited >= next_check {
                match self.controller() {
                    Peer::Alive => next_check = waited + check_every,
                    lost => {
                        // The answer may have landed just before the peer died.
                        if let Some(cmd) = self.poll_command(seq, expected) {
                            return Ok(Answer::Command(cmd));
                        }
                        return Ok(Answer::Lost(lost));
                    }
                }
            }
            if waited >= timeout {
                return Ok(Answer::Late);
            }
            self.beat_if_due()?;
            // A controller that subscribed after the publish gets the state from
            // the history only once the publisher updates its connections.
            self.update_connections()?;
            let slice = (timeout - waited)
                .min(next_check.saturating_sub(waited))
                .min(HEARTBEAT_PERIOD);
            self.wait_event(slice.max(Duration::from_micros(100)))?;
        }
    }

    /// Blocks until the controller signals a command, its lifeline reports its
    /// death, or `timeout` passes.
    pub fn wait_event(&self, timeout: Duration) -> Result<bool, IpcError> {
        let death = self.lifeline.as_ref().map(LifelineWatch::event_fd);
        wait_for_either(&self.command_ready, death, timeout)
    }

    /// Whether the controller's lifeline says it died: two atomic loads, cheap
    /// enough for every plant step (no allocation, no system call).
    pub fn controller_died(&self) -> bool {
        self.lifeline.as_ref().is_some_and(|l| l.holder() == Holder::Dead)
    }

    /// Whether a controller is connected and alive: by its lifeline when it holds
    /// one (no system call), else by its node's monitoring token (a listing of
    /// the blackboard's writers, about 0.1 ms and some allocation).
    pub fn controller(&mut self) -> Peer {
        let holder = self.lifeline.as_ref().map_or(Holder::None, LifelineWatch::holder);
        if holder == Holder::Dead {
            return Peer::Dead;
        }
        if !self.connect_command() {
            return Peer::Absent;
        }
        if holder == Holder::Alive {
            return Peer::Alive;
        }
        self.controller_node()
    }

    /// Whether the writer of the blackboard held now lives, by its node's
    /// monitoring token alone. A lifeline reads alive as soon as a restarted
    /// controller holds it, while the blackboard held may still be the dead
    /// one's: letting go of a blackboard is judged by this.
    fn controller_node(&mut self) -> Peer {
        let Some(c) = &self.command else {
            return Peer::Absent;
        };
        let mut ids = Vec::with_capacity(2);
        c.factory.dynamic_config().list_writers(|w| {
            ids.push(w.node_id);
            CallbackProgression::Continue
        });
        peer_state(&self.services.node, &ids)
    }

    /// Removes the resources of dead nodes (a killed controller's writer) and,
    /// with no live controller left, lets go of the command blackboard so that
    /// it is destroyed and a restarted controller creates a fresh one. Returns
    /// how many dead nodes were cleaned.
    pub fn cleanup_dead(&mut self) -> usize {
        let cleaned = self.services.node.try_cleanup_dead_nodes().cleanups as usize;
        if self.controller_died() || self.controller_node() != Peer::Alive {
            self.command = None;
        }
        cleaned
    }

    /// Publishes a heartbeat when the last is older than [`HEARTBEAT_PERIOD`].
    pub fn beat_if_due(&mut self) -> Result<(), IpcError> {
        self.heartbeat.beat_if_due(self.seq)
    }

    /// Delivers history to subscribers that connected since the last send (a
    /// controller started after the plant).
    pub fn update_connections(&self) -> Result<(), IpcError> {
        self.state
            .update_connections()
            .map_err(|e| IpcError::transfer("state connections", e))
    }
}
