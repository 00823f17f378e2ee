//! Aerial picking through the `onboard` command: short trial sets deliver without allocating,
//! through the real MAVLink 2 driver (setpoints at the robot file's rate) and the real EPM
//! driver (the board accounts its pulses); the moving case runs with and without the tracker on
//! the same seeds; a record of a trial replays bit for bit; a mission without its section, or a
//! robot without a camera, is refused naming the key; `onboard run` refuses a MAV without its
//! devices or mission (exit 2) and names the device it cannot open (exit 1).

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
fn the_handover_with_the_team_link_finds_the_driving_carrier() {
    let out = run(&["sim", "tests/missions/handover_link_short.toml", "--json"]);
    let v = last_json(&out);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(num(&v, "alloc_per_cycle_max"), 0.0);
    let t = &v["tracked"];
    assert_eq!(num(t, "trials"), 2.0);
    assert_eq!(num(t, "successes"), 2.0, "{t}");
    assert!(!stderr(&out).contains("nothing found"), "{}", stderr(&out));
}

/// A scratch robot file on the real backend: mav.toml's graph, these devices.
fn real_mav(name: &str, devices: &str) -> std::path::PathBuf {
    let base = root().join("config/robots/mav.toml");
    let text = format!(
        "base = {:?}\nbackend = \"real\"\n\n[realtime]\nsched_fifo = false\nmlockall = false\n\n{devices}",
        base.to_str().expect("utf-8")
    );
    let p = scratch(name);
    std::fs::write(&p, text).expect("write");
    p
}

fn run_real(robot: &std::path::Path) -> std::process::Output {
    let mission = root().join("tests/missions/pick_short.toml");
    run(&[
        "run",
        robot.to_str().expect("utf-8"),
        "--mission",
        mission.to_str().expect("utf-8"),
    ])
}

#[test]
fn onboard_run_refuses_a_mav_without_its_devices_or_its_mission() {
    // mav.toml's graph has an EPM gripper and a down camera: each needs its device.
    let p = real_mav("mav_no_devices.toml", "");
    let out = run_real(&p);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("devices.epm"), "{}", stderr(&out));
    let p = real_mav(
        "mav_no_camera.toml",
        "[devices.epm]\nport = \"/dev/ttyUSB0\"\n",
    );
    let out = run_real(&p);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("devices.camera"), "{}", stderr(&out));
    // The devices are there; the mission is not.
    let p = root().join("config/robots/mav_real.toml");
    let out = run(&["run", p.to_str().expect("utf-8")]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("--mission"), "{}", stderr(&out));
    // A driver that does not exist is refused at load.
    let p = real_mav(
        "mav_bad_driver.toml",
        "[devices.epm]\nport = \"/dev/ttyUSB0\"\n[devices.camera]\ndriver = \"gstreamer\"\ndevice = \"/dev/video0\"\n",
    );
    let out = run_real(&p);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("gstreamer"), "{}", stderr(&out));
    // The team link to a carrier has no real driver yet (Zenoh).
    let base = root().join("config/robots/mav_handover.toml");
    let p = scratch("mav_handover_real.toml");
    std::fs::write(
        &p,
        format!(
            "base = {:?}\nbackend = \"real\"\n[devices.epm]\nport = \"/dev/ttyUSB0\"\n[devices.camera]\ndevice = \"/dev/video0\"\n",
            base.to_str().expect("utf-8")
        ),
    )
    .expect("write");
    let out = run_real(&p);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("`peer`"), "{}", stderr(&out));
}

/// A pseudo-terminal's slave path (the master kept open by the caller).
fn pty() -> (libc::c_int, String) {
    let (mut master, mut slave) = (-1, -1);
    // SAFETY: two valid out-pointers; no name, termios or window size.
    let rc = unsafe {
        libc::openpty(
            &mut master,
            &mut slave,
            std::ptr::null_mut(),
            std::ptr::null(),
            std::ptr::null(),
        )
    };
    assert_eq!(rc, 0, "openpty");
    let mut name = [0 as libc::c_char; 128];
    // SAFETY: `name` is writable for its length.
    let rc = unsafe { libc::ttyname_r(slave, name.as_mut_ptr(), name.len()) };
    assert_eq!(rc, 0, "ttyname_r");
    // SAFETY: ttyname_r wrote a NUL-terminated string.
    let path = unsafe { std::ffi::CStr::from_ptr(name.as_ptr()) }
        .to_string_lossy()
        .into_owned();
    (master, path)
}

#[test]
fn onboard_run_names_the_mav_device_that_cannot_be_opened() {
    // The EPM board's port does not exist.
    let p = real_mav(
        "mav_no_port.toml",
        "[devices.mavlink]\nconnection = \"udpout:127.0.0.1:9\"\n[devices.epm]\nport = \"/dev/ttyNOPE\"\n[devices.camera]\ndevice = \"/dev/video-nope\"\n",
    );
    let out = run_real(&p);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("devices.epm") && stderr(&out).contains("/dev/ttyNOPE"),
        "{}",
        stderr(&out)
    );
    // The port opens (a pty); the camera node is not a camera.
    let (master, port) = pty();
    let p = real_mav(
        "mav_not_a_camera.toml",
        &format!(
            "[devices.mavlink]\nconnection = \"udpout:127.0.0.1:9\"\n[devices.epm]\nport = {port:?}\n[devices.camera]\ndevice = \"/dev/null\"\n"
        ),
    );
    let out = run_real(&p);
    // SAFETY: our own descriptor, closed once.
    unsafe { libc::close(master) };
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("devices.camera: camera /dev/null: not a V4L2 device"),
        "{}",
        stderr(&out)
    );
}
