//! The command's errors and their exit codes.

/// Why a command could not do its job.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// A configuration file is missing or wrong (exit 2).
    #[error("{0}")]
    Config(#[from] settings::ConfigError),
    /// A record is unreadable (exit 2).
    #[error("{0}")]
    Record(#[from] controller::record::RecordError),
    /// iceoryx2 set-up failed (exit 2).
    #[error("{0}")]
    Ipc(#[from] ipc::IpcError),
    /// A planner process could not start (exit 2) or failed while running (exit 1).
    #[error("{0}")]
    Planners(#[from] planners::PlannersError),
    /// The request cannot be served as asked (exit 2).
    #[error("{0}")]
    Usage(String),
    /// Something failed while running (exit 1).
    #[error("{0}")]
    Runtime(String),
}

impl CliError {
    /// The process exit status.
    pub fn exit_code(&self) -> u8 {
        match self {
            Self::Runtime(_) => 1,
            Self::Planners(e) if e.is_runtime() => 1,
            _ => 2,
        }
    }
}

/// The exit status of a run that did its job (0) or did not (1); 2 is kept for bad input.
pub fn outcome(success: bool) -> std::process::ExitCode {
    if success {
        std::process::ExitCode::SUCCESS
    } else {
        std::process::ExitCode::from(1)
    }
}
