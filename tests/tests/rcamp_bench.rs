//! `onboard rcamp bench`: random sites, three planners each, figures that add up.

use mission_tests::{last_json, run, scratch, stderr};

#[test]
fn the_layout_benchmark_runs_three_planners_per_layout_and_its_summary_adds_up() {
    let out = scratch("rcamp_bench");
    let o = run(&[
        "rcamp",
        "bench",
        "--layouts",
        "3",
        "--seed",
        "500",
        "--json",
        "--out",
        &out.display().to_string(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j = last_json(&o);
    let layouts = j["layouts"].as_array().expect("layouts");
    assert_eq!(layouts.len(), 3);
    let mut matter = (0.0, 0.0, 0);
    for (i, l) in layouts.iter().enumerate() {
        assert_eq!(l["seed"], 500 + i as u64);
        // Each layout is a mission file that loads again as it is.
        let mission = l["mission"].as_str().expect("mission path");
        let text = std::fs::read_to_string(mission).expect("mission written");
        assert!(text.contains("kind = \"rcamp\"") && text.contains("[[radio.walls]]"));
        for p in ["baseline", "rcamp", "oracle"] {
            let f = l[p]["connected_fraction"].as_f64().expect("fraction");
            assert!((0.0..=1.0).contains(&f), "{p}: {f}");
            assert!(l[p]["path_length_m"].as_f64().expect("path") > 10.0);
            assert_eq!(l[p]["collisions"], 0);
        }
        let (b, r, or) = (
            l["baseline"]["connected_fraction"].as_f64().expect("b"),
            l["rcamp"]["connected_fraction"].as_f64().expect("r"),
            l["oracle"]["connected_fraction"].as_f64().expect("o"),
        );
        match l["gap_closed"].as_f64() {
            Some(g) => {
                assert!(or - b > 0.05);
                assert!((g - (r - b) / (or - b)).abs() < 1e-9);
                matter = (matter.0 + r - b, matter.1 + or - b, matter.2 + 1);
            }
            None => assert!(or - b <= 0.05),
        }
        // Only the oracle was given the simulator's field.
        let dir = std::path::Path::new(mission).with_extension("");
        assert!(dir.join("oracle/true_mean.csv").is_file());
        assert!(!dir.join("rcamp/true_mean.csv").exists());
        assert!(!dir.join("baseline/true_mean.csv").exists());
    }
    let t = &j["targets"];
    assert_eq!(t["layouts"], 3);
    assert_eq!(t["layouts_that_matter"], matter.2);
    if matter.2 > 0 {
        let g = t["gap_closed"].as_f64().expect("gap");
        assert!((g - matter.0 / matter.1).abs() < 1e-9);
    }
    // Fewer than 40 layouts never meets the targets.
    assert_eq!(t["met"], false);
    let png = std::fs::read(j["picture"].as_str().expect("picture")).expect("picture written");
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn zero_layouts_and_a_missing_robot_are_bad_input() {
    let o = run(&["rcamp", "bench", "--layouts", "0"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--layouts"));
    let o = run(&["rcamp", "bench", "--robot", "config/robots/nothing.toml"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("nothing.toml"));
}

#[test]
fn the_radio_planner_refuses_an_oracle_map_it_cannot_use() {
    let bad = scratch("oracle_bad.csv");
    std::fs::write(&bad, "x,y,mean,var\n0.5,0.5,-50,0\n").expect("written");
    for (map, kind, want) in [
        (bad.display().to_string(), "rcamp", "not a regular grid"),
        (
            "/nonexistent/map.csv".to_string(),
            "rcamp",
            "cannot read the oracle map",
        ),
        (bad.display().to_string(), "shortest", "rcamp planner only"),
    ] {
        let o = run(&[
            "radio-planner",
            "config/missions/rcamp_scenario1.toml",
            "--ns",
            "oracle-refusal",
            "--kind",
            kind,
            "--oracle-map",
            &map,
        ]);
        assert_eq!(o.status.code(), Some(2), "{kind} {map}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{}", stderr(&o));
    }
}
