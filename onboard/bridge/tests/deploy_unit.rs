//! `deploy/onboard-bridge.service`: it runs the shipped bridge file in the controller's
//! namespace, goes with the controller's unit, stops with SIGTERM and is not restarted after bad
//! input; systemd's own check where it is installed.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn unit_value<'a>(unit: &'a str, key: &str) -> Option<&'a str> {
    unit.lines()
        .find_map(|l| l.strip_prefix(&format!("{key}=")))
        .map(str::trim)
}

#[test]
fn the_bridge_unit_follows_the_controller_and_stops_with_sigterm() {
    let unit = std::fs::read_to_string(root().join("deploy/onboard-bridge.service")).expect("unit");
    let controller = std::fs::read_to_string(root().join("deploy/onboard.service")).expect("unit");
    for key in ["After", "BindsTo"] {
        let v = unit_value(&unit, key).unwrap_or_default();
        assert!(v.contains("onboard.service"), "{key}={v}");
    }
    assert_eq!(unit_value(&unit, "KillSignal"), Some("SIGTERM"));
    assert_eq!(unit_value(&unit, "Restart"), Some("on-failure"));
    // Exit status 2 is a bad bridge file: restarting cannot help.
    assert_eq!(unit_value(&unit, "RestartPreventExitStatus"), Some("2"));
    // Not part of the loop: no real-time grants.
    assert!(unit_value(&unit, "LimitRTPRIO").is_none());
    let exec = unit_value(&unit, "ExecStart").expect("ExecStart");
    assert!(exec.contains("onboard bridge "), "{exec}");
    // The controller's namespace, or the bridge would see none of its services.
    let ns = |e: &str| {
        e.split_whitespace()
            .skip_while(|w| *w != "--ns")
            .nth(1)
            .map(str::to_string)
    };
    let controller_exec = unit_value(&controller, "ExecStart").expect("ExecStart");
    assert_eq!(ns(exec), ns(controller_exec));
    assert!(ns(exec).is_some(), "{exec}");
    // The file it names is one the repository ships.
    let file = unit
        .lines()
        .find_map(|l| l.strip_prefix("Environment=ONBOARD_BRIDGE="))
        .expect("ONBOARD_BRIDGE");
    let name = Path::new(file).file_name().expect("a file name");
    assert!(root().join("config/bridge").join(name).is_file(), "{file}");
    if let Ok(out) = Command::new("systemd-analyze")
        .arg("verify")
        .arg(root().join("deploy/onboard-bridge.service"))
        .output()
    {
        let text = String::from_utf8_lossy(&out.stderr);
        for line in text.lines() {
            assert!(
                line.contains("is not executable") || line.contains("No such file"),
                "systemd-analyze: {line}"
            );
        }
    } else {
        eprintln!("systemd-analyze not installed: the unit's syntax check skipped");
    }
}
