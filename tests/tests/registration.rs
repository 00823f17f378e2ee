//! Registration missions through the `onboard` command: a short outdoor mission sweeps SHOT's
//! growing sub-map in the basic set-up, its figures are consistent size by size, its stages
//! are timed and its pictures written; ours, the footprint method, registers the same trials;
//! a realization neither table I nor ours has is refused with exit 2 naming it; options the kind
//! cannot honour are refused.

use mission_tests::{num, offline_report, run, scratch, stderr};

#[test]
fn a_short_outdoor_mission_sweeps_shot_in_the_basic_setup_and_reports_its_figures() {
    let v = offline_report("tests/missions/register_short.toml", "register_short");
    assert_eq!(v["complete"], true, "{v}");
    assert_eq!(num(&v, "trials"), 2.0);
    let cells = v["cells"].as_array().expect("cells");
    assert_eq!(cells.len(), 1, "{v}");
    let c = &cells[0];
    assert_eq!(c["method"], "shot");
    assert_eq!(c["setup"], "basic");
    // Annex F table II: SHOT registers the basic outdoor set-up from its first scan.
    assert_eq!(c["reference_min_scans"], 1, "{v}");
    let min = c["min_scans"].as_u64();
    let sizes = c["sizes"].as_array().expect("sizes");
    let mut last = 0;
    for s in sizes {
        let (n, run, ok) = (
            num(s, "scans") as u64,
            num(s, "trials_run"),
            num(s, "successes"),
        );
        assert!(n > last, "sizes ascend: {c}");
        last = n;
        assert!(ok <= run && run <= 2.0, "{s}");
        // Reliable is every one of the two trials within the bounds.
        assert_eq!(s["reliable"] == true, ok == 2.0, "{s}");
        let e_t = &s["e_t_m"];
        if s["reliable"] == true {
            assert!(num(e_t, "max") <= 3.0, "{s}");
            assert!(num(&s["e_r_deg"], "max") <= 5.0, "{s}");
        }
        let (src, tgt) = (
            s["mean_points"][0].as_f64().expect("source points"),
            s["mean_points"][1].as_f64().expect("target points"),
        );
        assert!(
            src > 100.0 && tgt > src,
            "the UAV crop is denser than the sub-map: {s}"
        );
    }
    // The sweep stops at its first reliable size, or tries them all.
    let first_reliable = sizes
        .iter()
        .find(|s| s["reliable"] == true)
        .map(|s| num(s, "scans") as u64);
    assert_eq!(min, first_reliable, "{c}");
    assert_eq!(last, min.unwrap_or(10), "{c}");
    let t = &c["time_ms"];
    let total = num(&t["total"], "mean");
    for stage in [
        "keypoints",
        "descriptors",
        "matching",
        "estimation",
        "refinement",
    ] {
        let m = num(&t[stage], "mean");
        assert!(m >= 0.0 && m <= total, "{stage}: {t}");
    }
    assert!(total > 0.0, "{t}");
    // The basic set-up has no speed target (table III is the complex one); SHOT's set-up
    // target is measured.
    let targets = v["targets"].as_array().expect("targets");
    assert_eq!(targets.len(), 1, "{v}");
    assert_eq!(targets[0]["met"] == true, min.is_some(), "{v}");
    assert_eq!(v["success"] == true, min.is_some(), "{v}");

    let pictures = v["pictures"].as_array().expect("pictures");
    let names: Vec<&str> = pictures.iter().filter_map(|p| p.as_str()).collect();
    for want in [
        "errors_basic.png",
        "rotation_basic.png",
        "aligned_top.png",
        "aligned_oblique.png",
    ] {
        assert!(names.iter().any(|n| n.ends_with(want)), "{want}: {v}");
    }
    for path in names {
        let bytes = std::fs::read(path).expect("picture written");
        assert!(bytes.starts_with(b"\x89PNG"), "{path}");
        assert!(bytes.len() > 5_000, "{path}: {} bytes", bytes.len());
    }
}

/// Ours, on two trials the footprint method was tried on while it was built (seeds 150900
/// and 150901): it must keep registering them, and be held to the target for SHOT.
#[test]
fn the_footprint_method_registers_the_short_outdoor_mission_within_the_bounds() {
    let v = offline_report(
        "tests/missions/register_footprint_short.toml",
        "register_footprint_short",
    );
    assert_eq!(v["complete"], true, "{v}");
    let c = &v["cells"][0];
    assert_eq!(c["method"], "footprint", "{v}");
    assert!(
        c["reference_min_scans"].is_null(),
        "table II has no figure: {c}"
    );
    let min = c["min_scans"].as_u64().expect("reliable at some size");
    assert!(min <= 10, "{c}");
    let reliable = c["sizes"]
        .as_array()
        .expect("sizes")
        .iter()
        .find(|s| s["reliable"] == true)
        .expect("a reliable size");
    assert_eq!(num(reliable, "successes"), 2.0, "{reliable}");
    assert!(num(&reliable["e_t_m"], "max") <= 3.0, "{reliable}");
    assert!(num(&reliable["e_r_deg"], "max") <= 5.0, "{reliable}");
    let targets = v["targets"].as_array().expect("targets");
    assert_eq!(targets.len(), 1, "{v}");
    assert!(
        targets[0]["target"]
            .as_str()
            .is_some_and(|t| t.starts_with("footprint registers reliably")),
        "{v}"
    );
    assert_eq!(targets[0]["met"], true, "{v}");
    assert_eq!(v["success"], true, "{v}");
}

#[test]
fn a_realization_table_i_does_not_have_is_refused_with_exit_2_naming_it() {
    let out = run(&[
        "sim",
        "tests/missions/bad_registration_method.toml",
        "--json",
        "--out",
        scratch("bad_registration").to_str().expect("utf-8"),
    ]);
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(
        err.contains("fpfh-icp") && err.contains("shot-fgr-gr"),
        "{err}"
    );
}

#[test]
fn a_registration_mission_refuses_the_options_it_cannot_honour() {
    for (flag, value) in [
        ("--record", "registration.rec"),
        ("--svg", "registration.svg"),
    ] {
        let out = run(&[
            "sim",
            "tests/missions/register_short.toml",
            flag,
            scratch(value).to_str().expect("utf-8"),
        ]);
        assert_eq!(out.status.code(), Some(2), "{flag}: {}", stderr(&out));
        assert!(stderr(&out).contains(flag), "{}", stderr(&out));
    }
}
