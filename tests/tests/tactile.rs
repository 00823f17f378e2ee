//! The tactile missions through the `onboard` command: a short explore mission (annex D table
//! I's two holes) touches its targets over CAN, labels both holes and writes its cloud, its
//! touches and the iso-surface; a short deform mission (annex E's 60/150 N foams) pushes where
//! its β-field planner asks and reports a β per push; both give the same figures with their
//! planner in its own process over iceoryx2.

use mission_tests::{last_json, num, offline_report, run, scratch, stderr};

/// The one run of a short mission's one case.
fn only_run(v: &serde_json::Value) -> &serde_json::Value {
    let cases = v["cases"].as_array().expect("cases");
    assert_eq!(cases.len(), 1, "{v}");
    let detail = cases[0]["detail"].as_array().expect("runs");
    assert_eq!(detail.len(), 1, "{v}");
    &detail[0]
}

#[test]
fn a_short_explore_mission_touches_over_can_and_labels_both_holes() {
    let v = offline_report("tests/missions/explore_short.toml", "explore_short");
    assert_eq!(num(&v, "alloc_per_cycle_max"), 0.0, "{v}");
    let r = only_run(&v);
    assert!(num(r, "cloud_points") > 5000.0, "{r}");
    let touches = r["touches"].as_array().expect("touches");
    assert!(!touches.is_empty() && touches.len() <= 4, "{r}");
    for t in touches {
        let end = t["end"].as_str().expect("end");
        assert!(["held", "no_contact", "unreachable"].contains(&end), "{t}");
        if end == "held" {
            // Contact below the table's top (0.15 m): inside a hole.
            assert!(num(t, "end_z_m") < 0.15, "{t}");
        }
    }
    let regions = r["regions"].as_array().expect("regions");
    assert_eq!(regions.len(), 2, "{r}");
    for g in regions {
        assert_eq!(g["truth"], "hole", "{g}");
        assert_eq!(g["label"], "hole", "{g}");
        assert!(num(g, "height_m") < -0.02, "{g}");
    }
    let stages = r["stage_ms"].as_array().expect("stages");
    assert_eq!(stages.len(), 5, "{r}");
    assert!(stages.iter().all(|s| s.as_f64().is_some_and(|x| x >= 0.0)));
    let dir = scratch("explore_short");
    let tag = format!("case5_seed{}", r["seed"]);
    let mesh = std::fs::read(dir.join(format!("{tag}_iso.ply"))).expect("iso-surface");
    assert!(
        mesh.starts_with(b"ply\n") && mesh.len() > 10_000,
        "a real mesh"
    );
    assert!(dir.join(format!("{tag}_cloud.ply")).exists());
    assert!(dir.join(format!("{tag}_touch0.json")).exists());
}

#[test]
fn the_exploration_planner_process_gives_the_same_run() {
    let local = offline_report("tests/missions/explore_short.toml", "explore_local");
    let process = offline_report(
        "tests/missions/explore_short_process.toml",
        "explore_process",
    );
    let (a, b) = (only_run(&local), only_run(&process));
    assert_eq!(a["touches"], b["touches"], "same targets and touches");
    assert_eq!(a["regions"], b["regions"], "same labels and heights");
    let dir = scratch("explore_process");
    assert!(
        dir.join(format!("case5_seed{}_iso.ply", b["seed"]))
            .exists(),
        "the planner process wrote the iso-surface"
    );
}

#[test]
fn a_short_deform_mission_pushes_where_the_beta_field_is_uncertain() {
    let v = offline_report("tests/missions/deform_short.toml", "deform_short");
    assert_eq!(num(&v, "alloc_per_cycle_max"), 0.0, "{v}");
    let r = only_run(&v);
    assert_eq!(num(r, "regions_true"), 2.0, "60/150 N: {r}");
    let pushes = r["pushes"].as_array().expect("pushes");
    assert!(!pushes.is_empty() && pushes.len() <= 8, "{r}");
    // The first push at the surface's centre (0, -0.5), on a foam's top (above the table).
    let first: Vec<f64> = pushes[0]["target"]
        .as_array()
        .expect("target")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect();
    assert!(
        first[0].abs() < 0.02 && (first[1] + 0.5).abs() < 0.02,
        "{first:?}"
    );
    assert!(first[2] > 0.15, "{first:?}");
    let held: Vec<&serde_json::Value> = pushes.iter().filter(|p| p["end"] == "held").collect();
    assert!(!held.is_empty(), "{r}");
    for p in held {
        let beta = num(p, "beta");
        assert!((0.0..1.0).contains(&beta), "{p}");
        assert!(num(p, "error_m") > 0.0 && num(p, "error_m") < 0.01, "{p}");
        assert!(p["region"].is_u64(), "a held push is on a foam: {p}");
    }
    let steps = r["step_ms"].as_array().expect("steps");
    assert_eq!(
        steps.len(),
        1 + pushes.iter().filter(|p| p["end"] == "held").count()
    );
}

#[test]
fn the_beta_field_planner_process_gives_the_same_run() {
    let local = offline_report("tests/missions/deform_short.toml", "deform_local");
    let process = offline_report("tests/missions/deform_short_process.toml", "deform_process");
    let (a, b) = (only_run(&local), only_run(&process));
    assert_eq!(a["pushes"], b["pushes"], "same pushes and β");
    assert_eq!(a["regions_found"], b["regions_found"]);
}

#[test]
fn every_touch_of_a_recorded_run_replays_bit_for_bit() {
    let rec = scratch("explore_short.rec");
    let out = run(&[
        "sim",
        "tests/missions/explore_short.toml",
        "--json",
        "--record",
        rec.to_str().expect("utf-8"),
    ]);
    assert!(matches!(out.status.code(), Some(0 | 1)), "{}", stderr(&out));
    let v = last_json(&out);
    let touches = only_run(&v)["touches"]
        .as_array()
        .expect("touches")
        .iter()
        .filter(|t| t["end"] != "unreachable")
        .count();
    assert!(touches > 0, "{v}");
    let out = run(&["replay", rec.to_str().expect("utf-8"), "--json"]);
    let r = last_json(&out);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(r["identical"], true, "{r}");
    assert_eq!(
        stderr(&out).matches("every output bit-identical").count(),
        touches,
        "one record section per touch"
    );
}

#[test]
fn the_mission_time_limit_bounds_every_touch() {
    // explore_short.toml with a 2 s limit: no touch gets past its free motion and approach.
    let file = mission_tests::seeded_mission("tests/missions/explore_short.toml", 129_000);
    let text = std::fs::read_to_string(&file).expect("mission");
    assert!(
        text.contains("duration_s = 600"),
        "the short mission's limit"
    );
    std::fs::write(&file, text.replace("duration_s = 600", "duration_s = 2")).expect("write");
    let out = run(&["sim", file.to_str().expect("utf-8"), "--json"]);
    assert!(matches!(out.status.code(), Some(0 | 1)), "{}", stderr(&out));
    let v = last_json(&out);
    let touches = only_run(&v)["touches"].as_array().expect("touches").clone();
    assert!(!touches.is_empty(), "{v}");
    for t in &touches {
        assert!(t["end"] == "timed_out" || t["end"] == "unreachable", "{t}");
        assert!(num(t, "duration_s") <= 2.0 + 1e-9, "{t}");
    }
}
