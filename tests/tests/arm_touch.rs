//! The arm's touch through the `onboard` command: a short randomised evaluation meets the
//! issue's targets without allocating, the scripted faults are each named and bring the safe
//! state within 2 cycles and recover, a record replays bit for bit, and a sensor layout that
//! does not fit a CAN frame is refused naming its key.

use mission_tests::{last_json, root, run, scratch, stderr};

fn num(v: &serde_json::Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} missing in {v}"))
}

#[test]
fn a_short_evaluation_touches_and_holds_the_force_without_allocating() {
    let out = run(&["sim", "tests/missions/arm_touch_short.toml", "--json"]);
    let v = last_json(&out);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(v["success"], true, "{v}");
    assert_eq!(num(&v, "alloc_per_cycle_max"), 0.0);
    let runs = v["runs"].as_array().expect("runs");
    assert_eq!(runs.len(), 4);
    for r in runs {
        assert_eq!(r["contact"], true, "{r}");
        assert_eq!(r["holding"], true, "{r}");
        // The targets, per run.
        assert!(num(r, "settling_time_s") <= 0.3, "{r}");
        assert!(num(r, "force_error_max_n") <= 0.5, "{r}");
        assert!(num(r, "position_error_max_m") <= 0.002, "{r}");
        assert!(
            num(r, "bus_load_mean") > 0.2 && num(r, "bus_load_mean") < 0.7,
            "{r}"
        );
        // The stiffness was estimated, not known: the estimate is near the truth.
        let (k, est) = (num(r, "stiffness_npm"), num(r, "stiffness_estimate_npm"));
        assert!((est - k).abs() < 0.2 * k, "{k} {est}");
    }
    // Different seeds drew different surfaces.
    assert_ne!(runs[0]["stiffness_npm"], runs[1]["stiffness_npm"]);
}

#[test]
fn each_fault_is_named_brings_the_safe_state_and_recovers() {
    let rec = scratch("arm_faults.rec");
    let out = run(&[
        "sim",
        "config/missions/arm_touch_faults.toml",
        "--json",
        "--record",
        rec.to_str().expect("utf-8"),
    ]);
    let v = last_json(&out);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(num(&v, "alloc_per_cycle_max"), 0.0);
    let run0 = &v["runs"][0];
    let faults = run0["faults"].as_array().expect("faults");
    let names: Vec<&str> = faults
        .iter()
        .map(|f| f["reason"].as_str().unwrap_or(""))
        .collect();
    assert_eq!(
        names,
        ["arm joint lost", "force sensor lost", "arm bus errors"]
    );
    for f in faults {
        assert!(f["detected_at_s"].is_number(), "{f}");
        assert!(num(f, "cycles_to_safe") <= 2.0, "{f}");
        assert!(f["recovered_at_s"].is_number(), "{f}");
    }
    let reasons = run0["safe_state"]["reasons"].as_array().expect("reasons");
    assert!(reasons.iter().any(|r| r == "arm joint lost"), "{run0}");
    let out = run(&["replay", rec.to_str().expect("utf-8"), "--json"]);
    let r = last_json(&out);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(r["identical"], true, "{r}");
}

#[test]
fn a_sensor_layout_beyond_the_frame_is_refused_naming_the_key() {
    let robot = std::fs::read_to_string(root().join("config/robots/arm.toml")).expect("robot");
    let bad = robot.replace(
        "{ offset = 6, len = 2, endian = \"big\", signed = true }",
        "{ offset = 7, len = 2, endian = \"big\", signed = true }",
    );
    assert_ne!(bad, robot);
    let robot_path = scratch("bad_arm.toml");
    std::fs::write(&robot_path, bad).expect("write");
    let mission = std::fs::read_to_string(root().join("tests/missions/arm_touch_short.toml"))
        .expect("mission")
        .replace(
            "robot = \"../../config/robots/arm.toml\"",
            &format!("robot = {:?}", robot_path.to_str().expect("utf-8")),
        );
    let mission_path = scratch("bad_arm_mission.toml");
    std::fs::write(&mission_path, mission).expect("write");
    let out = run(&["sim", mission_path.to_str().expect("utf-8")]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let e = stderr(&out);
    assert!(
        e.contains("force_sensor.frame.force[2]") && e.contains("beyond the 8 bytes"),
        "{e}"
    );
}
