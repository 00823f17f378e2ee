//! Why a planner process could not start or finish its job.

use std::path::{Path, PathBuf};

/// A planner process's error.
#[derive(Debug, thiserror::Error)]
pub enum PlannersError {
    /// The mission or robot file is missing or wrong.
    #[error("{0}")]
    Config(#[from] settings::ConfigError),
    /// The mission lacks what this planner needs, or asks for what it cannot plan.
    #[error("{}: key `{key}`: {reason}", path.display())]
    Mission {
        /// The mission file.
        path: PathBuf,
        /// The dotted key at fault.
        key: String,
        /// What is wrong.
        reason: String,
    },
    /// The planner cannot be built for the mission (its terrain, its radio map).
    #[error("{}: the {planner} cannot be built: {reason}", path.display())]
    Build {
        /// The mission file.
        path: PathBuf,
        /// Which planner.
        planner: &'static str,
        /// Why.
        reason: String,
    },
    /// iceoryx2 set-up failed.
    #[error("{0}")]
    Ipc(#[from] ipc::IpcError),
    /// The radio planner's dump could not be written.
    #[error("{}: cannot write the radio planner's dump: {source}", dir.display())]
    Dump {
        /// The dump folder.
        dir: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
}

impl PlannersError {
    /// The mission at `path` is wrong at `key` for `reason`.
    pub fn mission(path: &Path, key: &str, reason: impl Into<String>) -> Self {
        Self::Mission {
            path: path.to_path_buf(),
            key: key.into(),
            reason: reason.into(),
        }
    }

    /// True when something failed while running (exit status 1); every other error is bad
    /// input, a file or the iceoryx2 set-up (exit status 2).
    pub fn is_runtime(&self) -> bool {
        matches!(self, Self::Dump { .. })
    }
}
