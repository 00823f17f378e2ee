//! `onboard radio-planner`: the radio planner process of an RCAMP mission (WMG + RCAMP, or the
//! shortest-path baseline). On SIGTERM it writes what it learned into `--dump DIR`: the RSS log
//! it trained on (`rss_log.csv`, the `onboard wmg --log` format) and its final radio map
//! (`radio_map.csv`, columns x,y,mean,var, the `onboard wmg --out` format).

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use std::process::ExitCode;

use planners::radio_service::{
    RadioPlanner, RadioPlannerConfig, RadioPlannerKind, RadioService, terrain_for,
};
use radio::GridSpec;
use radio::tool::csv::{RssLogWriter, write_predictions};
use radio::wmg::{MaxOverLayers, RssField};

use crate::error::CliError;
use crate::{paths, signals};

/// Cell of the dumped radio map, m (fine enough for a picture of a 40 m site).
const MAP_CELL_M: f64 = 0.5;

/// Runs the radio planner of `kind` for the mission until SIGTERM, then writes `dump`.
pub fn main(
    mission_path: &Path,
    ns: &str,
    kind: RadioPlannerKind,
    dump: Option<&Path>,
) -> Result<ExitCode, CliError> {
    signals::install();
    let (mission, robot) = settings::load_mission(mission_path)?;
    let rc = mission
        .rcamp
        .as_ref()
        .ok_or_else(|| CliError::Runtime("the mission has no [rcamp] section".into()))?;
    let floor_dbm = mission
        .radio
        .as_ref()
        .map_or(-95.0, |r| r.channel.sensitivity_dbm);
    let terrain = terrain_for(&mission, rc, robot.geometry.radius_m).map_err(CliError::Runtime)?;
    let cfg =
        RadioPlannerConfig::for_mission(&mission, kind, floor_dbm).map_err(CliError::Runtime)?;
    let state = RadioPlanner::new(cfg, terrain).map_err(CliError::Runtime)?;
    let iox = paths::iceoryx2_config(mission_path);
    let node = ipc::open_node(
        &format!("radio-planner-{}", std::process::id()),
        iox.as_deref(),
    )?;
    let mut service = RadioService::open(&node, ns, &robot.name, state)?;
    planners::serve(&mut service, signals::stop_flag());
    if let Some(dir) = dump {
        write_dump(&service.into_planner(), dir)
            .map_err(|e| CliError::Runtime(format!("{}: cannot write: {e}", dir.display())))?;
    }
    Ok(ExitCode::SUCCESS)
}

fn write_dump(state: &RadioPlanner, dir: &Path) -> std::io::Result<()> {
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
    let field = MaxOverLayers::new(&layers, state.wmg().version());
    let points: Vec<_> = grid.centers().collect();
    let rows: Vec<_> = points
        .iter()
        .copied()
        .zip(field.predict_many(&points))
        .collect();
    write_predictions(
        BufWriter::new(File::create(dir.join("radio_map.csv"))?),
        &rows,
    )
}
