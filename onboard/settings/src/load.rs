//! Reading TOML files into the schema, with one-line errors.

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;

use crate::error::ConfigError;
use crate::mission::MissionConfig;
use crate::robot::RobotConfig;

/// Parses `text` (the contents of `path`) into `T`, naming the key and line of the first error.
pub fn parse_toml<T: DeserializeOwned>(path: &Path, text: &str) -> Result<T, ConfigError> {
    let schema_error = |key: Option<String>, err: toml::de::Error| {
        let line = err.span().map(|s| line_of(text, s.start));
        let reason = err.message().replace('\n', " ").trim().to_string();
        ConfigError::Schema { path: path.to_path_buf(), key, line, reason }
    };
    let de = toml::Deserializer::parse(text).map_err(|e| schema_error(None, e))?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let key = e.path().to_string();
        let key = (key != "." && !key.is_empty()).then_some(key);
        schema_error(key, e.into_inner())
    })
}

fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes().iter().take(offset).filter(|&&b| b == b'\n').count() + 1
}

fn read(path: &Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(path)
        .map_err(|e| ConfigError::Io { path: path.to_path_buf(), reason: e.to_string() })
}

fn invalid(path: &Path, (key, reason): (String, String)) -> ConfigError {
    ConfigError::Invalid { path: path.to_path_buf(), key, reason }
}

/// Loads and validates a robot file.
pub fn load_robot(path: &Path) -> Result<RobotConfig, ConfigError> {
    let robot: RobotConfig = parse_toml(path, &read(path)?)?;
    robot.validate().map_err(|e| invalid(path, e))?;
    Ok(robot)
}

/// Loads and validates a mission file and the robot file it names (relative to the mission).
pub fn load_mission(path: &Path) -> Result<(MissionConfig, RobotConfig), ConfigError> {
    let mission: MissionConfig = parse_toml(path, &read(path)?)?;
    mission.validate().map_err(|e| invalid(path, e))?;
    let robot_path = robot_path(path, &mission);
    let robot = load_robot(&robot_path)?;
    mission.validate_against(&robot).map_err(|e| invalid(path, e))?;
    Ok((mission, robot))
}

/// The robot file a mission names, resolved relative to the mission file's folder.
pub fn robot_path(mission_path: &Path, mission: &MissionConfig) -> PathBuf {
    let p = Path::new(&mission.robot);
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        mission_path.parent().unwrap_or(Path::new(".")).join(p)
    }
}
