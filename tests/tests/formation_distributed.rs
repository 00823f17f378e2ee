//! The distributed formation (`formation_carry_distributed.toml`): every robot's controller in
//! its own process and iceoryx2 namespace with its own bridge, the plan and the states over
//! Zenoh, paced in real time. Its figures must match the single-process mission's.

use std::time::{Duration, Instant};

use mission_tests::{last_json, num, root, run, scratch, spawn, stderr};

const MISSION: &str = "config/missions/formation_carry_distributed.toml";
const SINGLE: &str = "config/missions/formation_carry.toml";

#[test]
fn five_robot_processes_carry_in_formation_and_match_the_single_process_mission() {
    // The single-process mission (lock-step) on the same world, plan and seed.
    let single = last_json(&run(&["sim", SINGLE, "--json"]));
    assert_eq!(single["success"], true, "{single}");
    let out = run(&["sim", MISSION, "--json"]);
    let v = last_json(&out);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(v["success"], true, "{v}");
    assert_eq!(v["mode"], "sim-distributed");
    assert_eq!(v["robots"], 5);
    assert_eq!(v["collisions"], 0, "{v}");
    assert_eq!(v["alloc_per_cycle_max"], 0, "{v}");
    // The single-process test's bounds: 5 cm worst case, 2 cm RMS.
    assert!(num(&v, "formation_error_max_m") < 0.05, "{v}");
    assert!(num(&v, "formation_error_rms_m") < 0.02, "{v}");
    assert!(
        num(&v, "formation_error_max_m") > 0.0,
        "the error is measured"
    );
    assert!(num(&v, "min_clearance_m") > 0.2, "{v}");
    assert!(num(&v, "min_separation_m") > 0.0, "{v}");
    // The same plan (same planner, request and seed), the same schedule.
    assert_eq!(v["planned_duration_s"], single["planned_duration_s"]);
    let (t, t1) = (num(&v, "time_to_goal_s"), num(&single, "time_to_goal_s"));
    assert!((t - t1).abs() < 1.0, "time to goal {t} s against {t1} s");
    assert!(num(&v, "final_slot_error_max_m") < 0.05, "{v}");
    // Every robot started its motion at the one common start, on the team's mission clock.
    let start = num(&v, "motion_start_s");
    let members = v["members"].as_array().expect("members");
    assert_eq!(members.len(), 5);
    for m in members {
        let r = &m["report"];
        assert_eq!(r["motion_start_s"].as_f64(), Some(start), "{m}");
        assert_eq!(r["alloc_per_cycle_max"], 0, "{m}");
        assert!(num(r, "error_samples") > 1000.0, "{m}");
        assert!(m["complete_at_s"].as_f64().is_some(), "{m}");
        // The states went over Zenoh at the bridge file's 50 Hz, each a few hundred bytes.
        let kbps = num(m, "state_kbps");
        assert!(kbps > 1.0 && kbps < 50.0, "{m}");
        assert!(num(m, "plan_bytes") > 10_000.0, "{m}");
    }
    let z = &v["over_zenoh"];
    assert_eq!(z["refused"], 0, "{z}");
    assert_eq!(z["queue_full"], 0, "{z}");
    assert!(num(z, "states") > 5.0 * 50.0 * 100.0, "{z}");
    // Measured positions (2 mm noise) against the plan: within the same bounds.
    assert!(num(z, "formation_error_max_m") < 0.05, "{z}");
    assert!(num(&z["state_age_ms"], "p50") < 100.0, "{z}");
}

/// The pids of `parent`'s children whose command line holds every one of `args`.
fn children_with(parent: u32, args: &[&str]) -> Vec<u32> {
    let mut found = Vec::new();
    for e in std::fs::read_dir("/proc").expect("proc").flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
        // pid (comm) state ppid ...: the comm may hold spaces, so split after the ')'.
        let ppid = stat
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.split_whitespace().nth(1))
            .and_then(|p| p.parse::<u32>().ok());
        if ppid != Some(parent) {
            continue;
        }
        let cmd = std::fs::read(format!("/proc/{pid}/cmdline")).unwrap_or_default();
        let words: Vec<String> = cmd
            .split(|b| *b == 0)
            .map(|w| String::from_utf8_lossy(w).into_owned())
            .collect();
        if args.is_empty() || words.windows(args.len()).any(|w| w == args) {
            found.push(pid);
        }
    }
    found
}

#[test]
fn a_robot_process_that_dies_fails_the_mission_with_its_name_and_stops_the_team() {
    let child = spawn(&["sim", MISSION, "--json"]);
    let pid = child.id();
    // Robot 2's controller, once it runs.
    let deadline = Instant::now() + Duration::from_secs(60);
    let victim = loop {
        if let Some(&p) = children_with(pid, &["--member", "2"]).first() {
            break p;
        }
        assert!(Instant::now() < deadline, "robot 2's process never started");
        std::thread::sleep(Duration::from_millis(50));
    };
    // Let the team come up and the plan go out, then kill the robot as a crash would.
    std::thread::sleep(Duration::from_secs(6));
    // Every process of the run: the robots, their bridges, the planner.
    let team = children_with(pid, &[]);
    assert_eq!(team.len(), 11, "{team:?}");
    // SAFETY: plain syscall on a process of this test's tree.
    assert_eq!(
        unsafe { libc::kill(victim as libc::pid_t, libc::SIGKILL) },
        0
    );
    let started = Instant::now();
    let out = child.wait_with_output().expect("waits");
    assert!(
        started.elapsed() < Duration::from_secs(60),
        "the coordinator took {:?} to stop",
        started.elapsed()
    );
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let v = last_json(&out);
    assert_eq!(v["success"], false, "{v}");
    let e = v["error"].as_str().unwrap_or_default();
    assert!(
        e.contains("formation-member") && e.contains("signal 9"),
        "{v}"
    );
    // The other robots still reported: the team was stopped in order, nothing lost.
    let reports = v["members"]
        .as_array()
        .expect("members")
        .iter()
        .filter(|m| !m["report"].is_null())
        .count();
    assert_eq!(reports, 4, "{v}");
    // No process of the run is left behind.
    std::thread::sleep(Duration::from_millis(200));
    let alive: Vec<u32> = team
        .iter()
        .copied()
        .filter(|p| std::path::Path::new(&format!("/proc/{p}")).exists())
        .collect();
    assert!(alive.is_empty(), "still running: {alive:?}");
}

#[test]
fn a_distributed_team_is_only_for_its_kind_and_a_bad_member_is_refused() {
    // [formation.distributed] in a single-process mission: refused, not ignored.
    let text = std::fs::read_to_string(root().join(MISSION)).expect("mission");
    let robot = root().join("config/robots/formation_member.toml");
    let bridge = root().join("config/bridge/formation_member.toml");
    let text = text
        .replace(
            "../robots/formation_member.toml",
            &robot.display().to_string(),
        )
        .replace(
            "../bridge/formation_member.toml",
            &bridge.display().to_string(),
        );
    let p = scratch("fd-kind.toml");
    std::fs::write(
        &p,
        text.replace(
            "kind = \"formation_carry_distributed\"",
            "kind = \"formation_carry\"",
        ),
    )
    .expect("write");
    let out = run(&["sim", p.to_str().expect("utf-8")]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("formation.distributed"),
        "{}",
        stderr(&out)
    );
    // A team of four for five offsets.
    let p = scratch("fd-four.toml");
    std::fs::write(&p, text.replace(", \"carrier4\"]", "]")).expect("write");
    let out = run(&["sim", p.to_str().expect("utf-8")]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("formation.distributed.members"),
        "{}",
        stderr(&out)
    );
    // --record has no loop to record here.
    let rec = scratch("fd.rec");
    let out = run(&["sim", MISSION, "--record", rec.to_str().expect("utf-8")]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("--record"), "{}", stderr(&out));
    // A member that is not a slot of the team.
    let report = scratch("fd-member.json");
    let out = run(&[
        "formation-member",
        MISSION,
        "--ns",
        "fd-test",
        "--member",
        "9",
        "--epoch-unix-ns",
        "1",
        "--report",
        report.to_str().expect("utf-8"),
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("--member 9"), "{}", stderr(&out));
}
