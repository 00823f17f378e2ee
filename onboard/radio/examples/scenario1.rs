//! Annex B scenario 1 end to end: survey, WMG, RCAMP vs the shortest path, pictures.
//!
//! Run: `cargo run -p radio --example scenario1 -- OUT_DIR` (default: the system temp dir).
//! Writes `scenario1_map.png` (mean and variance with both paths and the AP) and
//! `scenario1_rss.png` (simulated RSS along each path at 0.5 m/s with the -85 dBm threshold).

use std::path::PathBuf;

use radio::geom::{GridSpec, sample_segment};
use radio::plot::{MapOverlay, PALETTE, Series, write_radio_map_png, write_rss_plot_png};
use radio::rcamp::{Objective, Rcamp, RcampConfig};
use radio::scenario::scenario1;
use radio::wmg::{Wmg, WmgConfig};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(std::env::temp_dir);
    let s = scenario1(0.25)?;
    // Learn the map online from the survey, hyperparameters by maximum likelihood.
    let mut wmg = Wmg::new(WmgConfig::default())?;
    for m in s.survey(0, 2.0, 1) {
        wmg.ingest(&m)?;
    }
    let layer = wmg.layer(radio::wmg::ANY_BSSID).ok_or("no layer")?;
    println!(
        "WMG: {} samples, {:?}",
        layer.grf().len(),
        layer.grf().hyper()
    );
    let grid = GridSpec {
        origin_m: [0.0, 0.0],
        resolution_m: 0.5,
        nx: 80,
        ny: 80,
    };
    let map = wmg.map(radio::wmg::ANY_BSSID, grid).ok_or("no map")?;

    let rc = Rcamp::new(s.terrain.clone(), RcampConfig::default());
    let plans = [
        ("rcamp", rc.plan(s.start, s.goal, &map, Objective::Rcamp)?),
        ("pp", rc.shortest_path(s.start, s.goal)?),
        (
            "hier",
            rc.plan(
                s.start,
                s.goal,
                &map,
                Objective::Hierarchical { rss_min_dbm: -78.0 },
            )?,
        ),
    ];
    let mut overlay = MapOverlay {
        aps: s.aps.iter().map(|a| a.position).collect(),
        ..MapOverlay::default()
    };
    overlay.add_terrain_obstacles(&s.terrain);
    let mut series = Vec::new();
    for (k, (name, p)) in plans.iter().enumerate() {
        let min = rc.path_min_rss(&p.waypoints, &map);
        println!(
            "{name:>6}: {:.1} m, predicted min {min:.1} dBm, {} expansions",
            p.length_m, p.expansions
        );
        overlay.paths.push((p.waypoints.clone(), PALETTE[k]));
        // 0.5 m/s, a reading every 0.5 m.
        let pts: Vec<_> = p
            .waypoints
            .windows(2)
            .flat_map(|w| sample_segment(w[0], w[1], 0.5).skip(1))
            .collect();
        let rss = pts
            .iter()
            .enumerate()
            .map(|(i, q)| (i as f64, s.true_rss(*q)))
            .collect();
        series.push(Series {
            label: name.to_string(),
            colour: PALETTE[k],
            points: rss,
        });
    }
    write_radio_map_png(&out.join("scenario1_map.png"), &map, &overlay)?;
    write_rss_plot_png(
        &out.join("scenario1_rss.png"),
        &series,
        Some(s.connected_above_dbm),
        720,
        360,
    )?;
    println!("pictures in {}", out.display());
    Ok(())
}
