//! RSS logs, query points, radio maps, `--hyper` values and terrain specs are outside text: a seeded
//! mutation loop (a few thousand damaged copies each, on the stable toolchain, as part of
//! `cargo test`; the same checks as the `rss_csv` fuzz target) never panics a parser, every
//! row read is finite and survives a write and a second read, and every refusal names its line.

use std::path::Path;

use radio::terrain::Terrain;
use radio::tool::csv::{
    RssLogWriter, parse_points, parse_radio_map, parse_rss_log, write_predictions,
};
use radio::tool::parse_hyper;
use radio::wmg::{Measurement, Prediction, RssField};
use testkit::Mutator;

const TOKENS: &[&[u8]] = &[
    b",",
    b"\"",
    b"\"\"",
    b"\n",
    b"\r\n",
    b"#",
    b" ",
    b"1e308",
    b"-1e400",
    b"nan",
    b"inf",
    b"-",
    b".",
    b"0",
    b"t",
    b"bssid",
    b"x,y\n",
    b"\xc3\xa9",
];

/// The body of the `rss_csv` fuzz target.
fn csv_checks(text: &str) -> bool {
    let path = Path::new("FUZZ.csv");
    let lines = text.lines().count().max(1);
    let read = match parse_rss_log(text, path) {
        Ok(rows) => {
            assert!(!rows.is_empty());
            let mut w = RssLogWriter::new(Vec::new(), true).expect("in memory");
            for m in &rows {
                assert!(m.t_s.is_finite() && m.rss_dbm.is_finite());
                assert!(m.position.iter().all(|v| v.is_finite()));
                w.write(m).expect("finite rows are written");
            }
            let again = String::from_utf8(w.into_inner().expect("in memory")).expect("utf-8");
            assert_eq!(parse_rss_log(&again, path).expect("reads back"), rows);
            true
        }
        Err(e) => {
            assert!((1..=lines + 1).contains(&e.line), "{e}");
            false
        }
    };
    if let Err(e) = parse_points(text, path) {
        assert!((1..=lines + 1).contains(&e.line), "{e}");
    }
    read | map_checks(text)
}

/// The radio-map part of the fuzz target: a full grid, or a refusal naming a line.
fn map_checks(text: &str) -> bool {
    let lines = text.lines().count().max(1);
    match parse_radio_map(text, Path::new("FUZZ.csv")) {
        Ok(map) => {
            assert!(map.grid().len() >= 4);
            assert_eq!(map.mean().len(), map.grid().len());
            assert!(map.var().iter().all(|v| *v >= 0.0));
            assert!(map.prior_var() > 0.0);
            true
        }
        Err(e) => {
            assert!((1..=lines + 1).contains(&e.line), "{e}");
            false
        }
    }
}

fn seed_map() -> String {
    let rows: Vec<_> = (0..12)
        .map(|k| {
            (
                [0.25 + 0.5 * (k % 4) as f64, 0.25 + 0.5 * (k / 4) as f64],
                Prediction {
                    mean_dbm: -50.0 - k as f64,
                    var_db2: 0.5 * k as f64,
                },
            )
        })
        .collect();
    let mut out = Vec::new();
    write_predictions(&mut out, &rows).expect("in memory");
    String::from_utf8(out).expect("utf-8")
}

fn seed_log() -> String {
    let mut w = RssLogWriter::new(Vec::new(), true).expect("in memory");
    for k in 0..12 {
        w.write(&Measurement {
            t_s: 0.2 * k as f64,
            position: [1.0 + 0.1 * k as f64, -2.5],
            rss_dbm: -60.0 - k as f64,
            bssid: (k % 3 != 0).then(|| format!("02:00:00:00:00:0{}", k % 2)),
        })
        .expect("row");
    }
    String::from_utf8(w.into_inner().expect("in memory")).expect("utf-8")
}

#[test]
fn damaged_rss_logs_and_points_never_panic() {
    let seeds = [
        seed_log(),
        "# points\nx,y\n1.0,2.0\n-3.5,4e2\n\n\"5\",6\n".to_string(),
        seed_map(),
    ];
    let mut m = Mutator(0x2545_f491_4f6c_dd1d);
    let (mut n, mut read) = (0, 0);
    for s in &seeds {
        assert!(csv_checks(s) || s.contains("points"));
        for _ in 0..2000 {
            if let Ok(t) = String::from_utf8(m.mutate(s.as_bytes(), TOKENS)) {
                read += usize::from(csv_checks(&t));
                n += 1;
            }
        }
    }
    assert!(n > 3000 && read > 100, "{n} mutants, {read} read");
}

#[test]
fn damaged_hyper_values_never_panic() {
    let mut m = Mutator(0x9e37_79b9_7f4a_7c15);
    let mut ok = 0;
    for _ in 0..3000 {
        if let Ok(t) = String::from_utf8(m.mutate(b"-70, 12, 4, 1.5", TOKENS)) {
            match parse_hyper(&t) {
                Ok(_) => ok += 1,
                Err(e) => assert!(!e.to_string().is_empty()),
            }
        }
    }
    assert!(ok > 0);
}

#[test]
fn damaged_terrain_specs_never_panic() {
    let spec = br#"{"size_m": [20.0, 10.0], "resolution_m": 0.25, "primitives": [
        {"shape": "rect", "min_m": [2.0, 2.0], "max_m": [4.0, 4.0], "class": "grass"},
        {"shape": "circle", "center_m": [7.0, 3.0], "radius_m": 1.0, "class": "rubble", "roughness_m": 0.05},
        {"shape": "wall", "from_m": [10.0, 0.0], "to_m": [10.0, 8.0], "thickness_m": 0.2}]}"#;
    let tokens: &[&[u8]] = &[
        b"{", b"}", b"[", b"]", b",", b":", b"\"", b"1e308", b"-1", b"0", b"null",
    ];
    let mut m = Mutator(0x5851_f42d_4c95_7f2d);
    let (mut ok, mut n) = (0, 0);
    for _ in 0..3000 {
        if let Ok(t) = String::from_utf8(m.mutate(spec, tokens)) {
            n += 1;
            if let Ok(terrain) = Terrain::from_json(&t) {
                ok += 1;
                let _ = terrain.clearance([5.0, 5.0]);
            }
        }
    }
    assert!(n > 2000 && ok > 0, "{n} mutants, {ok} parsed");
}
