//! What the radio planner learned, written when it stops: the RSS log it trained on
//! (`rss_log.csv`, the `onboard wmg --log` format) and its final radio map (`radio_map.csv`,
//! columns x,y,mean,var, the `onboard wmg --out` format), and the fitted path-loss models
//! (`path_loss_model.json`) when the map extrapolates.

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use radio::GridSpec;
use radio::tool::csv::{RssLogWriter, write_predictions};
use radio::wmg::{MaxOverFields, MaxOverLayers, RssField};

use crate::radio_service::RadioPlanner;

/// Cell of the dumped radio map, m (fine enough for a picture of a 40 m site).
const MAP_CELL_M: f64 = 0.5;

/// Writes `state`'s RSS log and radio map into `dir` (created if missing).
pub fn write_dump(state: &RadioPlanner, dir: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let mut log = RssLogWriter::new(BufWriter::new(File::create(dir.join("rss_log.csv"))?), true)?;
    for m in state.log() {
        log.write(m)?;
    }
    log.into_inner()?;
    let g = *state.terrain().grid();
    let hi = g.max_corner();
    let nx = ((hi[0] - g.origin_m[0]) / MAP_CELL_M).round().max(1.0) as usize;
    let ny = ((hi[1] - g.origin_m[1]) / MAP_CELL_M).round().max(1.0) as usize;
    let h = 0.5 * MAP_CELL_M;
    let grid = GridSpec::covering(
        [g.origin_m[0] + h, g.origin_m[1] + h],
        [hi[0] - h, hi[1] - h],
        nx,
        ny,
    );
    let layers: Vec<_> = state.wmg().layer_refs();
    let plain = MaxOverLayers::new(&layers, state.wmg().version());
    let extrapolated = MaxOverFields::new(
        state
            .extrapolated()
            .values()
            .map(|m| &m.map as &dyn RssField)
            .collect(),
        state.wmg().version(),
    );
    // The map the planner planned on: the extrapolated one when it had one.
    let field: &dyn RssField = if state.extrapolated().is_empty() {
        &plain
    } else {
        &extrapolated
    };
    let points: Vec<_> = grid.centers().collect();
    let rows: Vec<_> = points
        .iter()
        .copied()
        .zip(field.predict_many(&points))
        .collect();
    let models: std::collections::BTreeMap<_, _> = state
        .extrapolated()
        .iter()
        .map(|(b, m)| (b.clone(), &m.model))
        .collect();
    if !models.is_empty() {
        let json = serde_json::to_string_pretty(&models)
            .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e))?;
        std::fs::write(dir.join("path_loss_model.json"), json)?;
    }
    write_predictions(
        BufWriter::new(File::create(dir.join("radio_map.csv"))?),
        &rows,
    )
}
