//! The formation-carrying mission: five point robots track their slots on a CBP-RRT plan from
//! the formation planner process, in lock-step.

use mission_tests::{last_json, root, run, scratch, stderr};

const MISSION: &str = "config/missions/formation_carry.toml";

fn num(v: &serde_json::Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} missing or not a number in {v}"))
}

#[test]
fn five_robots_carry_in_formation_without_collision_or_allocation() {
    let record = mission_tests::scratch("formation_carry.rec");
    let out = run(&[
        "sim",
        MISSION,
        "--json",
        "--record",
        record.to_str().expect("utf-8"),
    ]);
    // The run replays bit for bit.
    let r = run(&["replay", record.to_str().expect("utf-8"), "--json"]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    assert_eq!(last_json(&r)["identical"], true);
    let _ = std::fs::remove_file(&record);
    let v = last_json(&out);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(v["success"], true, "{v}");
    assert_eq!(v["robots"], 5);
    assert_eq!(v["collisions"], 0, "{v}");
    assert_eq!(v["obstacle_collisions"], 0);
    assert_eq!(v["robot_collisions"], 0);
    assert_eq!(v["alloc_per_cycle_max"], 0, "{v}");
    assert_eq!(v["stats"]["alloc_per_cycle_max"], 0);
    // Slot tracking: the stated bounds are 5 cm worst case, 2 cm RMS (measured: a few mm).
    assert!(num(&v, "formation_error_max_m") < 0.05, "{v}");
    assert!(num(&v, "formation_error_rms_m") < 0.02, "{v}");
    assert!(
        num(&v, "formation_error_max_m") > 0.0,
        "the error is measured"
    );
    // The plan keeps 0.6 m from robot centres to obstacle surfaces, the discs are 0.3 m.
    assert!(num(&v, "min_clearance_m") > 0.2, "{v}");
    assert!(num(&v, "min_separation_m") > 0.0, "{v}");
    let t = num(&v, "time_to_goal_s");
    let planned = num(&v, "planned_duration_s");
    assert!(planned > 20.0 && t >= planned && t < planned + 5.0, "{v}");
    assert!(num(&v, "final_slot_error_max_m") < 0.05, "{v}");
    assert!(v["plan_states"].as_u64().is_some_and(|n| n > 100));
    // One tracker per robot, between the guard and the goal (the graph of formation_team.toml).
    let tasks: Vec<&str> = v["stats"]["tasks"]
        .as_array()
        .expect("tasks")
        .iter()
        .map(|t| t["name"].as_str().expect("name"))
        .collect();
    assert_eq!(
        tasks,
        [
            "setpoints",
            "guard",
            "slot_0",
            "slot_1",
            "slot_2",
            "slot_3",
            "slot_4",
            "goal"
        ]
    );
}

#[test]
fn the_same_seed_gives_the_same_figures() {
    let a = last_json(&run(&["sim", MISSION, "--json"]));
    let b = last_json(&run(&["sim", MISSION, "--json"]));
    for key in [
        "cycles",
        "time_to_goal_s",
        "formation_error_max_m",
        "formation_error_rms_m",
        "min_clearance_m",
        "path_length_m",
        "plan_states",
    ] {
        assert_eq!(a[key], b[key], "{key} differs");
    }
}

fn variant(name: &str, from: &str, to: &str) -> std::path::PathBuf {
    let text = std::fs::read_to_string(root().join(MISSION)).expect("mission");
    assert!(text.contains(from), "{from:?} not in the mission");
    let robot = root().join("config/robots/formation_team.toml");
    let text = text
        .replace(
            "../robots/formation_team.toml",
            &robot.display().to_string(),
        )
        .replace(from, to);
    let p = scratch(name);
    std::fs::write(&p, text).expect("write mission");
    p
}

#[test]
fn bad_formation_settings_exit_2_naming_the_key() {
    let p = variant(
        "fc-clearance.toml",
        "clearance_m = 0.6",
        "clearance_m = 0.2",
    );
    let out = run(&["sim", p.to_str().expect("utf-8"), "--json"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let e = stderr(&out);
    assert!(
        e.contains("formation.clearance_m") && e.contains("robot_radius_m"),
        "{e}"
    );
    assert_eq!(e.trim().lines().count(), 1, "one line: {e}");

    let p = variant(
        "fc-unknown.toml",
        "goal_tolerance_m = 0.05",
        "goal_tolerance_m = 0.05\ngoal_tolerence = 1",
    );
    let out = run(&["sim", p.to_str().expect("utf-8")]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("goal_tolerence"), "{}", stderr(&out));

    // The goal puts robots inside a rubble heap.
    let p = variant(
        "fc-blocked.toml",
        "goals = [{ x = 27.0, y = 8.0 }]",
        "goals = [{ x = 15.0, y = 5.0 }]",
    );
    let out = run(&["sim", p.to_str().expect("utf-8")]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let e = stderr(&out);
    assert!(
        e.contains("goal is in collision") && e.contains("formation"),
        "{e}"
    );
}
