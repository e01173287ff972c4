//! The errors of the IPC layer (one enum: the layer is small).

use crate::messages::Invalid;

/// What can go wrong opening, using or waiting on the shared-memory services.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IpcError {
    #[error("invalid namespace `{0}`: use 1-48 characters of [A-Za-z0-9_-]")]
    Namespace(String),
    /// iceoryx2 refused to create a node, service or port. `what` names it.
    #[error("cannot set up {what}: {detail}")]
    Setup { what: String, detail: String },
    /// A service did not appear (or could not be created) before the deadline.
    #[error("timed out after {secs:.1} s waiting for {what}")]
    Timeout { what: String, secs: f64 },
    /// Sending or receiving a sample failed.
    #[error("{what}: {detail}")]
    Transfer { what: &'static str, detail: String },
    /// Another live process of the same role (controller or plant) holds the
    /// namespace's lifeline of that role.
    #[error("namespace `{namespace}` already has a live {role} (pid {pid}); stop it or use another --namespace")]
    Occupied {
        namespace: String,
        role: &'static str,
        pid: u32,
    },
    /// A message failed validation (counted by the endpoint, never acted on).
    #[error("rejected message: {0}")]
    Rejected(#[from] Invalid),
}

impl IpcError {
    pub(crate) fn setup(what: impl Into<String>, detail: impl std::fmt::Debug) -> Self {
        IpcError::Setup {
            what: what.into(),
            detail: format!("{detail:?}"),
        }
    }

    pub(crate) fn transfer(what: &'static str, detail: impl std::fmt::Debug) -> Self {
        IpcError::Transfer {
            what,
            detail: format!("{detail:?}"),
        }
    }
}
