//! The RCAMP missions (annex B figs. 2-4): both planners on the same world and seed.

use mission_tests::{last_json, run, scratch, stderr};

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

#[test]
fn scenario2_rcamp_is_connected_again_within_5_s_of_ap1_failing_and_to_the_end() {
    const AP1_FAILS_AT_S: f64 = 118.0;
    let j = mission(2);
    assert_eq!(j["rcamp"]["reached_goal"], true);
    let changes: Vec<(f64, Option<u64>)> = j["rcamp"]["link_changes"]
        .as_array()
        .expect("link changes")
        .iter()
        .map(|c| (c[0].as_f64().expect("time"), c[1].as_u64()))
        .collect();
    let after: Vec<_> = changes.iter().filter(|c| c.0 >= AP1_FAILS_AT_S).collect();
    let back = after
        .iter()
        .find(|c| c.1 == Some(2))
        .expect("the robot associates with AP2 after AP1 fails");
    assert!(back.0 - AP1_FAILS_AT_S <= 5.0, "{changes:?}");
    assert!(
        after.iter().all(|c| c.0 <= back.0 || c.1.is_some()),
        "no loss after: {changes:?}"
    );
}

#[test]
fn scenario3_rcamp_repairs_the_link_and_reaches_the_goal() {
    let j = mission(3);
    let r = &j["rcamp"];
    assert_eq!(j["rcamp"]["survey"]["ended_by_link_loss"], true);
    assert_eq!(r["reached_goal"], true);
    let (t, d) = (
        r["reconnect_time_s"].as_f64().expect("reconnected"),
        r["reconnect_distance_m"].as_f64().expect("reconnected"),
    );
    let (bt, bd) = (
        j["baseline"]["reconnect_time_s"]
            .as_f64()
            .unwrap_or(f64::INFINITY),
        j["baseline"]["reconnect_distance_m"]
            .as_f64()
            .unwrap_or(f64::INFINITY),
    );
    assert!(
        t < bt && d < bd,
        "repair {t} s / {d} m against baseline {bt} s / {bd} m"
    );
}
