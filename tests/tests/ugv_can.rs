//! The drive base over CANopen: the `ugv_can` mission (the demo yard with the real tracked-base
//! driver commanding simulated CiA 402 drives on the simulated bus), its record and replay,
//! the fault scripts (bus-off in the middle of a motion, an over-current EMCY, corrupted
//! frames), and `onboard run` against the simulated bus in another process.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use mission_tests::{last_json, onboard, root, run, scratch, stderr};

fn num(v: &serde_json::Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} missing in {v}"))
}

#[test]
fn ugv_can_crosses_the_yard_with_the_bus_figures_in_its_report() {
    let rec = scratch("ugv_can.bin");
    let out = run(&[
        "sim",
        "config/missions/ugv_can.toml",
        "--json",
        "--record",
        rec.to_str().expect("utf-8"),
    ]);
    let v = last_json(&out);
    // The goal is reached through the real driver and the simulated drives. Success (no
    // collision) is not asserted: with the true slip 1 % above the robot file's prior the dead
    // reckoning is biased and the robot grazes an obstacle on some seeds (README: ugv_can
    // against demo, measured over 20 seeds).
    assert_eq!(v["reached_goal"], true, "{v}\n{}", stderr(&out));
    assert!(!stderr(&out).contains("panicked"));
    assert_eq!(num(&v, "alloc_per_cycle_max"), 0.0);
    let can = &v["can"];
    assert_eq!(num(can, "bit_rate"), 1e6, "{can}");
    // Two drives at 100 Hz: ~6 frames per cycle, a few percent of 1 Mbit/s.
    let load = num(can, "bus_load_mean");
    assert!(load > 0.01 && load < 0.2, "{load}");
    assert!(num(can, "latency_p99_us") > 0.0);
    assert_eq!(num(can, "faults_total"), 0.0, "{can}");

    // Lock-step and seeded: a second run records the same bytes (the CAN frames the driver
    // read, `base.frames`, included).
    let rec2 = scratch("ugv_can2.bin");
    let out2 = run(&[
        "sim",
        "config/missions/ugv_can.toml",
        "--json",
        "--record",
        rec2.to_str().expect("utf-8"),
    ]);
    assert_eq!(out2.status.code(), out.status.code());
    let (a, b) = (
        std::fs::read(&rec).expect("a"),
        std::fs::read(&rec2).expect("b"),
    );
    assert!(
        a.len() > 100_000 && a == b,
        "two runs recorded different inputs"
    );

    // The base's slots feed the tasks again: replay is bit-identical.
    let out = run(&["replay", rec.to_str().expect("utf-8"), "--json"]);
    let r = last_json(&out);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(r["identical"], true, "{r}");
}

/// A fault mission: detected and named, both tracks stopped within 2 cycles, recovered, the
/// safe state's reason by name, nothing allocated, nothing panicked, the goal still reached.
fn fault_mission(file: &str, fault: &str, reason: &str) -> serde_json::Value {
    let out = run(&["sim", file, "--json"]);
    let v = last_json(&out);
    let can = &v["can"];
    assert!(
        num(&can["faults"], fault) >= 1.0,
        "{fault} not detected: {can}"
    );
    assert!(num(can, "detect_to_stop_cycles_max") <= 2.0, "{can}");
    assert!(num(can, "recoveries") >= 1.0, "{can}");
    assert!(can["latched"].is_null(), "{can}");
    assert_eq!(num(&v, "alloc_per_cycle_max"), 0.0);
    let reasons: Vec<&str> = v["safe_state"]["reasons"]
        .as_array()
        .expect("reasons")
        .iter()
        .filter_map(|r| r.as_str())
        .collect();
    assert!(reasons.contains(&reason), "{reasons:?}");
    assert!(!stderr(&out).contains("panicked"), "{}", stderr(&out));
    assert_eq!(v["reached_goal"], true, "{v}\n{}", stderr(&out));
    v
}

#[test]
fn bus_off_in_the_middle_of_a_motion_is_survived() {
    let v = fault_mission(
        "tests/missions/ugv_can_bus_off.toml",
        "bus_off",
        "device link lost",
    );
    assert!(num(&v["can"], "bus_offs") >= 1.0);
}

#[test]
fn an_over_current_emcy_is_survived() {
    fault_mission(
        "tests/missions/ugv_can_over_current.toml",
        "over_current",
        "drive fault",
    );
}

#[test]
fn corrupted_frames_are_counted_and_survived() {
    let v = fault_mission(
        "tests/missions/ugv_can_corrupt.toml",
        "bus_errors",
        "bus errors",
    );
    assert!(num(&v["can"], "corrupted_frames") > 0.0);
    assert!(num(&v["can"], "bus_errors_seen") > 0.0);
}

/// `onboard run` through the production path: the world process runs the simulated bus and
/// drives in real time; `onboard run` opens the bus over iceoryx2, brings both drives to
/// operation enabled, runs the robot's graph with a planner on a mission's map, the base
/// moves; SIGTERM: quick stop, both drives end switch on disabled, exit 0.
#[test]
fn onboard_run_drives_the_simulated_bus_in_another_process_and_stops_safely_on_sigterm() {
    let ns = format!("canrun{}", std::process::id());
    let robot = "tests/robots/ugv_can_hil.toml";
    let world = Command::new(onboard())
        .args(["can-world", robot, "--ns", &ns, "--json"])
        .current_dir(root())
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("world starts");
    std::thread::sleep(Duration::from_millis(500));
    let controller = Command::new(onboard())
        .args([
            "run",
            robot,
            "--mission",
            "tests/missions/can_hil.toml",
            "--ns",
            &ns,
            "--json",
        ])
        .current_dir(root())
        .env("RUST_LOG", "info")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("onboard run starts");
    // Let it bring the drives up and drive for a while.
    std::thread::sleep(Duration::from_secs(6));
    signal(controller.id(), "TERM");
    let t0 = Instant::now();
    let out = controller.wait_with_output().expect("onboard run ends");
    let took = t0.elapsed();
    signal(world.id(), "TERM");
    let world_out = world.wait_with_output().expect("world ends");
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(took < Duration::from_secs(3), "stopped after {took:?}");
    let v = last_json(&out);
    assert!(num(&v, "bring_up_cycles") > 0.0, "{v}");
    // Start-up to the first cycle is reported (a figure, not a timed assertion: it includes
    // the 6 s run's bring-up, so it is below the run's length).
    let start_up = num(&v, "start_up_ms");
    assert!(start_up > 0.0 && start_up < 6000.0, "{v}");
    eprintln!("onboard run: first cycle {start_up:.0} ms after start");
    assert!(
        num(&v, "odometry_distance_m") > 0.3,
        "the base moved: {v}\n{err}"
    );
    assert_eq!(v["safe_state_confirmed"], true, "{v}\n{err}");
    assert_eq!(v["interrupted"], true);
    let w = last_json(&world_out);
    for d in w["drives"].as_array().expect("drives") {
        assert_eq!(d["state"], "SwitchOnDisabled", "{w}");
        assert!(
            d["sprocket_radps"].as_f64().expect("speed").abs() < 1e-3,
            "{w}"
        );
        assert!(d["sprocket_rad"].as_f64().expect("travel") > 1.0, "{w}");
    }
}

#[test]
fn onboard_run_names_a_drive_that_does_not_come_up() {
    // No world process on this namespace: nothing answers on the bus.
    let out = run(&[
        "run",
        "tests/robots/ugv_can_hil.toml",
        "--ns",
        &format!("nobus{}", std::process::id()),
    ]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("track drive (node"), "{err}");
}

/// Sends `sig` to the child `pid` we started, by its id.
fn signal(pid: u32, sig: &str) {
    let status = Command::new("kill")
        .args([format!("-{sig}"), pid.to_string()])
        .status()
        .expect("kill runs");
    assert!(status.success());
}
