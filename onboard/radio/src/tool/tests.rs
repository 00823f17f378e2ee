//! The map tool end to end on files.

use std::fs;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::*;
use crate::radio_model::LogDistanceAp;

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("radio-tool-{}-{name}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).expect("temp dir");
    d
}

/// A lawn-mower log over 20 m × 12 m from `aps`, one row per AP per position.
fn write_log(path: &Path, aps: &[(&str, LogDistanceAp)], seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut w = RssLogWriter::new(fs::File::create(path).expect("create log"), aps.len() > 1)
        .expect("header");
    let mut t = 0.0;
    for row in 0..7 {
        for k in 0..=40 {
            let x = if row % 2 == 0 {
                k as f64 * 0.5
            } else {
                20.0 - k as f64 * 0.5
            };
            let p = [x, row as f64 * 2.0 + 0.3 * (rng.random::<f64>() - 0.5)];
            for (name, ap) in aps {
                let bssid = (aps.len() > 1).then(|| name.to_string());
                w.write(&Measurement {
                    t_s: t,
                    position: p,
                    rss_dbm: ap.sample(p, None, &mut rng),
                    bssid,
                })
                .expect("write");
            }
            t += 0.5;
        }
    }
    w.into_inner().expect("flush");
}

fn read_out(path: &Path) -> Vec<[f64; 4]> {
    let text = fs::read_to_string(path).expect("OUT.csv written");
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("x,y,mean,var"));
    lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|f| f.parse().expect("number")).collect();
            [v[0], v[1], v[2], v[3]]
        })
        .collect()
}

#[test]
fn fits_a_log_and_predicts_given_points() {
    let d = dir("points");
    let ap = LogDistanceAp {
        position: [25.0, 6.0],
        noise_sigma_db: 1.0,
        ..LogDistanceAp::default()
    };
    let log = d.join("LOG.csv");
    write_log(&log, &[("", ap)], 1);
    let points = d.join("POINTS.csv");
    fs::write(&points, "x,y\n2,2\n10,6\n18,10\n").expect("write points");
    let mut args = WmgArgs::new(&log, d.join("OUT.csv"));
    args.predict = Some(points);
    args.fit.optimiser.restarts = 0;
    let report = run_wmg(&args).expect("runs");
    assert_eq!(report.points_written, 3);
    assert_eq!(report.layers.len(), 1);
    assert!(!report.layers[0].given_hyper);
    let out = read_out(&args.out);
    for row in &out {
        let truth = ap.mean_rss([row[0], row[1]], None);
        assert!((row[2] - truth).abs() < 2.0, "{row:?} vs {truth}");
        assert!(
            row[3] >= 0.0 && row[3] < 2.0,
            "inside the survey the variance is small: {row:?}"
        );
    }
    let _ = fs::remove_dir_all(d);
}

#[test]
fn given_hyperparameters_are_used_as_they_are_and_the_grid_covers_the_log() {
    let d = dir("hyper");
    let a = LogDistanceAp {
        position: [0.0, 6.0],
        noise_sigma_db: 1.0,
        ..LogDistanceAp::default()
    };
    let b = LogDistanceAp {
        position: [20.0, 6.0],
        noise_sigma_db: 1.0,
        ..LogDistanceAp::default()
    };
    let log = d.join("LOG.csv");
    write_log(&log, &[("aa", a), ("bb", b)], 2);
    let mut args = WmgArgs::new(&log, d.join("OUT.csv"));
    args.hyper = Some(parse_hyper("-70, 12, 4, 1.5").expect("valid"));
    args.want_map = true;
    let report = run_wmg(&args).expect("runs");
    assert_eq!(report.layers.len(), 2);
    for l in &report.layers {
        assert!(l.given_hyper);
        assert_eq!(
            l.grf.hyper(),
            Hyper {
                mean_dbm: -70.0,
                sigma_c_db: 12.0,
                sigma_w_m: 4.0,
                sigma_n_db: 1.5
            }
        );
    }
    let grid = report.grid.expect("default grid");
    let out = read_out(&args.out);
    assert_eq!(out.len(), grid.len());
    let (xmin, xmax) = out
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), r| {
            (a.min(r[0]), b.max(r[0]))
        });
    assert!(
        xmin < 0.0 && xmax > 20.0,
        "grid covers the log with a margin: {xmin}..{xmax}"
    );
    // The strongest layer wins: near each AP its own signal.
    let near = |x: f64| {
        out.iter()
            .min_by(|p, q| {
                ((p[0] - x).abs() + (p[1] - 6.0).abs())
                    .total_cmp(&((q[0] - x).abs() + (q[1] - 6.0).abs()))
            })
            .copied()
    };
    let west = near(1.0).expect("rows");
    assert!(
        (west[2] - a.mean_rss([west[0], west[1]], None)).abs() < 3.0,
        "{west:?}"
    );
    let east = near(19.0).expect("rows");
    assert!(
        (east[2] - b.mean_rss([east[0], east[1]], None)).abs() < 3.0,
        "{east:?}"
    );
    let map = report.map.as_ref().expect("map wanted");
    assert_eq!(*map.grid(), grid);
    assert_eq!(report.log_points.len(), 7 * 41 * 2);
    // Selecting one BSSID, and one that is absent.
    args.bssid = Some("bb".into());
    args.want_map = false;
    assert_eq!(run_wmg(&args).expect("runs").layers.len(), 1);
    args.bssid = Some("cc".into());
    assert!(matches!(run_wmg(&args), Err(ToolError::NoSuchBssid { .. })));
    let _ = fs::remove_dir_all(d);
}

#[test]
fn bad_inputs_name_the_file_line_and_reason() {
    let d = dir("bad");
    let log = d.join("LOG.csv");
    fs::write(&log, "t,x,y,rss_dbm\n0,0,0,-50\n1,1,0,-51\n2,2,zero,-52\n").expect("write");
    let e = run_wmg(&WmgArgs::new(&log, d.join("OUT.csv"))).expect_err("must fail");
    let msg = e.to_string();
    assert!(msg.contains("LOG.csv:4:") && msg.contains("\"y\""), "{msg}");
    let missing =
        run_wmg(&WmgArgs::new(d.join("NOPE.csv"), d.join("OUT.csv"))).expect_err("must fail");
    assert!(matches!(missing, ToolError::Io { .. }) && missing.to_string().contains("NOPE.csv"));
    fs::write(&log, "t,x,y,rss_dbm\n0,0,0,-50\n1,1,0,-51\n2,2,0,-52\n").expect("write");
    let points = d.join("POINTS.csv");
    fs::write(&points, "x,y\n1,2\n3\n").expect("write");
    let mut args = WmgArgs::new(&log, d.join("OUT.csv"));
    args.predict = Some(points);
    args.hyper = Some(Hyper::default());
    let msg = run_wmg(&args).expect_err("must fail").to_string();
    assert!(
        msg.contains("POINTS.csv:3:") && msg.contains("1 fields"),
        "{msg}"
    );
    for bad in ["1,2,3", "a,1,1,1", "-70,0,1,1", "-70,1,1,1,1"] {
        assert!(
            matches!(parse_hyper(bad), Err(ToolError::Hyper { .. })),
            "{bad}"
        );
    }
    let _ = fs::remove_dir_all(d);
}

#[test]
fn thinning_keeps_spacing_and_the_cap() {
    let pts: Vec<Point> = (0..1000).map(|k| [k as f64 * 0.05, 0.0]).collect();
    let keep = thin(&pts, 0.5, 1000);
    assert!(
        keep.windows(2)
            .all(|w| pts[w[1]][0] - pts[w[0]][0] >= 0.5 - 1e-9)
    );
    assert!((95..=100).contains(&keep.len()), "{}", keep.len());
    assert!(thin(&pts, 0.5, 30).len() <= 30);
}

#[test]
fn no_spacing_and_no_cap_keep_every_row_even_duplicates() {
    let pts: Vec<Point> = (0..200).map(|k| [(k / 2) as f64 * 0.01, 0.0]).collect();
    assert_eq!(thin(&pts, 0.0, 0), (0..200).collect::<Vec<_>>());
    // A cap without spacing still ends, within the cap.
    let capped = thin(&pts, 0.0, 50);
    assert!(!capped.is_empty() && capped.len() <= 50, "{}", capped.len());
}
