//! Finding the project's configuration files, and naming a run's services.

use std::path::{Path, PathBuf};

/// The iceoryx2 configuration: `$ONBOARD_IOX2_CONFIG`, else `config/iceoryx2.toml` (or
/// `iceoryx2.toml`) in the folder of `near` or any folder above it, else in the working
/// directory. `None` means the iceoryx2 defaults.
pub fn iceoryx2_config(near: &Path) -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("ONBOARD_IOX2_CONFIG") {
        return Some(PathBuf::from(p));
    }
    let start = std::fs::canonicalize(near)
        .ok()
        .and_then(|p| p.parent().map(Path::to_path_buf));
    let cwd = std::env::current_dir().ok();
    for base in start.iter().chain(cwd.iter()) {
        for dir in base.ancestors() {
            for candidate in [
                dir.join("iceoryx2.toml"),
                dir.join("config").join("iceoryx2.toml"),
            ] {
                if candidate.is_file() {
                    return Some(candidate);
                }
            }
        }
    }
    log::warn!(
        "no config/iceoryx2.toml found near {}; using iceoryx2 defaults",
        near.display()
    );
    None
}

/// A namespace for this run's services, unique on the machine.
pub fn run_namespace() -> String {
    let nanos = drivers::clock::monotonic_now();
    format!("run{}x{:x}", std::process::id(), nanos & 0xffff_ffff)
}
