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
pub fn read_map(path: &Path) -> Result<RadioMap, MissionError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| MissionError::Runtime(format!("{}: cannot read: {e}", path.display())))?;
    radio::tool::csv::parse_radio_map(&text, path).map_err(|e| MissionError::Runtime(e.to_string()))
}
