//! The layout benchmark's upper bound: RCAMP planning on the simulator's true mean RSS field
//! (path loss, walls and shadowing of the link adapter's APs; no fading), written as a radio map
//! for the radio planner's `--oracle-map`. Only the benchmark's third run uses it.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use radio::GridSpec;
use radio::tool::csv::write_predictions;
use radio::wmg::Prediction;
use settings::MissionConfig;

use crate::error::MissionError;
use crate::sim::SharedWifi;

/// Cell of the true map, m (the planner's dumped maps use the same).
const CELL_M: f64 = 0.5;
/// Where no AP is heard, dBm (below every adapter's sensitivity).
const UNHEARD_DBM: f64 = -120.0;

/// Writes the true mean field at mission start over the world into `dir/true_mean.csv`.
pub fn write_true_map(
    mission: &MissionConfig,
    wifi: &SharedWifi,
    dir: &Path,
) -> Result<PathBuf, MissionError> {
    let b = &mission.world.bounds;
    let nx = ((b.max_x - b.min_x) / CELL_M).round().max(2.0) as usize;
    let ny = ((b.max_y - b.min_y) / CELL_M).round().max(2.0) as usize;
    let h = 0.5 * CELL_M;
    let grid = GridSpec::covering(
        [b.min_x + h, b.min_y + h],
        [b.max_x - h, b.max_y - h],
        nx,
        ny,
    );
    let wifi = wifi
        .get()
        .ok_or_else(|| MissionError::Runtime("the simulated adapters are in use".into()))?;
    let sim = wifi.sim().ok_or_else(|| {
        MissionError::Usage("the oracle needs the simulated radio (a [radio] section)".into())
    })?;
    let rows: Vec<_> = grid
        .centers()
        .map(|p| {
            let mean = sim.link_mean_dbm(p, 0).unwrap_or(UNHEARD_DBM);
            (
                p,
                Prediction {
                    mean_dbm: mean,
                    var_db2: 0.0,
                },
            )
        })
        .collect();
    let io = |e: std::io::Error| MissionError::Runtime(format!("{}: {e}", dir.display()));
    std::fs::create_dir_all(dir).map_err(io)?;
    let path = dir.join("true_mean.csv");
    write_predictions(BufWriter::new(File::create(&path).map_err(io)?), &rows).map_err(io)?;
    Ok(path)
}
