//! `onboard formation-planner MISSION --ns NS` (hidden; started by `onboard sim` for a
//! `formation_carry` mission): the formation planner process
//! ([`planners::formation_service`]).

use std::path::Path;
use std::process::ExitCode;

use planners::formation_mission::{mission_world, plan_config};
use planners::formation_service::FormationService;

use crate::error::CliError;
use crate::{paths, signals};

/// `onboard formation-planner`: serves until SIGTERM.
pub fn main(mission_path: &Path, ns: &str) -> Result<ExitCode, CliError> {
    signals::install();
    let (mission, robot) = settings::load_mission(mission_path)?;
    let f = mission.formation.as_ref().ok_or_else(|| {
        CliError::Usage(format!(
            "{}: key `formation`: missing (the formation planner needs it)",
            mission_path.display()
        ))
    })?;
    let base = mission_world(mission_path, &mission, f)?;
    let cfg = plan_config(f);
    let iox = paths::iceoryx2_config(mission_path);
    let node = ipc::open_node(
        &format!("formation-planner-{}", std::process::id()),
        iox.as_deref(),
    )?;
    let mut service = FormationService::open(&node, ns, &robot.name, base, cfg)?;
    planners::serve(&mut service, signals::stop_flag());
    Ok(ExitCode::SUCCESS)
}
