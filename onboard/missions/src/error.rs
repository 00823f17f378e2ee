//! Why a mission could not do its job, and the exit status each reason gives.

use std::path::Path;

use runtime::GraphError;

/// A mission's error.
#[derive(Debug, thiserror::Error)]
pub enum MissionError {
    /// A configuration file is missing or wrong (exit 2).
    #[error("{0}")]
    Config(#[from] settings::ConfigError),
    /// iceoryx2 set-up failed (exit 2).
    #[error("{0}")]
    Ipc(#[from] ipc::IpcError),
    /// A record cannot be read (exit 2).
    #[error("{0}")]
    RecordRead(#[from] runtime::record::RecordReadError),
    /// A record cannot be written (exit 2: the path given cannot be used).
    #[error("{0}")]
    RecordWrite(#[from] runtime::record::RecordWriteError),
    /// A planner process failed at start-up.
    #[error("{0}")]
    Planners(#[from] planners::PlannersError),
    /// The request cannot be served as asked (exit 2).
    #[error("{0}")]
    Usage(String),
    /// Something failed while running (exit 1).
    #[error("{0}")]
    Runtime(String),
}

impl MissionError {
    /// The process exit status: 1 for a failure while running, 2 for bad input.
    pub fn exit_code(&self) -> u8 {
        match self {
            Self::Runtime(_) => 1,
            Self::Planners(p) if p.is_runtime() => 1,
            _ => 2,
        }
    }

    /// A graph error of the robot file at `robot_path`, as a configuration error naming it.
    pub fn graph(robot_path: &Path, e: GraphError) -> Self {
        Self::Config(settings::ConfigError::Invalid {
            path: robot_path.to_path_buf(),
            key: e.key,
            reason: e.reason,
        })
    }
}
