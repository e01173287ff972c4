//! Service names under a namespace, and opening or creating the services
//! (DESIGN §8).
//!
//! Every service of one experiment lives under `poise/<namespace>/`, so two
//! experiments on one machine (or two tests running in parallel) never cross:
//!
//! | service                     | pattern        | payload                  | written by |
//! |-----------------------------|----------------|--------------------------|------------|
//! | `poise/<ns>/state`          | publish-subscribe, history 1 | [`PlantState`] or [`HumanoidState`](crate::HumanoidState) | plant |
//! | `poise/<ns>/command`        | blackboard, key 0 (u64) | [`ControllerCommand`](crate::ControllerCommand) or [`HumanoidCommand`](crate::HumanoidCommand) | controller |
//! | `poise/<ns>/state_ready`    | event          | —                        | plant |
//! | `poise/<ns>/command_ready`  | event          | —                        | controller |
//! | `poise/<ns>/heartbeat`      | publish-subscribe | [`Heartbeat`]         | both |
//!
//! Either process may start first: every service but the command is opened if
//! it exists and created otherwise, with identical settings on both sides. The
//! command blackboard is created by the controller and only opened by the plant,
//! and the plant lets go of it when its controller is lost: iceoryx2 0.10 leaves
//! a killed writer's claim on a blackboard entry in shared memory, so a restarted
//! controller can only write to a fresh blackboard (see [`crate::plant`]). The command is a
//! blackboard, not a publisher, because iceoryx2 0.10 allocates on the heap for
//! every published sample (an `Arc` per loaned chunk, measured in
//! `tests/alloc.rs`) while a blackboard update does not: the controller's tick
//! must not allocate (§9). The plant publishes its state with a publisher, which
//! allocates once per state; the plant is not the control path and watchers
//! (Python) subscribe to it.
//!
//! Nodes are created with iceoryx2's signal handling off (the CLI has its own
//! Ctrl-C flag) and clean up the resources of dead nodes when created: that is
//! how stale shared memory from a killed process is removed on the next start.
//! Shared memory and the files beside it are created by iceoryx2 for the owner
//! only (see LAYOUT.md, "Permissions").

use std::time::{Duration, Instant};

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::blackboard::BlackboardCreateError;
use iceoryx2::service::port_factory::{blackboard, event, publish_subscribe};

use crate::error::IpcError;
use crate::messages::{CommandMessage, Heartbeat, PlantState, StateMessage};

/// The namespace when none is given.
pub const DEFAULT_NAMESPACE: &str = "default";
/// The blackboard key of the command.
pub const COMMAND_KEY: u64 = 0;

/// The iceoryx2 service flavour used throughout: inter-process, single-threaded ports.
pub type Ipc = ipc::Service;

/// A validated experiment namespace.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Namespace(String);

impl Namespace {
    /// 1 to 48 characters of `[A-Za-z0-9_-]`, so that names stay valid iceoryx2
    /// service and node names.
    pub fn new(name: &str) -> Result<Self, IpcError> {
        let ok =
            (1..=48).contains(&name.len()) && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if ok {
            Ok(Self(name.to_string()))
        } else {
            Err(IpcError::Namespace(name.to_string()))
        }
    }

    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// `poise/<ns>/<leaf>`.
    pub fn service(&self, leaf: &str) -> String {
        format!("poise/{}/{leaf}", self.0)
    }

    /// The prefix every service name of this namespace starts with.
    pub fn prefix(&self) -> String {
        format!("poise/{}/", self.0)
    }

    /// The node name of a role: `poise-plant-<ns>`, `poise-controller-<ns>`.
    pub fn node_name(&self, role: &str) -> String {
        format!("poise-{role}-{}", self.0)
    }
}

impl Default for Namespace {
    fn default() -> Self {
        Self(DEFAULT_NAMESPACE.to_string())
    }
}

/// The services of one namespace, opened or created, and the node that holds
/// them. `S` is the state message: [`PlantState`] for the LIPM pair,
/// [`crate::HumanoidState`] for the humanoid pair (iceoryx2 refuses to open a
/// service whose payload type differs, so mismatched processes fail at start-up).
pub struct Services<S: StateMessage = PlantState> {
    pub node: Node<Ipc>,
    pub namespace: Namespace,
    pub state: publish_subscribe::PortFactory<Ipc, S, ()>,
    pub state_ready: event::PortFactory<Ipc>,
    pub command_ready: event::PortFactory<Ipc>,
    pub heartbeat: publish_subscribe::PortFactory<Ipc, Heartbeat, ()>,
    /// Dead nodes whose resources were removed when this node was created.
    pub cleaned_nodes: usize,
}

fn service_name(ns: &Namespace, leaf: &str) -> Result<ServiceName, IpcError> {
    let name = ns.service(leaf);
    ServiceName::new(&name).map_err(|e| IpcError::setup(format!("service name {name}"), e))
}

/// Creates a node for `role` (removing the resources of dead nodes first), then
/// opens or creates every service of `ns` for the LIPM pair's [`PlantState`],
/// retrying transient races (another process creating the same service) until
/// `timeout`.
pub fn open_services(ns: &Namespace, role: &str, timeout: Duration) -> Result<Services, IpcError> {
    open_services_for::<PlantState>(ns, role, timeout)
}

/// [`open_services`] for the state message `S`.
pub fn open_services_for<S: StateMessage>(
    ns: &Namespace,
    role: &str,
    timeout: Duration,
) -> Result<Services<S>, IpcError> {
    // iceoryx2 warns on stderr that no config file was found; defaults are what we want.
    set_log_level(LogLevel::Error);
    let node_name = ns.node_name(role);
    // Dead nodes are cleaned below rather than by the builder, to report how many.
    let mut config = Config::global_config().clone();
    config.global.node.cleanup_dead_nodes_on_creation = false;
    let node = NodeBuilder::new()
        .config(&config)
        .name(&NodeName::new(&node_name).map_err(|e| IpcError::setup(format!("node name {node_name}"), e))?)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
        .map_err(|e| IpcError::setup(format!("node {node_name}"), e))?;
    let cleaned = node.try_cleanup_dead_nodes();
    let deadline = Instant::now() + timeout;
    let retry = |what: &str, last: &dyn std::fmt::Debug| -> Result<(), IpcError> {
        if Instant::now() >= deadline {
            return Err(IpcError::setup(what.to_string(), last));
        }
        std::thread::sleep(Duration::from_millis(5));
        Ok(())
    };

    let state_name = service_name(ns, "state")?;
    let state = loop {
        match node
            .service_builder(&state_name)
            .publish_subscribe::<S>()
            .history_size(1)
            .subscriber_max_buffer_size(4)
            .max_publishers(2)
            .max_subscribers(8)
            .open_or_create()
        {
            Ok(s) => break s,
            Err(e) => retry(&ns.service("state"), &e)?,
        }
    };
    let heartbeat_name = service_name(ns, "heartbeat")?;
    let heartbeat = loop {
        match node
            .service_builder(&heartbeat_name)
            .publish_subscribe::<Heartbeat>()
            .history_size(2)
            .subscriber_max_buffer_size(8)
            .max_publishers(4)
            .max_subscribers(8)
            .open_or_create()
        {
            Ok(s) => break s,
            Err(e) => retry(&ns.service("heartbeat"), &e)?,
        }
    };
    let event = |leaf: &str| -> Result<event::PortFactory<Ipc>, IpcError> {
        let name = service_name(ns, leaf)?;
        loop {
            match node
                .service_builder(&name)
                .event()
                .max_notifiers(2)
                .max_listeners(8)
                .open_or_create()
            {
                Ok(s) => return Ok(s),
                Err(e) => retry(&ns.service(leaf), &e)?,
            }
        }
    };
    let state_ready = event("state_ready")?;
    let command_ready = event("command_ready")?;

    Ok(Services {
        node,
        namespace: ns.clone(),
        state,
        state_ready,
        command_ready,
        heartbeat,
        cleaned_nodes: cleaned.cleanups as usize,
    })
}

/// Opens the command blackboard of command message `C`, or with `create` creates
/// it when it does not exist (only the controller creates it, see [`crate::plant`]).
pub fn open_command<C: CommandMessage>(
    node: &Node<Ipc>,
    ns: &Namespace,
    create: bool,
) -> Result<blackboard::PortFactory<Ipc, u64>, IpcError> {
    let name = service_name(ns, "command")?;
    if create {
        let created = node
            .service_builder(&name)
            .blackboard_creator::<u64>()
            .max_readers(8)
            .add::<C>(COMMAND_KEY, C::default())
            .create();
        match created {
            Ok(s) => return Ok(s),
            Err(BlackboardCreateError::AlreadyExists) => {}
            Err(e) => return Err(IpcError::setup(ns.service("command"), e)),
        }
    }
    node.service_builder(&name)
        .blackboard_opener::<u64>()
        .max_readers(8)
        .open()
        .map_err(|e| IpcError::setup(ns.service("command"), e))
}

/// The ports both endpoints make the same way.
pub(crate) struct CommonPorts {
    pub heartbeat: Publisher<Ipc, Heartbeat, ()>,
}

impl<S: StateMessage> Services<S> {
    pub(crate) fn common_ports(&self) -> Result<CommonPorts, IpcError> {
        Ok(CommonPorts {
            heartbeat: self
                .heartbeat
                .publisher_builder()
                .create()
                .map_err(|e| IpcError::setup("heartbeat publisher", e))?,
        })
    }

    pub(crate) fn state_publisher(&self) -> Result<Publisher<Ipc, S, ()>, IpcError> {
        self.state
            .publisher_builder()
            .create()
            .map_err(|e| IpcError::setup("state publisher", e))
    }

    pub(crate) fn state_subscriber(&self) -> Result<Subscriber<Ipc, S, ()>, IpcError> {
        self.state
            .subscriber_builder()
            .create()
            .map_err(|e| IpcError::setup("state subscriber", e))
    }

    pub(crate) fn notifier(&self, which: &event::PortFactory<Ipc>, what: &str) -> Result<Notifier<Ipc>, IpcError> {
        which
            .notifier_builder()
            .create()
            .map_err(|e| IpcError::setup(format!("{what} notifier"), e))
    }

    pub(crate) fn listener(&self, which: &event::PortFactory<Ipc>, what: &str) -> Result<Listener<Ipc>, IpcError> {
        which
            .listener_builder()
            .create()
            .map_err(|e| IpcError::setup(format!("{what} listener"), e))
    }
}

/// Names of the services of `ns` that exist on this machine (alive or stale).
pub fn list_services(ns: &Namespace) -> Result<Vec<String>, IpcError> {
    let prefix = ns.prefix();
    let mut found = Vec::new();
    <Ipc as iceoryx2::service::Service>::list(Config::global_config(), |s| {
        let name = s.static_details.name().to_string();
        if name.starts_with(&prefix) {
            found.push(name);
        }
        CallbackProgression::Continue
    })
    .map_err(|e| IpcError::setup("service list", e))?;
    found.sort();
    Ok(found)
}
