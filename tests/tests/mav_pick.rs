//! Aerial picking through the `onboard` command: short trial sets deliver without allocating,
//! through the real MAVLink 2 driver (setpoints at the robot file's rate) and the real EPM
//! driver (the board accounts its pulses); the moving case runs with and without the tracker on
//! the same seeds; a record of a trial replays bit for bit; a mission without its section, or a
//! robot without a camera, is refused naming the key.

use mission_tests::{last_json, root, run, scratch, stderr};

fn num(v: &serde_json::Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} missing in {v}"))
}

#[test]
fn short_static_trials_deliver_through_the_real_drivers_without_allocating() {
    let rec = scratch("pick_short.rec");
    let out = run(&[
        "sim",
        "tests/missions/pick_short.toml",
        "--json",
        "--record",
        rec.to_str().expect("utf-8"),
    ]);
    let v = last_json(&out);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(v["success"], true, "{v}");
    assert_eq!(num(&v, "alloc_per_cycle_max"), 0.0);
    let t = &v["tracked"];
    assert_eq!(num(t, "trials"), 3.0);
    assert_eq!(num(t, "successes"), 3.0, "{t}");
    assert!(num(t, "pick_attempts") >= 3.0);
    // The at least 20 Hz; the robot file asks for 50.
    assert!(num(t, "setpoint_rate_min_hz") >= 45.0, "{t}");
    // The reference's 0.8 mWh a switch, from the simulated board's own accounting.
    let e = num(t, "energy_per_switch_mwh");
    assert!((0.3..1.5).contains(&e), "{e}");
    for r in t["runs"].as_array().expect("runs") {
        assert!(num(r, "frames_with_object") > 0.5 * num(r, "frames"), "{r}");
        assert_eq!(num(r, "bad_datagrams"), 0.0, "{r}");
        let offsets = r["grip_offsets_m"].as_array().expect("offsets");
        // The grip that held was inside the flat plate's table III cut-off.
        assert!(
            offsets.iter().any(|o| o.as_f64().is_some_and(|x| x < 0.03)),
            "{r}"
        );
    }
    let out = run(&["replay", rec.to_str().expect("utf-8"), "--json"]);
    let r = last_json(&out);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(r["identical"], true, "{r}");
}

#[test]
fn the_moving_case_runs_with_and_without_the_tracker_on_the_same_seeds() {
    let out = run(&["sim", "tests/missions/pick_moving_short.toml", "--json"]);
    let v = last_json(&out);
    assert_eq!(num(&v, "alloc_per_cycle_max"), 0.0, "{}", stderr(&out));
    let (a, b) = (&v["tracked"], &v["without_tracking"]);
    assert_eq!(a["tracking"], true);
    assert_eq!(b["tracking"], false);
    assert_eq!(num(a, "trials"), 2.0);
    assert_eq!(num(b, "trials"), 2.0);
    for (x, y) in a["runs"]
        .as_array()
        .expect("runs")
        .iter()
        .zip(b["runs"].as_array().expect("runs"))
    {
        assert_eq!(x["draw"], y["draw"], "the same seed draws the same trial");
        let v = x["draw"]["platform_velocity_mps"].as_array().expect("v");
        let speed = v[0]
            .as_f64()
            .unwrap_or(0.0)
            .hypot(v[1].as_f64().unwrap_or(0.0));
        assert!((speed - 0.1).abs() < 1e-9, "{x}");
    }
    // With the tracker both deliver (the product's configuration; the baseline is reported).
    assert_eq!(num(a, "successes"), 2.0, "{a}");
}

#[test]
fn a_robot_without_a_camera_is_refused_naming_the_key() {
    let dir = scratch("pick_no_camera");
    std::fs::create_dir_all(&dir).expect("dir");
    let robot = std::fs::read_to_string(root().join("config/robots/mav.toml")).expect("robot");
    let start = robot.find("[camera]").expect("camera section");
    let end = robot.find("[[graph.devices]]").expect("graph");
    let cut = format!("{}{}", &robot[..start], &robot[end..]);
    std::fs::write(dir.join("mav.toml"), cut).expect("write");
    let mission = std::fs::read_to_string(root().join("tests/missions/pick_short.toml"))
        .expect("mission")
        .replace("../../config/robots/mav.toml", "mav.toml");
    let m = dir.join("pick.toml");
    std::fs::write(&m, mission).expect("write");
    let out = run(&["sim", m.to_str().expect("utf-8"), "--json"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("camera"), "{}", stderr(&out));
}

#[test]
fn onboard_run_refuses_the_mav_until_its_camera_has_a_real_driver() {
    let robot = std::fs::read_to_string(root().join("config/robots/mav.toml")).expect("robot");
    let real = robot.replace("backend = \"sim\"", "backend = \"real\"");
    let p = scratch("mav_real.toml");
    std::fs::write(&p, real).expect("write");
    let out = run(&["run", p.to_str().expect("utf-8")]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("devices.camera") && stderr(&out).contains("no real driver"),
        "{}",
        stderr(&out)
    );
}
