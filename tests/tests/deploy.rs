//! The deployment files (`deploy/`): the controller's systemd unit grants what the real robot
//! file's `[realtime]` asks for and stops the loop with the signal that brings its safe state;
//! the bridge's unit runs a shipped bridge file in the controller's namespace and goes with the
//! controller's unit; the readiness script checks the computer, reads a faked `/sys` right, and
//! ends with one JSON object whose `ready` matches its exit status.

use std::path::Path;
use std::process::Command;

use mission_tests::{root, scratch};

fn unit_value<'a>(unit: &'a str, key: &str) -> Option<&'a str> {
    unit.lines()
        .find_map(|l| l.strip_prefix(&format!("{key}=")))
        .map(str::trim)
}

#[test]
fn the_unit_grants_what_the_real_robot_file_asks_and_stops_with_sigterm() {
    let unit = std::fs::read_to_string(root().join("deploy/onboard.service")).expect("unit");
    let robot = std::fs::read_to_string(root().join("config/robots/ugv_real.toml")).expect("robot");
    let robot: toml::Table = robot.parse().expect("toml");
    let rt = robot["realtime"].as_table().expect("[realtime]");
    let priority = rt["priority"].as_integer().expect("priority");
    let cpu = rt["cpu"].as_integer().expect("cpu");
    let rtprio: i64 = unit_value(&unit, "LimitRTPRIO")
        .expect("LimitRTPRIO")
        .parse()
        .expect("a number");
    assert!(
        rtprio >= priority,
        "LimitRTPRIO {rtprio} < priority {priority}"
    );
    assert_eq!(unit_value(&unit, "LimitMEMLOCK"), Some("infinity"));
    assert_eq!(
        unit_value(&unit, "CPUAffinity"),
        Some(cpu.to_string().as_str())
    );
    assert_eq!(unit_value(&unit, "KillSignal"), Some("SIGTERM"));
    assert_eq!(unit_value(&unit, "Restart"), Some("on-failure"));
    // Exit status 2 is bad input: restarting cannot help.
    assert_eq!(unit_value(&unit, "RestartPreventExitStatus"), Some("2"));
    let exec = unit_value(&unit, "ExecStart").expect("ExecStart");
    assert!(exec.contains("onboard run "), "{exec}");
    systemd_verify(&root().join("deploy/onboard.service"));
}

/// systemd's own check of a unit where it is installed (it may complain of the missing binary
/// only).
fn systemd_verify(unit: &Path) {
    let Ok(out) = Command::new("systemd-analyze")
        .arg("verify")
        .arg(unit)
        .output()
    else {
        eprintln!("systemd-analyze not installed: the unit's syntax check skipped");
        return;
    };
    let text = String::from_utf8_lossy(&out.stderr);
    for line in text.lines() {
        assert!(
            line.contains("is not executable") || line.contains("No such file"),
            "systemd-analyze: {line}"
        );
    }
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
    assert!(ns(exec).is_some(), "{exec}");
    assert_eq!(ns(exec), ns(controller_exec));
    // The file it names is one the repository ships.
    let file = unit
        .lines()
        .find_map(|l| l.strip_prefix("Environment=ONBOARD_BRIDGE="))
        .expect("ONBOARD_BRIDGE");
    let name = Path::new(file).file_name().expect("a file name");
    assert!(root().join("config/bridge").join(name).is_file(), "{file}");
    systemd_verify(&root().join("deploy/onboard-bridge.service"));
}

fn readiness(sys: Option<&std::path::Path>) -> (Option<i32>, String, serde_json::Value) {
    let mut c = Command::new("bash");
    c.arg(root().join("deploy/rt_readiness.sh"));
    if let Some(s) = sys {
        c.env("RT_READINESS_SYS", s);
    }
    let out = c.output().expect("bash runs");
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    let last = text.lines().last().unwrap_or("").to_string();
    let v: serde_json::Value = serde_json::from_str(&last).expect("a JSON object last");
    (out.status.code(), text, v)
}

#[test]
fn the_readiness_script_reports_this_computer_as_json_and_exits_by_it() {
    let (code, text, v) = readiness(None);
    for key in [
        "preempt_rt",
        "isolated_cpus",
        "governors",
        "pm_qos",
        "ready",
    ] {
        assert!(v.get(key).is_some(), "{key} missing: {v}");
    }
    assert_eq!(v["cyclictest"], serde_json::Value::Null, "not asked for");
    assert_eq!(code == Some(0), v["ready"] == true, "{text}");
    assert!(
        text.lines()
            .filter(|l| l.starts_with("ok ") || l.starts_with("WARN "))
            .count()
            >= 5
    );
}

#[test]
fn the_readiness_script_reads_a_real_time_kernel_and_isolated_cpus() {
    let sys = scratch("fake_sys");
    let cpu0 = sys.join("devices/system/cpu/cpu0/cpufreq");
    std::fs::create_dir_all(&cpu0).expect("dirs");
    std::fs::create_dir_all(sys.join("kernel")).expect("dirs");
    std::fs::write(sys.join("kernel/realtime"), "1\n").expect("write");
    std::fs::write(sys.join("devices/system/cpu/isolated"), "1\n").expect("write");
    std::fs::write(cpu0.join("scaling_governor"), "performance\n").expect("write");
    let (_, text, v) = readiness(Some(&sys));
    assert_eq!(v["preempt_rt"], true, "{text}");
    assert_eq!(v["isolated_cpus"], "1", "{text}");
    assert!(text.contains("ok    governor: performance x1"), "{text}");
    std::fs::write(cpu0.join("scaling_governor"), "powersave\n").expect("write");
    let (code, text, v) = readiness(Some(&sys));
    assert!(text.contains("WARN  governor"), "{text}");
    assert_eq!(
        (code, &v["ready"]),
        (Some(1), &serde_json::Value::Bool(false))
    );
}
