//! Why the bridge could not start or run.

use ipc::IpcError;
use settings::ConfigError;

/// A bridge failure, with what was being done.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// The bridge file is unusable (exit status 2: bad input).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// An iceoryx2 node, service or port could not be set up.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The Zenoh session or one of its publishers or subscribers could not be set up.
    #[error("zenoh: {what}: {reason}")]
    Zenoh {
        /// What was being set up.
        what: String,
        /// Zenoh's reason.
        reason: String,
    },
}

impl BridgeError {
    /// A Zenoh failure while doing `what`.
    pub(crate) fn zenoh(what: impl Into<String>, e: impl std::fmt::Display) -> Self {
        Self::Zenoh {
            what: what.into(),
            reason: e.to_string().replace('\n', " "),
        }
    }

    /// The command's exit status: 2 for a bad file, 1 for anything else (which a restart may
    /// cure: a port still held by the last run, shared memory of a crashed one).
    pub fn exit_code(&self) -> u8 {
        match self {
            Self::Config(_) => 2,
            Self::Ipc(_) | Self::Zenoh { .. } => 1,
        }
    }
}
