//! The task graph of a robot file, checked before anything runs: every error is exit 2 and one
//! line naming the robot file and the key (a circle of tasks: the runtime's graph tests, as no
//! two UGV task kinds can read each other); options a mission kind cannot honour are refused.

use mission_tests::{root, run, scratch, stderr};

/// A demo mission whose robot is ugv.toml with `from` replaced by `to`.
fn with_robot(name: &str, from: &str, to: &str) -> std::path::PathBuf {
    let robot = std::fs::read_to_string(root().join("config/robots/ugv.toml")).expect("robot");
    assert!(robot.contains(from), "{from:?} not in ugv.toml");
    let robot_path = scratch(&format!("{name}-robot.toml"));
    std::fs::write(&robot_path, robot.replace(from, to)).expect("write robot");
    let mission = std::fs::read_to_string(root().join("config/missions/demo.toml")).expect("demo");
    let mission = mission.replace(
        "robot = \"../robots/ugv.toml\"",
        &format!("robot = {:?}", robot_path.display().to_string()),
    );
    let p = scratch(&format!("{name}-mission.toml"));
    std::fs::write(&p, mission).expect("write mission");
    p
}

fn refused(name: &str, from: &str, to: &str, key: &str, reason: &str) {
    let p = with_robot(name, from, to);
    let out = run(&["sim", p.to_str().expect("utf-8"), "--json"]);
    let e = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{name}: {e}");
    let lines: Vec<&str> = e.lines().filter(|l| l.starts_with("error:")).collect();
    assert_eq!(lines.len(), 1, "{name}: {e}");
    assert!(
        lines[0].contains("-robot.toml") && lines[0].contains(&format!("`{key}`")),
        "{name}: {e}"
    );
    assert!(lines[0].contains(reason), "{name}: {e}");
    assert!(!e.contains("panicked"), "{e}");
}

#[test]
fn a_bad_graph_is_refused_naming_the_key() {
    refused(
        "unknown-kind",
        "kind = \"path_follower\"",
        "kind = \"path_folower\"",
        "graph.tasks.path_follower.kind",
        "unknown task kind",
    );
    refused(
        "missing-producer",
        "plan = \"plan_client.plan\"",
        "plan = \"planner.plan\"",
        "graph.tasks.path_follower.inputs.plan",
        "is not a slot",
    );
    refused(
        "no-such-port",
        "plan = \"plan_client.plan\"",
        "plan = \"plan_client.route\"",
        "graph.tasks.path_follower.inputs.plan",
        "no producer",
    );
    refused(
        "type-mismatch",
        "plan = \"plan_client.plan\"",
        "plan = \"plan_client.status\"",
        "graph.tasks.path_follower.inputs.plan",
        "type mismatch",
    );
    refused(
        "extra-input",
        "inputs = { odometry = \"base.odometry\" }",
        "inputs = { odometry = \"base.odometry\", x = \"safety.command\" }",
        "graph.tasks.state_estimator.inputs.x",
        "no such input",
    );
    refused(
        "budget",
        "budget_us = 300",
        "budget_us = 30000",
        "graph.tasks.radio.budget_us",
        "over the 10000 µs control period",
    );
    refused(
        "unknown-service",
        "service = \"doa\"",
        "service = \"doa2\"",
        "graph.publish[4].service",
        "no service \"doa2\"",
    );
    refused(
        "bad-section",
        "config = { lookahead_m = 0.8 }",
        "config = { lookahead_m = -0.8 }",
        "graph.tasks.path_follower.config.lookahead_m",
        "must be between 0.01 and 20",
    );
    refused(
        "unknown-device",
        "kind = \"drive_base\"",
        "kind = \"tracks\"",
        "graph.devices.base.kind",
        "no device of kind \"tracks\"",
    );
}

#[test]
fn options_a_mission_cannot_honour_are_refused_before_it_runs() {
    let out = run(&["sim", "config/missions/demo.toml", "--out", "/tmp/x"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("--out"), "{}", stderr(&out));
    // A picture that cannot be written is found at once, not after the mission.
    let start = std::time::Instant::now();
    let out = run(&[
        "sim",
        "config/missions/demo.toml",
        "--svg",
        "/no/such/dir/p.svg",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("/no/such/dir/p.svg"),
        "{}",
        stderr(&out)
    );
    let out = run(&["sim", "config/missions/demo.toml", "--svg", "/tmp/p.jpeg"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(start.elapsed().as_secs() < 30);
    let out = run(&["hil", "config/missions/formation_carry.toml"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("ugv_navigation"), "{}", stderr(&out));
}
