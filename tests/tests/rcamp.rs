//! The RCAMP missions (annex B figs. 2-4): both planners on the same world and seed.

use mission_tests::{last_json, run, scratch, seeded_mission, stderr};

/// The seeds every scenario runs over: the committed one and four more, fixed before the
/// scenarios' first run.
const SEEDS: [u64; 5] = [2017, 1, 2, 3, 4];

fn mission(n: u32) -> serde_json::Value {
    let out = scratch(&format!("rcamp_scenario{n}"));
    let path = format!("config/missions/rcamp_scenario{n}.toml");
    let record = scratch(&format!("rcamp_scenario{n}.rec"));
    let o = run(&[
        "sim",
        &path,
        "--json",
        "--out",
        &out.display().to_string(),
        "--record",
        &record.display().to_string(),
    ]);
    assert!(o.status.success(), "scenario {n} failed:\n{}", stderr(&o));
    let j = last_json(&o);
    // Both runs, each in its phases, replay bit for bit.
    let r = run(&["replay", &record.display().to_string(), "--json"]);
    assert_eq!(r.status.code(), Some(0), "{}", stderr(&r));
    let rj = last_json(&r);
    assert_eq!(rj["identical"], true, "{rj}");
    let runs: Vec<String> = rj["sections"]
        .as_array()
        .expect("sections")
        .iter()
        .map(|s| s["run"].as_str().expect("run").to_string())
        .collect();
    assert!(runs.iter().any(|r| r.starts_with("rcamp/")), "{runs:?}");
    assert!(runs.iter().any(|r| r == "baseline/autonomous"), "{runs:?}");
    let _ = std::fs::remove_file(&record);
    for run in ["rcamp", "baseline"] {
        let r = &j[run];
        for key in [
            "connected_fraction",
            "path_length_m",
            "reached_goal",
            "min_rss_dbm",
        ] {
            assert!(
                !r[key].is_null(),
                "scenario {n} {run}: {key} missing in {r}"
            );
        }
        assert_eq!(r["collisions"], 0, "scenario {n} {run}");
        assert_eq!(r["alloc_per_cycle_max"], 0, "scenario {n} {run}");
        let log = r["rss_log"].as_str().expect("rss_log path");
        let text =
            std::fs::read_to_string(mission_tests::root().join(log)).expect("RSS log written");
        assert!(text.starts_with("t,x,y,rss_dbm,bssid\n") && text.lines().count() > 50);
    }
    for p in j["pictures"].as_array().expect("pictures") {
        let bytes = std::fs::read(mission_tests::root().join(p.as_str().expect("path")))
            .expect("PNG written");
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    }
    j
}

#[test]
fn scenario1_rcamp_stays_connected_where_the_baseline_loses_the_link() {
    let j = mission(1);
    assert_eq!(j["rcamp"]["reached_goal"], true);
    assert_eq!(j["rcamp"]["connected_fraction"], 1.0, "{}", j["rcamp"]);
    assert!(
        j["baseline"]["connected_fraction"]
            .as_f64()
            .expect("number")
            < 1.0
    );
    assert!(j["baseline"]["link_losses"].as_u64().expect("number") >= 1);
    // Every loss the baseline had is listed with its return (or none), and its time counted.
    let outages = j["baseline"]["outages"].as_array().expect("outages");
    assert!(!outages.is_empty(), "{}", j["baseline"]);
    assert!(j["baseline"]["disconnected_s"].as_f64().expect("number") > 0.0);
    // What each path optimised: the baseline plans shortest paths, RCAMP the hierarchical
    // objective (after the survey legs, which are shortest paths for both).
    let objectives = |run: &str| -> Vec<String> {
        j[run]["plans"]
            .as_array()
            .expect("plans")
            .iter()
            .map(|p| p["objective"].as_str().expect("name").to_string())
            .collect()
    };
    let (rc, base) = (objectives("rcamp"), objectives("baseline"));
    assert!(rc.iter().any(|o| o == "hierarchical"), "{rc:?}");
    assert!(
        base.iter().all(|o| o == "survey" || o == "shortest_path"),
        "{base:?}"
    );
    // The mission's RSS log is what the offline map tool reads.
    let log = j["rcamp"]["rss_log"].as_str().expect("rss_log");
    let out = scratch("rcamp_scenario1_map.csv");
    let o = run(&["wmg", "--log", log, "--out", &out.display().to_string()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let map = std::fs::read_to_string(&out).expect("map written");
    assert!(map.starts_with("x,y,mean,var\n") && map.lines().count() > 100);
}

/// Scenarios 2 and 3 at the committed seed: both runs complete, record and replay bit for bit
/// (their figures are asserted over five seeds below).
#[test]
fn scenarios2_and_3_record_and_replay() {
    for n in [2, 3] {
        let j = mission(n);
        assert_eq!(j["rcamp"]["reached_goal"], true, "scenario {n}");
    }
}

/// Each seed's report of scenario `n` (no record: the seed-2017 tests check replay).
fn over_seeds(n: u32) -> Vec<serde_json::Value> {
    SEEDS
        .iter()
        .map(|&seed| {
            let path = seeded_mission(&format!("config/missions/rcamp_scenario{n}.toml"), seed);
            let out = scratch(&format!("rcamp_scenario{n}_seed{seed}"));
            let o = run(&[
                "sim",
                &path.display().to_string(),
                "--json",
                "--out",
                &out.display().to_string(),
            ]);
            assert!(
                o.status.success(),
                "scenario {n} seed {seed}:\n{}",
                stderr(&o)
            );
            let j = last_json(&o);
            assert_eq!(j["seed"], seed);
            for run in ["rcamp", "baseline"] {
                assert_eq!(j[run]["collisions"], 0, "scenario {n} seed {seed} {run}");
            }
            j
        })
        .collect()
}

fn mean(runs: &[serde_json::Value], run: &str, key: &str) -> f64 {
    runs.iter()
        .map(|j| j[run][key].as_f64().expect("a number"))
        .sum::<f64>()
        / runs.len() as f64
}

fn link_changes(j: &serde_json::Value) -> Vec<(f64, Option<u64>)> {
    j["rcamp"]["link_changes"]
        .as_array()
        .expect("link changes")
        .iter()
        .map(|c| (c[0].as_f64().expect("time"), c[1].as_u64()))
        .collect()
}

/// Issue 10's target for scenario 1: RCAMP's mean connected fraction at least 0.3 above the
/// baseline's over the seeds, and the goal reached in every one.
#[test]
fn scenario1_over_five_seeds_rcamp_is_connected_far_more_than_the_baseline() {
    let runs = over_seeds(1);
    let (rc, base) = (
        mean(&runs, "rcamp", "connected_fraction"),
        mean(&runs, "baseline", "connected_fraction"),
    );
    eprintln!("scenario 1 over {SEEDS:?}: RCAMP {rc:.3}, baseline {base:.3}");
    assert!(rc - base >= 0.3, "RCAMP {rc:.3}, baseline {base:.3}");
    assert!(runs.iter().all(|j| j["rcamp"]["reached_goal"] == true));
}

/// Annex B fig. 3 as the issue reads it: AP2 is first associated only after AP1 fails (60 s),
/// and RCAMP has the link back, with AP2, after the failure in every seed; on the mean it is
/// connected at least as much as the baseline.
#[test]
fn scenario2_over_five_seeds_ap2_is_first_seen_after_ap1_fails_and_the_link_comes_back() {
    const AP1_FAILS_AT_S: f64 = 60.0;
    let runs = over_seeds(2);
    for j in &runs {
        let changes = link_changes(j);
        let first_ap2 = changes
            .iter()
            .find(|c| c.1 == Some(2))
            .unwrap_or_else(|| panic!("seed {}: never with AP2: {changes:?}", j["seed"]));
        assert!(
            first_ap2.0 >= AP1_FAILS_AT_S,
            "seed {}: {changes:?}",
            j["seed"]
        );
        assert_eq!(j["rcamp"]["reached_goal"], true, "seed {}", j["seed"]);
        // The survey stayed with AP1: nothing of AP2 was known before the failure.
        assert_eq!(
            j["rcamp"]["survey"]["connected_fraction"], 1.0,
            "seed {}",
            j["seed"]
        );
    }
    let (rc, base) = (
        mean(&runs, "rcamp", "connected_fraction"),
        mean(&runs, "baseline", "connected_fraction"),
    );
    eprintln!("scenario 2 over {SEEDS:?}: RCAMP {rc:.3}, baseline {base:.3}");
    assert!(rc >= base, "RCAMP {rc:.3}, baseline {base:.3}");
}

/// Annex B fig. 4: teleoperation ends where the link drops, in the south-east (east of the
/// building and, on the mean over the seeds, south of its middle); RCAMP repairs it (a
/// self-repair plan, the link back) and reaches the goal, in every seed.
#[test]
fn scenario3_over_five_seeds_the_link_is_lost_in_the_south_east_and_repaired() {
    let runs = over_seeds(3);
    let mut tp_y = Vec::new();
    for j in &runs {
        let r = &j["rcamp"];
        assert_eq!(
            r["survey"]["ended_by_link_loss"], true,
            "seed {}",
            j["seed"]
        );
        let tp = r["survey"]["end_m"]
            .as_array()
            .expect("where the survey ended");
        let (x, y) = (tp[0].as_f64().expect("x"), tp[1].as_f64().expect("y"));
        assert!(x > 26.0, "seed {}: TP at ({x}, {y})", j["seed"]);
        tp_y.push(y);
        let objectives: Vec<&str> = r["plans"]
            .as_array()
            .expect("plans")
            .iter()
            .map(|p| p["objective"].as_str().expect("name"))
            .collect();
        assert!(
            objectives.contains(&"self_repair"),
            "seed {}: {objectives:?}",
            j["seed"]
        );
        assert!(
            !r["reconnect_time_s"].is_null(),
            "seed {}: never back",
            j["seed"]
        );
        assert_eq!(r["reached_goal"], true, "seed {}", j["seed"]);
    }
    let mean_y = tp_y.iter().sum::<f64>() / tp_y.len() as f64;
    assert!(mean_y < 14.0, "TP y over the seeds: {tp_y:?}");
    eprintln!(
        "scenario 3 over {SEEDS:?}: TP y {tp_y:?}; reconnected after {:.1} s (RCAMP) and {:.1} s (baseline) on the mean",
        mean(&runs, "rcamp", "reconnect_time_s"),
        runs.iter()
            .map(|j| j["baseline"]["reconnect_time_s"]
                .as_f64()
                .unwrap_or(f64::NAN))
            .sum::<f64>()
            / runs.len() as f64
    );
}
