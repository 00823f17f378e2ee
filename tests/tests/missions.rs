//! Whole missions through the `onboard` command against sim_hal, asserting the mission figures.

use mission_tests::{last_json, run, scratch, stderr};

fn ok(v: &serde_json::Value, key: &str) -> bool {
    v[key]
        .as_bool()
        .unwrap_or_else(|| panic!("{key} missing in {v}"))
}

fn num(v: &serde_json::Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} missing in {v}"))
}

#[test]
fn demo_mission_reaches_the_goal_without_collision_or_allocation() {
    let out = run(&["sim", "config/missions/demo.toml", "--json"]);
    let v = last_json(&out);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(ok(&v, "success") && ok(&v, "reached_goal"), "{v}");
    assert_eq!(num(&v, "collisions"), 0.0);
    assert_eq!(num(&v, "alloc_per_cycle_max"), 0.0);
    assert!(num(&v, "min_clearance_m") > 0.0);
    assert!(num(&v, "cycles") > 1000.0);
    // The debris event changes the map under the first path: the planner must have replanned.
    assert!(num(&v, "plans_received") >= 2.0, "{v}");
    for key in ["sim_time_s", "wall_time_s", "deadline_misses"] {
        assert!(v[key].is_number(), "{key} missing");
    }
}

#[test]
fn same_seed_gives_the_same_record_and_replay_is_bit_identical() {
    let a = scratch("a.bin");
    let b = scratch("b.bin");
    for p in [&a, &b] {
        let out = run(&[
            "sim",
            "config/missions/demo.toml",
            "--json",
            "--record",
            p.to_str().expect("utf-8"),
        ]);
        assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
        assert_eq!(last_json(&out)["record"]["dropped"], 0);
    }
    let (ra, rb) = (std::fs::read(&a).expect("a"), std::fs::read(&b).expect("b"));
    assert!(ra.len() > 10_000);
    assert!(
        ra == rb,
        "two runs with the same seed recorded different inputs or outputs"
    );

    let out = run(&["replay", a.to_str().expect("utf-8"), "--json"]);
    let v = last_json(&out);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(v["identical"], true, "{v}");
    assert!(num(&v, "cycles") > 1000.0);

    // A flipped bit in the last frame is found by its checksum and named (exit 2); a cut-off
    // file still replays its start. (An output that differs under a valid checksum is found at
    // its cycle and slot: the runtime's record tests.)
    let mut tampered = ra.clone();
    let n = tampered.len();
    tampered[n - 30] ^= 0x40;
    std::fs::write(&b, &tampered).expect("write");
    let out = run(&["replay", b.to_str().expect("utf-8"), "--json"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let e = stderr(&out);
    assert!(e.contains("checksum") && e.contains("byte"), "{e}");

    std::fs::write(&b, &ra[..ra.len() - 7]).expect("write");
    let v = last_json(&run(&["replay", b.to_str().expect("utf-8"), "--json"]));
    assert!(v["truncated"].is_string(), "{v}");
    assert_eq!(v["identical"], true);

    std::fs::write(&b, b"not a record").expect("write");
    let out = run(&["replay", b.to_str().expect("utf-8"), "--json"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("not an onboard record"),
        "{}",
        stderr(&out)
    );
    for p in [a, b] {
        let _ = std::fs::remove_file(p);
    }
}

#[test]
fn bad_mission_files_exit_2_with_one_clear_line() {
    let cases = [
        (
            "tests/missions/bad_unknown_key.toml",
            "key `speed`: unknown field `speed`",
        ),
        (
            "tests/missions/bad_wrong_type.toml",
            "key `seed`: invalid type: string \"lucky\", expected u64",
        ),
        ("tests/missions/no_such_mission.toml", "cannot read file"),
    ];
    for (file, expected) in cases {
        let out = run(&["sim", file, "--json"]);
        assert_eq!(out.status.code(), Some(2), "{file}");
        let err = stderr(&out);
        let lines: Vec<&str> = err.lines().collect();
        assert_eq!(lines.len(), 1, "{file}: {err}");
        assert!(lines[0].starts_with(&format!("error: {file}: ")), "{err}");
        assert!(lines[0].contains(expected), "{file}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn killed_planner_stops_the_base_and_the_mission_resumes_when_it_returns() {
    let out = run(&["sim", "tests/missions/planner_outage.toml", "--json"]);
    let v = last_json(&out);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(ok(&v, "success"), "{v}");
    assert_eq!(num(&v, "planner_restarts"), 1.0);
    let safe = &v["safe_state"];
    assert!(safe["entries"].as_u64() >= Some(1), "{v}");
    let planner_lost = 1 << 1; // ipc::safe_reason::PLANNER_LOST
    assert_ne!(
        safe["reasons_seen"].as_u64().unwrap_or(0) & planner_lost,
        0,
        "{v}"
    );
    // 4 s of outage less the 0.5 s timeout, give or take the re-handshake.
    let t = safe["time_s"].as_f64().unwrap_or(0.0);
    assert!((3.0..5.0).contains(&t), "safe state lasted {t} s");
    assert_eq!(num(&v, "alloc_per_cycle_max"), 0.0);
}

#[test]
fn odometry_dropout_enters_the_safe_state_and_recovers() {
    let out = run(&["sim", "tests/missions/odometry_dropout.toml", "--json"]);
    let v = last_json(&out);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(ok(&v, "success"), "{v}");
    let odometry = 1; // ipc::safe_reason::ODOMETRY
    assert_ne!(
        v["safe_state"]["reasons_seen"].as_u64().unwrap_or(0) & odometry,
        0,
        "{v}"
    );
    let t = v["safe_state"]["time_s"].as_f64().unwrap_or(0.0);
    assert!((0.5..1.5).contains(&t), "safe state lasted {t} s");
}

#[test]
fn hardware_in_the_loop_mission_succeeds_in_real_time() {
    let out = run(&["hil", "tests/missions/short_hil.toml", "--json"]);
    let v = last_json(&out);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(ok(&v, "success"), "{v}");
    assert_eq!(v["mode"], "hil");
    assert_eq!(num(&v, "alloc_per_cycle_max"), 0.0);
    // Real time: the wall clock and the mission clock agree.
    let (sim, wall) = (num(&v, "sim_time_s"), num(&v, "wall_time_s"));
    assert!(wall >= sim * 0.95, "sim {sim} s in {wall} s wall");
}

#[test]
fn timing_run_reports_its_figures_and_never_allocates() {
    let out = run(&["timing", "--rate", "500", "--seconds", "1", "--json"]);
    let v = last_json(&out);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(num(&v, "cycles"), 500.0);
    assert_eq!(num(&v, "alloc_per_cycle_max"), 0.0);
    for k in ["p50", "p99", "p999", "max"] {
        assert!(v["jitter_us"][k].is_number(), "jitter {k}");
    }
    for k in ["p50", "p99", "max"] {
        assert!(v["compute_us"][k].is_number(), "compute {k}");
    }
    assert!(v["deadline_misses"].is_number());
}

#[test]
fn real_backend_names_the_device_without_a_driver() {
    let out = run(&["run", "config/robots/ugv_real.toml"]);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(
        err.contains("devices.drive_base") && err.contains("no real driver"),
        "{err}"
    );
    let out = run(&["run", "config/robots/ugv.toml"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("backend = \"sim\""));
}

#[test]
fn goals_are_visited_in_order_and_a_blocked_goal_holds_the_base() {
    let out = run(&["sim", "tests/missions/two_goals.toml", "--json"]);
    let v = last_json(&out);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(num(&v, "goals_reached"), 2.0, "{v}");
    assert!(
        num(&v, "plans_received") >= 2.0,
        "one plan per goal at least: {v}"
    );

    // A goal inside an inflated obstacle: the planner says so, the base never moves, the
    // mission fails (exit 1) rather than hanging or crashing.
    let out = run(&["sim", "tests/missions/goal_blocked.toml", "--json"]);
    let v = last_json(&out);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert_eq!(v["success"], false);
    assert!(num(&v, "path_length_m") < 0.05, "{v}");
    let no_path = 1 << 3; // ipc::safe_reason::NO_PATH
    assert_ne!(
        v["safe_state"]["reasons_seen"].as_u64().unwrap_or(0) & no_path,
        0,
        "{v}"
    );
}

#[test]
fn every_goal_of_a_long_mission_is_visited() {
    let out = run(&["sim", "tests/missions/twenty_goals.toml", "--json"]);
    let v = last_json(&out);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(num(&v, "goals_reached"), 20.0, "{v}");
    assert!(ok(&v, "reached_goal"), "{v}");
}
