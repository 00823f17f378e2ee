//! Helpers of missions with a radio world (the DoA evaluation runner comes here).

use std::path::Path;

use settings::mission::MissionConfig;
use settings::{ConfigError, RobotConfig};
use sim_radio::SimWifi;

use crate::error::CliError;

/// The simulated WiFi adapters of a mission (none without `[radio]`); a bad radio section is a
/// configuration error naming the mission file.
pub fn mission_wifi(
    mission_path: &Path,
    mission: &MissionConfig,
    robot: &RobotConfig,
) -> Result<Option<SimWifi>, CliError> {
    SimWifi::from_mission(mission, robot).map_err(|e| {
        CliError::Config(ConfigError::Invalid {
            path: mission_path.to_path_buf(),
            key: e.key,
            reason: e.reason,
        })
    })
}
