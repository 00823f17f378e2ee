//! The configuration error: which file, which key, and why, in one line.

use std::path::PathBuf;

/// Why a configuration file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{}: cannot read file: {reason}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        reason: String,
    },
    /// The file is not valid TOML or does not match the schema (unknown key, wrong type).
    #[error("{}: {}{reason}", path.display(), key_prefix(key, *line))]
    Schema {
        /// The file.
        path: PathBuf,
        /// The dotted key, when known.
        key: Option<String>,
        /// The 1-based line, when known.
        line: Option<usize>,
        /// What is wrong.
        reason: String,
    },
    /// A value is out of its range.
    #[error("{}: key `{key}`: {reason}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The dotted key.
        key: String,
        /// What is wrong.
        reason: String,
    },
}

fn key_prefix(key: &Option<String>, line: Option<usize>) -> String {
    match (key, line) {
        (Some(k), Some(l)) => format!("line {l}: key `{k}`: "),
        (Some(k), None) => format!("key `{k}`: "),
        (None, Some(l)) => format!("line {l}: "),
        (None, None) => String::new(),
    }
}
