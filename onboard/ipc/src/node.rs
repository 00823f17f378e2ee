//! Creating the iceoryx2 node from the project's configuration file, and typed endpoints.

use std::path::Path;

use iceoryx2::config::Config;
use iceoryx2::prelude::*;

/// The iceoryx2 service variant used everywhere: inter-process shared memory.
pub type Transport = iceoryx2::service::ipc::Service;

/// A node of [`Transport`].
pub type IpcNode = Node<Transport>;

/// A publisher of messages `T` on [`Transport`] (what [`crate::Service::publisher`] opens).
pub type IpcPublisher<T> = iceoryx2::port::publisher::Publisher<Transport, T, ()>;

/// Why an IPC endpoint could not be set up or used.
#[derive(Debug, thiserror::Error)]
pub enum IpcError {
    /// The iceoryx2 configuration file is unusable.
    #[error("{path}: iceoryx2 configuration: {reason}")]
    Config {
        /// The file.
        path: String,
        /// Why.
        reason: String,
    },
    /// A service name is not valid.
    #[error("service name {name:?}: {reason}")]
    Name {
        /// The name.
        name: String,
        /// Why.
        reason: String,
    },
    /// Node, service or port creation failed.
    #[error("{what}: {reason}")]
    Setup {
        /// What was being created.
        what: String,
        /// Why.
        reason: String,
    },
}

/// iceoryx2's own logger at warnings and above unless `IOX2_LOG_LEVEL` says otherwise: its
/// info lines ("Config::global_config()" for every process that opens a node) are noise on a
/// command's stderr.
pub fn quiet_iceoryx2_log() {
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Warn);
}

/// Creates a node named `name` with the configuration at `config_path` (the iceoryx2 defaults,
/// silently, when the path is `None`).
pub fn open_node(name: &str, config_path: Option<&Path>) -> Result<Node<ipc::Service>, IpcError> {
    let config = match config_path {
        Some(p) => load_config(p)?,
        None => Config::default(),
    };
    let node_name = NodeName::new(name).map_err(|e| IpcError::Name {
        name: name.to_string(),
        reason: format!("{e:?}"),
    })?;
    NodeBuilder::new()
        .name(&node_name)
        // The controller handles SIGINT/SIGTERM itself to stop the base before it exits.
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .config(&config)
        .create::<ipc::Service>()
        .map_err(|e| IpcError::Setup {
            what: format!("iceoryx2 node {name}"),
            reason: format!("{e:?}"),
        })
}

fn load_config(path: &Path) -> Result<Config, IpcError> {
    let display = path.display().to_string();
    let file =
        iceoryx2::prelude::FilePath::new(display.as_bytes()).map_err(|e| IpcError::Config {
            path: display.clone(),
            reason: format!("{e:?}"),
        })?;
    Config::from_file(&file).map_err(|e| IpcError::Config {
        path: display,
        reason: format!("{e:?}"),
    })
}

/// Opens (or creates) the publish-subscribe service `topic` with the sizes every endpoint agrees
/// on (start-up).
pub(crate) fn open_port_factory<T: ZeroCopySend + std::fmt::Debug + Copy + 'static>(
    node: &Node<ipc::Service>,
    namespace: &str,
    robot: &str,
    topic: &str,
    buffer: usize,
) -> Result<
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>,
    IpcError,
> {
    let name = service_name(namespace, robot, topic)?;
    node.service_builder(&name)
        .publish_subscribe::<T>()
        // Every endpoint asks for the same sizes so that open_or_create agrees whoever is first.
        .subscriber_max_buffer_size(buffer)
        .history_size(0)
        .max_publishers(4)
        .max_subscribers(8)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| IpcError::Setup {
            what: format!("service {name}"),
            reason: format!("{e:?}"),
        })
}

/// The full name of `topic` for `robot` in `namespace`: `<namespace>/<robot>/<topic>`. The
/// namespace keeps concurrent runs (parallel tests, several robots in one simulation) apart.
pub fn service_name(namespace: &str, robot: &str, topic: &str) -> Result<ServiceName, IpcError> {
    let full = format!("{namespace}/{robot}/{topic}");
    ServiceName::new(&full).map_err(|e| IpcError::Name {
        name: full,
        reason: format!("{e:?}"),
    })
}
