//! The pictures of an RCAMP mission: the radio map with both driven paths, and RSS over time.

use std::path::Path;

use ::pictures::{HeatGrid, NamedPath, RadioMapPicture, Series, SeriesPicture, palette};
use radio::wmg::RadioMap;

use crate::error::MissionError;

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
) -> Result<Vec<String>, MissionError> {
    let map = read_map(&out.join("rcamp").join("radio_map.csv"))?;
    let g = map.grid();
    let mut picture = RadioMapPicture::new(
        format!("{}: radio map of the RCAMP run", mission.name),
        HeatGrid::new(g.origin_m, g.resolution_m, g.nx, g.ny),
        map.mean().to_vec(),
        map.var().to_vec(),
    );
    picture.paths = vec![
        NamedPath::solid("baseline", baseline.driven.clone(), palette(0)),
        NamedPath::solid("RCAMP", rcamp.driven.clone(), palette(1)),
    ];
    picture.add_mission_world(mission);
    let rss = SeriesPicture::new(
        format!("{}: link RSS", mission.name),
        vec![
            Series {
                name: "baseline".into(),
                points: baseline.rss.clone(),
            },
            Series {
                name: "RCAMP".into(),
                points: rcamp.rss.clone(),
            },
        ],
        mission.radio.as_ref().map(|r| r.wifi.link.threshold_dbm),
    );
    let (map_png, rss_png) = (out.join("radio_map.png"), out.join("rss.png"));
    ::pictures::write(&map_png, &picture).map_err(|e| MissionError::Runtime(e.to_string()))?;
    ::pictures::write(&rss_png, &rss).map_err(|e| MissionError::Runtime(e.to_string()))?;
    Ok(vec![
        map_png.display().to_string(),
        rss_png.display().to_string(),
    ])
}

/// Reads the radio planner's dumped map (x,y,mean,var on a regular grid).
fn read_map(path: &Path) -> Result<RadioMap, MissionError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| MissionError::Runtime(format!("{}: cannot read: {e}", path.display())))?;
    let mut rows = Vec::new();
    for line in text.lines().skip(1) {
        let v: Vec<f64> = line.split(',').filter_map(|x| x.parse().ok()).collect();
        if v.len() == 4 {
            rows.push([v[0], v[1], v[2], v[3]]);
        }
    }
    let bad = || MissionError::Runtime(format!("{}: not a regular radio map", path.display()));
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
