//! The pictures of an RCAMP mission: the radio map with both driven paths, and RSS over time.

use std::path::Path;

use radio::plot::{MapOverlay, Rgb, Series, write_radio_map_png, write_rss_plot_png};
use radio::wmg::RadioMap;

use crate::error::CliError;

/// Colours of the two runs in the pictures.
const RCAMP_COLOUR: Rgb = [40, 200, 60];
const BASELINE_COLOUR: Rgb = [60, 120, 255];

/// What one run leaves for the pictures.
#[derive(Default)]
pub struct Trace {
    /// True positions every 0.1 s, m.
    pub driven: Vec<[f64; 2]>,
    /// (mission time s, link RSS dBm) per sample; -100 where the link was down.
    pub rss: Vec<(f64, f64)>,
}

/// The radio map of the RCAMP run with both driven paths and the APs, and RSS over time.
pub fn draw(
    mission: &settings::MissionConfig,
    out: &Path,
    rcamp: &Trace,
    baseline: &Trace,
) -> Result<Vec<String>, CliError> {
    let mut pictures = Vec::new();
    let map_csv = out.join("rcamp").join("radio_map.csv");
    let map = read_map(&map_csv)?;
    let mut overlay = MapOverlay {
        paths: vec![
            (baseline.driven.clone(), BASELINE_COLOUR),
            (rcamp.driven.clone(), RCAMP_COLOUR),
        ],
        ..MapOverlay::default()
    };
    if let Some(r) = &mission.radio {
        overlay.aps = r.aps.iter().map(|a| [a.x_m, a.y_m]).collect();
    }
    for o in mission.world.initial_obstacles() {
        if let settings::world::Obstacle::Polygon(p) = o {
            let xs = p.points.iter().map(|q| q[0]);
            let ys = p.points.iter().map(|q| q[1]);
            overlay.obstacles.push([
                [
                    xs.clone().fold(f64::MAX, f64::min),
                    ys.clone().fold(f64::MAX, f64::min),
                ],
                [xs.fold(f64::MIN, f64::max), ys.fold(f64::MIN, f64::max)],
            ]);
        }
    }
    let map_png = out.join("radio_map.png");
    write_radio_map_png(&map_png, &map, &overlay)
        .map_err(|e| CliError::Runtime(format!("{}: {e}", map_png.display())))?;
    pictures.push(map_png.display().to_string());
    let rss_png = out.join("rss.png");
    let threshold = mission.radio.as_ref().map(|r| r.wifi.link.threshold_dbm);
    write_rss_plot_png(
        &rss_png,
        &[
            Series {
                label: "baseline".into(),
                colour: BASELINE_COLOUR,
                points: baseline.rss.clone(),
            },
            Series {
                label: "rcamp".into(),
                colour: RCAMP_COLOUR,
                points: rcamp.rss.clone(),
            },
        ],
        threshold,
        800,
        300,
    )
    .map_err(|e| CliError::Runtime(format!("{}: {e}", rss_png.display())))?;
    pictures.push(rss_png.display().to_string());
    Ok(pictures)
}

/// Reads the radio planner's dumped map (x,y,mean,var on a regular grid).
fn read_map(path: &Path) -> Result<RadioMap, CliError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::Runtime(format!("{}: cannot read: {e}", path.display())))?;
    let mut rows = Vec::new();
    for line in text.lines().skip(1) {
        let v: Vec<f64> = line.split(',').filter_map(|x| x.parse().ok()).collect();
        if v.len() == 4 {
            rows.push([v[0], v[1], v[2], v[3]]);
        }
    }
    let bad = || CliError::Runtime(format!("{}: not a regular radio map", path.display()));
    let mut xs: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    let mut ys: Vec<f64> = rows.iter().map(|r| r[1]).collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    ys.sort_by(f64::total_cmp);
    ys.dedup();
    if xs.len() < 2 || ys.len() < 2 || xs.len() * ys.len() != rows.len() {
        return Err(bad());
    }
    let grid = radio::GridSpec::covering(
        [xs[0], ys[0]],
        [xs[xs.len() - 1], ys[ys.len() - 1]],
        xs.len(),
        ys.len(),
    );
    let mut mean = vec![f64::NAN; grid.len()];
    let mut var = vec![f64::NAN; grid.len()];
    for r in &rows {
        let (i, j) = grid.cell_of([r[0], r[1]]).ok_or_else(bad)?;
        let k = grid.index(i, j);
        mean[k] = r[2];
        var[k] = r[3];
    }
    let prior = var
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    RadioMap::from_parts(grid, mean, var, prior.max(1e-9)).ok_or_else(bad)
}
