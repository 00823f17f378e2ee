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

/// Where a mission writes its pictures and logs: `--out` (the user's folder, created if need
/// be), or a new folder per run under `runs/` named after the mission.
pub fn out_dir(out: Option<&Path>, mission: &str) -> Result<PathBuf, crate::error::MissionError> {
    use crate::error::MissionError;
    match out {
        Some(dir) => {
            std::fs::create_dir_all(dir).map_err(|e| {
                MissionError::Usage(format!("{}: cannot create: {e}", dir.display()))
            })?;
            Ok(dir.to_path_buf())
        }
        None => new_run_dir(Path::new("runs"), mission)
            .map_err(|e| MissionError::Usage(format!("runs/{mission}: cannot create: {e}"))),
    }
}

/// A new folder for a run's files under `root`: `root/NAME`, or `root/NAME-2`, `root/NAME-3`, …
/// when an earlier run has it, so two runs of one mission never overwrite each other. The folder
/// is created here (atomically: two runs started at once get different folders).
pub fn new_run_dir(root: &Path, name: &str) -> std::io::Result<PathBuf> {
    std::fs::create_dir_all(root)?;
    for n in 1u32.. {
        let dir = if n == 1 {
            root.join(name)
        } else {
            root.join(format!("{name}-{n}"))
        };
        match std::fs::create_dir(&dir) {
            Ok(()) => return Ok(dir),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
    unreachable!("u32 suffixes exhausted")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_runs_of_one_mission_get_two_folders() {
        let root = std::env::temp_dir().join(format!("runs-test-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let a = new_run_dir(&root, "m").expect("folder");
        let b = new_run_dir(&root, "m").expect("folder");
        let c = new_run_dir(&root, "m").expect("folder");
        assert_eq!(a, root.join("m"));
        assert_eq!(b, root.join("m-2"));
        assert_eq!(c, root.join("m-3"));
        std::fs::remove_dir_all(&root).expect("removed");
    }
}
