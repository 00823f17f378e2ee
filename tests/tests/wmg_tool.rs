//! The offline wireless map tool on a synthetic log-distance trace.

use mission_tests::{last_json, run, scratch, stderr};

/// RSS of an AP at (10, 10): RSS_d0 = -30 dBm at 1 m, eta = 3 (annex B eq. 1), plus a
/// deterministic ±1.5 dB ripple standing in for shadowing.
fn rss(x: f64, y: f64) -> f64 {
    let d = (x - 10.0).hypot(y - 10.0).max(1.0);
    -30.0 - 30.0 * d.log10() + 1.5 * (0.7 * x).sin() * (0.5 * y).cos()
}

#[test]
fn wmg_fits_a_logged_trace_and_predicts_with_variance() {
    let log = scratch("rss.csv");
    let points = scratch("points.csv");
    let out = scratch("out.csv");
    let mut text = String::from("t,x,y,rss_dbm\n");
    // A lawn-mower drive over 20 m x 20 m, one sample every 0.5 m.
    let mut t = 0.0;
    for row in 0..9 {
        let y = 2.0 + 2.0 * row as f64;
        for k in 0..33 {
            let x = if row % 2 == 0 {
                2.0 + 0.5 * k as f64
            } else {
                18.0 - 0.5 * k as f64
            };
            text.push_str(&format!("{t:.1},{x:.2},{y:.2},{:.2}\n", rss(x, y)));
            t += 0.5;
        }
    }
    std::fs::write(&log, text).expect("log");
    std::fs::write(&points, "x,y\n5.0,5.0\n15.0,12.0\n10.5,9.5\n40.0,40.0\n").expect("points");
    let (l, p, o) = (
        log.to_str().expect("utf-8"),
        points.to_str().expect("utf-8"),
        out.to_str().expect("utf-8"),
    );

    for extra in [&[][..], &["--hyper", "-60,10,4,1.5"][..]] {
        let mut args = vec!["wmg", "--log", l, "--predict", p, "--out", o];
        args.extend_from_slice(extra);
        let res = run(&args);
        assert_eq!(res.status.code(), Some(0), "{}", stderr(&res));
        let csv = std::fs::read_to_string(&out).expect("out");
        let mut lines = csv.lines();
        assert_eq!(lines.next(), Some("x,y,mean,var"));
        let rows: Vec<Vec<f64>> = lines
            .map(|l| l.split(',').map(|v| v.parse().expect("number")).collect())
            .collect();
        assert_eq!(rows.len(), 4);
        for r in &rows[..3] {
            assert!(
                (r[2] - rss(r[0], r[1])).abs() < 3.0,
                "{extra:?}: predicted {} at ({}, {}), truth {}",
                r[2],
                r[0],
                r[1],
                rss(r[0], r[1])
            );
        }
        // Far outside the data the field falls back to its prior: larger variance.
        assert!(
            rows[3][3] > 4.0 * rows[0][3],
            "{extra:?}: variance {} far vs {} near",
            rows[3][3],
            rows[0][3]
        );
    }

    std::fs::write(&log, "t,x,y,rss_dbm\n0,1,1,-50\n1,2,oops,-51\n").expect("bad log");
    let res = run(&["wmg", "--log", l, "--out", o]);
    assert_eq!(res.status.code(), Some(2));
    assert!(
        stderr(&res).contains(":3:"),
        "names the line: {}",
        stderr(&res)
    );
    for f in [log, points, out] {
        let _ = std::fs::remove_file(f);
    }
}

#[test]
fn wmg_says_how_many_samples_it_kept_and_can_keep_them_all() {
    let log = scratch("wmg_dupes.csv");
    // 60 rows at 30 positions: each position logged twice, 0.1 m apart along x.
    let mut text = String::from("t,x,y,rss_dbm\n");
    for k in 0..60 {
        let x = (k / 2) as f64 * 0.1;
        text.push_str(&format!("{k},{x},1.0,{:.2}\n", rss(x, 1.0)));
    }
    std::fs::write(&log, text).expect("log");
    let out = scratch("wmg_dupes_out.csv");
    let (l, o) = (log.to_str().expect("utf-8"), out.to_str().expect("utf-8"));
    let thinned = run(&["wmg", "--log", l, "--out", o, "--json"]);
    assert_eq!(thinned.status.code(), Some(0), "{}", stderr(&thinned));
    let j = last_json(&thinned);
    let kept = j["layers"][0]["samples_kept"].as_u64().expect("kept");
    assert_eq!(j["layers"][0]["rows"], 60);
    assert!(kept < 60, "0.5 m spacing over 3 m keeps few: {kept}");
    assert!(
        stderr(&thinned).contains("thinning left out"),
        "{}",
        stderr(&thinned)
    );
    let all = run(&[
        "wmg",
        "--log",
        l,
        "--out",
        o,
        "--json",
        "--min-spacing",
        "0",
        "--max-samples",
        "0",
    ]);
    assert_eq!(all.status.code(), Some(0), "{}", stderr(&all));
    assert_eq!(last_json(&all)["layers"][0]["samples_kept"], 60);
    let bad = run(&["wmg", "--log", l, "--out", o, "--min-spacing=-1"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(stderr(&bad).contains("--min-spacing"), "{}", stderr(&bad));
}
