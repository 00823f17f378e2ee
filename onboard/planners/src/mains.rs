//! The planner processes' mains: load the mission, build the planner, open the iceoryx2 node and
//! serve until the stop flag is set (SIGTERM, in the `onboard` command).

use std::path::Path;
use std::sync::atomic::AtomicBool;

use ipc::{IpcError, IpcNode};

use crate::astar_service::{AstarService, PlannerState};
use crate::deform_service::{DeformService, DeformState};
use crate::error::PlannersError;
use crate::explore_service::{ExploreService, ExploreState, MeshOutput, explore_config};
use crate::formation_mission::{mission_world, plan_config};
use crate::formation_service::FormationService;
use crate::grid::OccupancyGrid;
use crate::radio_dump::write_dump;
use crate::radio_service::{
    RadioPlanner, RadioPlannerConfig, RadioPlannerKind, RadioService, terrain_for,
};
use crate::serve::serve;
use crate::xview_service::{XviewService, XviewState, estimator_config};

/// Sensitivity floor the radio planner assumes when the mission has no `[radio]` section, dBm
/// (a common WiFi adapter sensitivity; the number it has always used).
const DEFAULT_FLOOR_DBM: f64 = -95.0;

/// What every planner process is started with.
#[derive(Debug, Clone, Copy)]
pub struct ProcessArgs<'a> {
    /// The mission file.
    pub mission: &'a Path,
    /// iceoryx2 namespace of the run.
    pub namespace: &'a str,
    /// The iceoryx2 configuration file (`None`: iceoryx2's defaults).
    pub iceoryx2_config: Option<&'a Path>,
    /// Set when the process should stop.
    pub stop: &'a AtomicBool,
}

impl ProcessArgs<'_> {
    /// This process's node, named `role-PID`.
    fn open_node(&self, role: &str) -> Result<IpcNode, IpcError> {
        ipc::open_node(
            &format!("{role}-{}", std::process::id()),
            self.iceoryx2_config,
        )
    }
}

/// The mission's section `key`, which `planner` cannot do without.
fn needed<'m, T>(
    args: &ProcessArgs,
    section: Option<&'m T>,
    key: &str,
    planner: &str,
) -> Result<&'m T, PlannersError> {
    section.ok_or_else(|| {
        PlannersError::mission(
            args.mission,
            key,
            format!("missing (the {planner} needs it)"),
        )
    })
}

/// The A* planner process (`onboard planner`): plans on the mission's obstacles inflated by the
/// robot's radius until stopped.
pub fn astar_planner(args: &ProcessArgs) -> Result<(), PlannersError> {
    let (mission, robot) = settings::load_mission(args.mission)?;
    let inflation = robot.geometry.radius_m + mission.planner.inflation_margin_m;
    let grid = OccupancyGrid::new(
        mission.world.bounds,
        mission.planner.resolution_m,
        inflation,
        &mission.world.initial_obstacles(),
    );
    let node = args.open_node("planner")?;
    let state = PlannerState::new(grid);
    let mut service = AstarService::open(&node, args.namespace, &robot.name, state)?;
    serve(&mut service, args.stop);
    Ok(())
}

/// The radio planner process of an RCAMP mission (`onboard radio-planner`): WMG + RCAMP, or the
/// shortest-path baseline, until stopped; then it writes what it learned into `dump`
/// ([`crate::radio_dump`]).
pub fn radio_planner(
    args: &ProcessArgs,
    kind: RadioPlannerKind,
    dump: Option<&Path>,
    oracle_map: Option<&Path>,
) -> Result<(), PlannersError> {
    let (mission, robot) = settings::load_mission(args.mission)?;
    let rc = needed(args, mission.rcamp.as_ref(), "rcamp", "radio planner")?;
    let floor_dbm = mission
        .radio
        .as_ref()
        .map_or(DEFAULT_FLOOR_DBM, |r| r.channel.sensitivity_dbm);
    let build = |reason: String| PlannersError::Build {
        path: args.mission.to_path_buf(),
        planner: "radio planner",
        reason,
    };
    let terrain = terrain_for(&mission, rc, robot.geometry.radius_m).map_err(build)?;
    let mut cfg = RadioPlannerConfig::for_mission(&mission, kind, floor_dbm).map_err(build)?;
    if let Some(path) = oracle_map {
        if kind != RadioPlannerKind::Rcamp {
            return Err(build("an oracle map is for the rcamp planner only".into()));
        }
        let text = std::fs::read_to_string(path).map_err(|e| {
            build(format!(
                "{}: cannot read the oracle map: {e}",
                path.display()
            ))
        })?;
        let map =
            radio::tool::csv::parse_radio_map(&text, path).map_err(|e| build(e.to_string()))?;
        cfg.oracle = Some(map);
    }
    let planner = RadioPlanner::new(cfg, terrain).map_err(build)?;
    let node = args.open_node("radio-planner")?;
    let mut service = RadioService::open(&node, args.namespace, &robot.name, planner)?;
    serve(&mut service, args.stop);
    if let Some(dir) = dump {
        write_dump(&service.into_planner(), dir).map_err(|source| PlannersError::Dump {
            dir: dir.to_path_buf(),
            source,
        })?;
    }
    Ok(())
}

/// The formation planner process of a `formation_carry` mission (`onboard formation-planner`):
/// CBP-RRT on the mission's `[formation]` problem until stopped.
pub fn formation_planner(args: &ProcessArgs) -> Result<(), PlannersError> {
    let (mission, robot) = settings::load_mission(args.mission)?;
    let f = needed(
        args,
        mission.formation.as_ref(),
        "formation",
        "formation planner",
    )?;
    let base = mission_world(args.mission, &mission, f)?;
    let cfg = plan_config(f);
    let node = args.open_node("formation-planner")?;
    let mut service = FormationService::open(&node, args.namespace, &robot.name, base, cfg)?;
    serve(&mut service, args.stop);
    Ok(())
}

/// The X-View planner process of an `xview` mission (`onboard xview-planner`): X-View with the
/// mission's `[xview.estimator]` parameters, answering query graphs against the last database
/// graph it was sent, until stopped.
pub fn xview_planner(args: &ProcessArgs) -> Result<(), PlannersError> {
    let (mission, robot) = settings::load_mission(args.mission)?;
    let m = needed(args, mission.xview.as_ref(), "xview", "X-View planner")?;
    let build = |reason: String| PlannersError::Build {
        path: args.mission.to_path_buf(),
        planner: "X-View planner",
        reason,
    };
    let xv =
        xview::XView::new(estimator_config(m).map_err(build)?).map_err(|e| build(e.to_string()))?;
    let node = args.open_node("xview-planner")?;
    let mut service = XviewService::open(&node, args.namespace, &robot.name, XviewState::new(xv))?;
    serve(&mut service, args.stop);
    Ok(())
}

/// The exploration planner process of an `explore` mission (`onboard explore-planner`):
/// annex D's planner with the mission's `[explore.planner]`; with `meshes`, each region query
/// also writes the iso-surface.
pub fn explore_planner(
    args: &ProcessArgs,
    meshes: Option<MeshOutput>,
) -> Result<(), PlannersError> {
    let (mission, robot) = settings::load_mission(args.mission)?;
    let m = needed(
        args,
        mission.explore.as_ref(),
        "explore",
        "exploration planner",
    )?;
    let state = ExploreState::new(explore_config(&m.planner, m.probe.contact_n));
    let node = args.open_node("explore-planner")?;
    let mut service = ExploreService::open(&node, args.namespace, &robot.name, state, meshes)?;
    serve(&mut service, args.stop);
    Ok(())
}

/// The β-field planner process of a `deform` mission (`onboard deform-planner`): annex E's
/// planner with the mission's `[deform.planner]` and seed.
pub fn deform_planner(args: &ProcessArgs) -> Result<(), PlannersError> {
    let (mission, robot) = settings::load_mission(args.mission)?;
    let m = needed(args, mission.deform.as_ref(), "deform", "β-field planner")?;
    let state = DeformState::new(m.planner, mission.seed);
    let node = args.open_node("deform-planner")?;
    let mut service = DeformService::open(&node, args.namespace, &robot.name, state)?;
    serve(&mut service, args.stop);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mission(name: &str) -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../config/missions")
            .join(name)
    }

    fn args<'a>(mission: &'a Path, stop: &'a AtomicBool) -> ProcessArgs<'a> {
        ProcessArgs {
            mission,
            namespace: "test",
            iceoryx2_config: None,
            stop,
        }
    }

    #[test]
    fn a_mission_without_the_planners_section_is_bad_input_naming_the_key() {
        let stop = AtomicBool::new(true);
        let demo = mission("demo.toml");
        let e = formation_planner(&args(&demo, &stop)).expect_err("no [formation]");
        assert!(matches!(&e, PlannersError::Mission { key, .. } if key == "formation"));
        assert!(!e.is_runtime());
        let text = e.to_string();
        assert!(
            text.contains("demo.toml") && text.contains("key `formation`"),
            "{text}"
        );
        let e = radio_planner(&args(&demo, &stop), RadioPlannerKind::Rcamp, None, None)
            .expect_err("no [rcamp]");
        assert!(matches!(&e, PlannersError::Mission { key, .. } if key == "rcamp"));
    }

    #[test]
    fn a_missing_mission_file_is_a_config_error() {
        let stop = AtomicBool::new(true);
        let missing = mission("no_such_mission.toml");
        let e = astar_planner(&args(&missing, &stop)).expect_err("missing file");
        assert!(matches!(e, PlannersError::Config(_)) && !e.is_runtime());
        assert!(e.to_string().contains("no_such_mission.toml"), "{e}");
    }

    #[test]
    fn only_a_failed_dump_is_a_runtime_error() {
        let e = PlannersError::Dump {
            dir: "/nowhere".into(),
            source: std::io::Error::from(std::io::ErrorKind::PermissionDenied),
        };
        assert!(e.is_runtime());
        assert!(e.to_string().starts_with("/nowhere: cannot write"), "{e}");
    }
}
