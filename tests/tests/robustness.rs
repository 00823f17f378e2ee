//! The hardening cases of a hostile but realistic user (issue 9): each bad input is refused
//! before anything starts, with exit 2 and one line naming the file and the key; a killed
//! controller leaves no child behind; an interrupted run says so.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use mission_tests::{last_json, root, run, scratch, spawn, stderr};

/// A copy of `base` (a mission under `config/missions`) with `edits` applied (each `(old, new)`
/// must match), written next to the scratch files with its robot path made absolute.
fn edited(base: &str, name: &str, edits: &[(&str, &str)]) -> PathBuf {
    let src = root().join("config/missions").join(base);
    let mut text = std::fs::read_to_string(&src).expect("base mission");
    let robots = root().join("config/robots");
    text = text.replace(
        "robot = \"../robots/",
        &format!("robot = \"{}/", robots.display()),
    );
    for (old, new) in edits {
        assert!(text.contains(old), "{base}: `{old}` not found");
        text = text.replacen(old, new, 1);
    }
    let path = scratch(&format!("{name}.toml"));
    std::fs::write(&path, text).expect("write mission");
    path
}

/// `onboard sim` on `path` must exit 2 at once, naming `key` in one line.
fn refused(path: &Path, key: &str) {
    // Built before the clock starts: the first build of a test process takes its own time.
    mission_tests::onboard();
    let start = Instant::now();
    let out = run(&["sim", path.to_str().expect("test set-up")]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{}: {err}", path.display());
    assert!(
        err.contains(key),
        "{}: the error does not name `{key}`: {err}",
        path.display()
    );
    assert!(
        err.lines().filter(|l| l.starts_with("error:")).count() == 1,
        "one error line: {err}"
    );
    // Refused up front: no planner was started, no cycle was run.
    assert!(
        start.elapsed() < Duration::from_secs(10),
        "{} took {:?} to refuse",
        path.display(),
        start.elapsed()
    );
}

/// A bad-value case: base mission, name, (old, new) edits, the key the error must name.
type Case<'a> = (&'a str, &'a str, &'a [(&'a str, &'a str)], &'a str);

#[test]
fn bad_values_are_refused_before_anything_starts_naming_their_key() {
    let demo = "demo.toml";
    let rcamp = "rcamp_scenario1.toml";
    let bounds = "bounds = { min_x = 0.0, min_y = 0.0, max_x = 40.0, max_y = 25.0 }";
    let cases: &[Case] = &[
        (
            demo,
            "grid_too_large",
            &[(
                bounds,
                "bounds = { min_x = 0.0, min_y = 0.0, max_x = 9e4, max_y = 25.0 }",
            )],
            "`world.bounds`: at planner.resolution_m = 0.1 m the planner's grid would have",
        ),
        (
            demo,
            "bounds_1e7",
            &[(
                bounds,
                "bounds = { min_x = 0.0, min_y = 0.0, max_x = 1e7, max_y = 25.0 }",
            )],
            "`world.bounds.max_x`: must be between -100000 and 100000, got 1e7",
        ),
        (
            demo,
            "bounds_1e300",
            &[(
                bounds,
                "bounds = { min_x = 0.0, min_y = 0.0, max_x = 1e300, max_y = 25.0 }",
            )],
            "world.bounds.max_x",
        ),
        (
            demo,
            "start_in_polygon",
            &[("start = { x = 2.0, y = 2.0", "start = { x = 12.0, y = 14.5")],
            "world.polygons[0]",
        ),
        (
            demo,
            "tolerance_beyond_world",
            &[("tolerance_m = 0.4", "tolerance_m = 1000.0")],
            "goals[0].tolerance_m",
        ),
        (
            demo,
            "reply_wait_zero",
            &[("[sim]\n", "[sim]\nplanner_reply_wait_ms = 0\n")],
            "sim.planner_reply_wait_ms",
        ),
        (
            demo,
            "name_with_path",
            &[("name = \"demo_yard_crossing\"", "name = \"../../x\"")],
            "name",
        ),
        (
            rcamp,
            "survey_outside_world",
            &[(
                "{ x = 6.0, y = 4.0, tolerance_m = 0.6 }",
                "{ x = 60.0, y = 4.0, tolerance_m = 0.6 }",
            )],
            "rcamp.survey[0]",
        ),
        (
            rcamp,
            "rss_d0_huge",
            &[("rss_d0_dbm = -30.0", "rss_d0_dbm = 1e300")],
            "radio.aps[0].rss_d0_dbm",
        ),
    ];
    // Every case is tried, and the failures are listed together.
    let failed: Vec<String> = cases
        .iter()
        .filter_map(|(base, name, edits, key)| {
            let path = edited(base, name, edits);
            std::panic::catch_unwind(|| refused(&path, key))
                .err()
                .map(|_| format!("{name} (key {key})"))
        })
        .collect();
    assert!(
        failed.is_empty(),
        "{} of {} cases not refused as they should be: {failed:?}",
        failed.len(),
        cases.len()
    );
}

#[test]
fn an_rcamp_mission_without_access_points_names_radio_aps() {
    let path = scratch("rcamp_no_aps.toml");
    let src = root().join("config/missions/rcamp_scenario1.toml");
    let text = std::fs::read_to_string(src).expect("test set-up").replace(
        "robot = \"../robots/",
        &format!("robot = \"{}/", root().join("config/robots").display()),
    );
    // Every [[radio.aps]] table removed, the rest kept.
    let mut kept = String::new();
    let mut skipping = false;
    for line in text.lines() {
        if line.starts_with('[') {
            skipping = line.trim() == "[[radio.aps]]";
        }
        if !skipping {
            kept.push_str(line);
            kept.push('\n');
        }
    }
    std::fs::write(&path, kept).expect("test set-up");
    refused(&path, "radio.aps");
}

#[test]
fn a_missing_robot_file_names_the_mission_and_its_robot_key() {
    let path = edited(
        "demo.toml",
        "missing_robot",
        &[("ugv.toml\"", "no_such_robot.toml\"")],
    );
    let out = run(&["sim", path.to_str().expect("test set-up")]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains(path.to_str().expect("test set-up")),
        "names the mission: {err}"
    );
    assert!(err.contains("robot"), "names the key: {err}");
    assert!(err.contains("no_such_robot.toml"), "names the file: {err}");
}

#[test]
fn a_bad_picture_path_is_refused_before_the_mission_runs() {
    let out = run(&[
        "sim",
        "config/missions/demo.toml",
        "--svg",
        "/nonexistent-dir/x.svg",
    ]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("/nonexistent-dir/x.svg"), "{err}");
    assert!(
        !err.contains("SUCCESS") && !err.contains("FAILED"),
        "ran anyway: {err}"
    );
}

/// Pids of the processes whose parent is `parent`.
fn children_of(parent: u32) -> Vec<u32> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir("/proc").expect("test set-up").flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
            continue;
        };
        // pid (comm) state ppid ...: comm may hold spaces, so split after the last ')'.
        let Some(rest) = stat.rsplit_once(')').map(|(_, r)| r) else {
            continue;
        };
        if rest.split_whitespace().nth(1) == Some(&parent.to_string()) {
            out.push(pid);
        }
    }
    out
}

fn alive(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|s| {
        !s.rsplit_once(')')
            .is_some_and(|(_, r)| r.trim_start().starts_with('Z'))
    })
}

#[test]
fn a_planner_dies_with_its_controller_even_on_kill_9() {
    let mut sim = spawn(&["sim", "config/missions/demo.toml"]);
    // Wait for its planner.
    let start = Instant::now();
    let planner = loop {
        if let Some(&p) = children_of(sim.id()).first() {
            break p;
        }
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "no planner started"
        );
        std::thread::sleep(Duration::from_millis(20));
    };
    // At once, while the run is surely under way (a lock-step demo takes well under a second).
    assert!(
        sim.try_wait().expect("test set-up").is_none(),
        "the run ended before it could be killed: the test proves nothing"
    );
    sim.kill().expect("test set-up"); // SIGKILL: no handler runs in the controller
    sim.wait().expect("test set-up");
    let killed = Instant::now();
    while alive(planner) {
        assert!(
            killed.elapsed() < Duration::from_secs(10),
            "planner {planner} still running {:?} after its controller was killed",
            killed.elapsed()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_sigint_stops_the_run_at_once_and_the_report_says_interrupted() {
    let sim = spawn(&["sim", "config/missions/rcamp_scenario1.toml", "--json"]);
    // Until its radio planner is up, so the run is under way.
    let start = Instant::now();
    while children_of(sim.id()).is_empty() {
        assert!(start.elapsed() < Duration::from_secs(30), "no planner");
        std::thread::sleep(Duration::from_millis(20));
    }
    // At once: the first (RCAMP) run takes about a second of wall time in lock-step, and the
    // signal must land inside it.
    // SAFETY: signalling our own child.
    unsafe { libc::kill(sim.id() as libc::pid_t, libc::SIGINT) };
    let stopped = Instant::now();
    let out = sim.wait_with_output().expect("test set-up");
    let err = stderr(&out);
    assert!(
        stopped.elapsed() < Duration::from_secs(15),
        "took {:?} to stop: {err}",
        stopped.elapsed()
    );
    let report = last_json(&out);
    assert_eq!(report["interrupted"], true, "{report}");
    assert!(
        report["baseline"].is_null(),
        "the baseline run started: {report}"
    );
    assert!(err.contains("interrupted"), "{err}");
    assert!(
        err.lines().all(|l| l.len() < 2_000),
        "a line of {} bytes",
        err.lines().map(str::len).max().unwrap_or(0)
    );
}

/// The child of `parent` whose command line has `role` as its first argument.
fn child_with_role(parent: u32, role: &str) -> Option<u32> {
    children_of(parent).into_iter().find(|pid| {
        std::fs::read(format!("/proc/{pid}/cmdline"))
            .is_ok_and(|c| c.split(|b| *b == 0).nth(1) == Some(role.as_bytes()))
    })
}

#[test]
fn a_lost_hil_world_is_reported_with_its_time_and_no_invented_truth() {
    let hil = spawn(&["hil", "tests/missions/short_hil.toml", "--json"]);
    let start = Instant::now();
    let world = loop {
        if let Some(w) = child_with_role(hil.id(), "world")
            && child_with_role(hil.id(), "planner").is_some()
        {
            break w;
        }
        assert!(start.elapsed() < Duration::from_secs(30), "no world");
        std::thread::sleep(Duration::from_millis(20));
    };
    // A few seconds into the crossing.
    std::thread::sleep(Duration::from_secs(3));
    // SAFETY: signalling a process of this test.
    unsafe { libc::kill(world as libc::pid_t, libc::SIGKILL) };
    let out = hil.wait_with_output().expect("test set-up");
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    let report = last_json(&out);
    assert_eq!(report["success"], false, "{report}");
    let lost = &report["world_lost"];
    assert!(lost.is_object(), "{report}");
    assert!(
        lost["reason"]
            .as_str()
            .expect("test set-up")
            .contains("signal 9"),
        "{report}"
    );
    // Mission time, not the machine's uptime.
    let at = lost["at_s"].as_f64().expect("test set-up");
    assert!((0.0..30.0).contains(&at), "lost at {at} s");
    // The truth figures are the world's last report, taken before the loss.
    let last = lost["last_truth_s"].as_f64().expect("truth was received");
    assert!(last <= at, "{report}");
    assert!(
        report["path_length_m"].as_f64().expect("test set-up") > 0.0,
        "{report}"
    );
    assert!(err.contains("WORLD LOST"), "{err}");
}

#[test]
fn every_command_states_its_exit_codes_in_its_help() {
    for cmd in [
        &["--help"][..],
        &["sim", "--help"],
        &["hil", "--help"],
        &["timing", "--help"],
        &["replay", "--help"],
        &["run", "--help"],
        &["wmg", "--help"],
        &["formation", "--help"],
        &["formation", "plan", "--help"],
        &["formation", "variants", "--help"],
        &["formation", "bench", "--help"],
        &["planner", "--help"],
        &["radio-planner", "--help"],
        &["formation-planner", "--help"],
        &["world", "--help"],
    ] {
        let out = run(cmd);
        assert_eq!(out.status.code(), Some(0), "{cmd:?}");
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains("Exit status: 0"), "{cmd:?}: {text}");
    }
}

#[test]
fn a_bad_hyper_names_its_values_once_in_words() {
    let log = scratch("hyper_log.csv");
    std::fs::write(&log, "t,x,y,rss_dbm\n0,1,1,-50\n1,2,2,-52\n").expect("test set-up");
    let out_csv = scratch("hyper_out.csv");
    let out = run(&[
        "wmg",
        "--log",
        log.to_str().expect("test set-up"),
        "--out",
        out_csv.to_str().expect("test set-up"),
        "--hyper=-60,-1,2,3",
    ]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.matches("--hyper").count(), 1, "{err}");
    assert!(err.contains("σ_c = -1 dB"), "{err}");
    assert!(!err.contains("Hyper {"), "a debug struct: {err}");
}

/// The formation world of the CBP tests with its goal moved to `goal_x`.
fn far_world(name: &str, goal_x: f64) -> PathBuf {
    let src = root().join("onboard/formation/worlds/single_obstacle.json");
    let mut w: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(src).expect("test set-up"))
            .expect("test set-up");
    w["goal"]["x"] = goal_x.into();
    let path = scratch(&format!("{name}.json"));
    std::fs::write(&path, w.to_string()).expect("test set-up");
    path
}

#[test]
fn a_formation_goal_beyond_the_world_extent_is_refused() {
    let world = far_world("far_goal", 1e300);
    let out = run(&[
        "formation",
        "plan",
        "--world",
        world.to_str().expect("test set-up"),
    ]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("goal") && err.contains("1e300"), "{err}");
    assert!(err.len() < 300, "{err}");
}

#[test]
fn a_formation_plan_stops_at_its_time_limit() {
    let world = far_world("distant_goal", 9e4);
    let start = Instant::now();
    let out = run(&[
        "formation",
        "plan",
        "--world",
        world.to_str().expect("test set-up"),
        "--time-limit",
        "1",
        "--json",
    ]);
    assert!(
        start.elapsed() < Duration::from_secs(20),
        "{:?}",
        start.elapsed()
    );
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let report = last_json(&out);
    assert_eq!(report["timed_out"], true, "{report}");
    assert!(stderr(&out).contains("time limit of 1 s reached"));
}

#[test]
fn a_planner_that_dies_during_the_run_ends_it_with_its_reason() {
    let sim = spawn(&["sim", "config/missions/rcamp_scenario1.toml"]);
    let start = Instant::now();
    let planner = loop {
        if let Some(p) = child_with_role(sim.id(), "radio-planner") {
            break p;
        }
        assert!(start.elapsed() < Duration::from_secs(30), "no planner");
        std::thread::sleep(Duration::from_millis(5));
    };
    // SAFETY: signalling a process of this test.
    unsafe { libc::kill(planner as libc::pid_t, libc::SIGABRT) };
    let out = sim.wait_with_output().expect("test set-up");
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("error: the radio-planner process stopped (killed by signal 6)"),
        "{err}"
    );
}
