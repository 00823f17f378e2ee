//! X-View missions through the `onboard` command: a short aerial-to-ground mission localizes
//! most of its trials within 30 m, its PR curve's recall grows with the threshold, every
//! localized trial has its time per stage, the pictures are written; a misspelt `[xview]` key
//! is refused with exit 2 naming the key.

use mission_tests::{num, offline_report, run, scratch, stderr};

#[test]
fn a_short_aerial_ground_mission_localizes_most_trials_and_reports_its_figures() {
    // 0: the targets met, 1: missed; both leave a report.
    let v = offline_report("tests/missions/xview_short.toml", "xview_short");
    assert_eq!(num(&v, "trials"), 4.0);
    let runs = v["runs"].as_array().expect("runs");
    assert_eq!(runs.len(), 4);
    // Most: 3 of 4 within 30 m and accepted at the operating point (fixed before the first run).
    assert!(num(&v, "successes") >= 3.0, "{v}");
    assert!(
        (num(&v, "success_rate") - num(&v, "successes") / 4.0).abs() < 1e-12,
        "{v}"
    );
    // A success is an accepted estimate within the radius: check it trial by trial, in the
    // database's map (`error_m`) and in the world (`world_error_m`).
    let t_c = num(&v, "consistency_threshold_m");
    let successes_by = |error: &str| {
        runs.iter()
            .filter(|r| {
                r[error].as_f64().is_some_and(|e| e <= 30.0)
                    && r["consistency_m"].as_f64().is_some_and(|c| c <= t_c)
            })
            .count() as f64
    };
    assert_eq!(successes_by("error_m"), num(&v, "successes"), "{v}");
    assert_eq!(
        successes_by("world_error_m"),
        num(&v, "world_successes"),
        "{v}"
    );
    // The error in the map and the error in the world differ by at most the map's drift there
    // (the triangle inequality).
    for r in runs {
        if let (Some(map), Some(world)) = (r["error_m"].as_f64(), r["world_error_m"].as_f64()) {
            let drift = num(r, "map_drift_m");
            assert!((world - map).abs() <= drift + 1e-6, "{r}");
        }
    }
    // Every trial is a new district: the database graphs differ.
    let sizes: std::collections::HashSet<u64> = runs
        .iter()
        .map(|r| r["database_vertices"].as_u64().expect("vertices"))
        .collect();
    assert!(sizes.len() >= 2, "{v}");
    // The simulator's noise is drawn per trial, not one value.
    let flips: std::collections::HashSet<String> = runs
        .iter()
        .map(|r| r["draw"]["boundary_flip_probability"].to_string())
        .collect();
    assert_eq!(flips.len(), 4, "{v}");

    let curve = v["pr_curve"].as_array().expect("pr_curve");
    assert!(curve.len() >= 2);
    let mut last = (f64::NEG_INFINITY, -1.0);
    for p in curve {
        let (t, r) = (num(p, "threshold"), num(p, "recall"));
        assert!(t > last.0, "thresholds increase: {v}");
        assert!(r >= last.1, "recall never falls as t_c grows: {v}");
        assert!((0.0..=1.0).contains(&r));
        if let Some(pr) = p["precision"].as_f64() {
            assert!((0.0..=1.0).contains(&pr));
        }
        last = (t, r);
    }
    // At the largest threshold every localization is accepted.
    assert!(last.1 > 0.5, "{v}");

    let times = &v["time_per_frame_ms"];
    for stage in [
        "blob_extraction",
        "graph_building",
        "descriptors",
        "matching",
        "back_end",
        "total",
    ] {
        let s = &times[stage];
        let (median, p90) = (num(s, "median"), num(s, "p90"));
        assert!(median > 0.0 && p90 >= median, "{stage}: {s}");
    }
    assert!(num(&times["total"], "median") >= num(&times["back_end"], "median"));
    for r in runs.iter().filter(|r| r["localized"] == true) {
        let total = num(&r["times_ms"], "total");
        assert!(total > 0.0 && total < 1000.0, "{r}");
    }
    let median = num(&v["error_m"], "median");
    assert!(median < 30.0, "{v}");

    let pictures = v["pictures"].as_array().expect("pictures");
    assert_eq!(pictures.len(), 2, "{v}");
    for p in pictures {
        let path = p.as_str().expect("path");
        let bytes = std::fs::read(path).expect("picture written");
        assert!(bytes.starts_with(b"\x89PNG"), "{path}");
        assert!(bytes.len() > 5_000, "{path}: {} bytes", bytes.len());
    }
}

#[test]
fn a_misspelt_xview_key_is_refused_with_exit_2_naming_it() {
    let file = "tests/missions/bad_xview_key.toml";
    let out = run(&["sim", file, "--json"]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let err = stderr(&out);
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{err}");
    assert!(lines[0].starts_with(&format!("error: {file}: ")), "{err}");
    assert!(
        lines[0].contains("xview.estimator.walk_lenght") && lines[0].contains("unknown field"),
        "{err}"
    );
}

#[test]
fn an_xview_mission_refuses_the_options_it_cannot_honour() {
    let out = run(&[
        "sim",
        "tests/missions/xview_short.toml",
        "--record",
        scratch("xview.rec").to_str().expect("utf-8"),
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("--record"), "{}", stderr(&out));
}

#[test]
fn the_planner_process_gives_the_in_process_estimates() {
    let local = offline_report("tests/missions/xview_short.toml", "xview_local");
    let process = offline_report("tests/missions/xview_short_process.toml", "xview_process");
    let (a, b) = (
        local["runs"].as_array().expect("runs"),
        process["runs"].as_array().expect("runs"),
    );
    assert_eq!(b.len(), 2);
    let mut localized = 0;
    for (x, y) in a.iter().zip(b) {
        assert_eq!(x["draw"], y["draw"]);
        assert_eq!(x["database_vertices"], y["database_vertices"]);
        assert_eq!(x["localized"], y["localized"], "{x}\n{y}");
        if x["localized"] == true {
            localized += 1;
            for key in ["error_m", "consistency_m"] {
                let (p, q) = (num(x, key), num(y, key));
                assert!((p - q).abs() < 1e-6, "{key}: {p} vs {q}");
            }
            assert_eq!(x["inliers"], y["inliers"]);
            // The planner measured its own stages.
            assert!(num(&y["times_ms"], "back_end") > 0.0, "{y}");
        }
    }
    assert!(localized >= 1, "{local}");
}
