//! Annex B scenario 1 end to end: survey, WMG, RCAMP vs the shortest path, pictures.
//!
//! Run: `cargo run -p radio --example scenario1 -- OUT_DIR` (default: the system temp dir).
//! Writes `scenario1_map.png` (mean and variance with both paths and the AP) and
//! `scenario1_rss.png` (simulated RSS along each path at 0.5 m/s with the -85 dBm threshold).

use std::path::PathBuf;

use pictures::{HeatGrid, NamedPath, RadioMapPicture, Series, SeriesPicture, palette};
use radio::geom::{GridSpec, sample_segment};
use radio::rcamp::{Objective, Rcamp, RcampConfig};
use radio::scenario::{SCENARIO1_BUILDING, scenario1};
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
    let mut picture = RadioMapPicture::new(
        "annex B scenario 1: WMG radio map",
        HeatGrid::new(grid.origin_m, grid.resolution_m, grid.nx, grid.ny),
        map.mean().to_vec(),
        map.var().to_vec(),
    );
    picture.aps = s.aps.iter().map(|a| a.position).collect();
    let (b0, b1) = SCENARIO1_BUILDING;
    picture.buildings = vec![vec![b0, [b1[0], b0[1]], b1, [b0[0], b1[1]]]];
    let mut series = Vec::new();
    for (k, (name, p)) in plans.iter().enumerate() {
        let min = rc.path_min_rss(&p.waypoints, &map);
        println!(
            "{name:>6}: {:.1} m, predicted min {min:.1} dBm, {} expansions",
            p.length_m, p.expansions
        );
        picture
            .paths
            .push(NamedPath::solid(*name, p.waypoints.clone(), palette(k)));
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
            name: name.to_string(),
            points: rss,
        });
    }
    pictures::write(&out.join("scenario1_map.png"), &picture)?;
    // One reading every 0.5 m at 0.5 m/s: the sample index is the time in seconds.
    let rss = SeriesPicture::new(
        "annex B scenario 1: true RSS along each plan",
        series,
        Some(s.connected_above_dbm),
    );
    pictures::write(&out.join("scenario1_rss.png"), &rss)?;
    println!("pictures in {}", out.display());
    Ok(())
}
