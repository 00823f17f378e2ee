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
        ConfigError::Schema {
            path: path.to_path_buf(),
            key,
            line,
            reason,
        }
    };
    let de = toml::Deserializer::parse(text).map_err(|e| schema_error(None, e))?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let key = e.path().to_string();
        let key = (key != "." && !key.is_empty()).then_some(key);
        schema_error(key, e.into_inner())
    })
}

fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()
        .iter()
        .take(offset)
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

fn read(path: &Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(path).map_err(|e| ConfigError::Io {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })
}

fn invalid(path: &Path, (key, reason): (String, String)) -> ConfigError {
    ConfigError::Invalid {
        path: path.to_path_buf(),
        key,
        reason,
    }
}

/// Loads and validates a robot file. A robot file may start from another (`base = "ugv.toml"`,
/// relative to it): its tables are merged key by key over the base's, and any other value
/// (arrays too, so a graph's task list is replaced whole) replaces the base's.
pub fn load_robot(path: &Path) -> Result<RobotConfig, ConfigError> {
    let text = read(path)?;
    let table: toml::Table = parse_toml(path, &text)?;
    let robot: RobotConfig = if table.contains_key(BASE_KEY) {
        let merged = resolve_base(path, table, 0)?;
        from_table(path, merged)?
    } else {
        parse_toml(path, &text)?
    };
    robot.validate().map_err(|e| invalid(path, e))?;
    Ok(robot)
}

/// The key that names a robot file's base.
const BASE_KEY: &str = "base";

/// Bases of bases are followed this deep (a loop is refused, not followed for ever).
const MAX_BASE_DEPTH: usize = 4;

fn resolve_base(
    path: &Path,
    mut table: toml::Table,
    depth: usize,
) -> Result<toml::Table, ConfigError> {
    let Some(base) = table.remove(BASE_KEY) else {
        return Ok(table);
    };
    let schema = |reason: String| ConfigError::Schema {
        path: path.to_path_buf(),
        key: Some(BASE_KEY.into()),
        line: None,
        reason,
    };
    let toml::Value::String(name) = base else {
        return Err(schema("must be the path of another robot file".into()));
    };
    if depth >= MAX_BASE_DEPTH {
        return Err(schema(format!(
            "bases nest deeper than {MAX_BASE_DEPTH} files (a loop?)"
        )));
    }
    let base_path = path.parent().unwrap_or(Path::new(".")).join(&name);
    let base_table: toml::Table = parse_toml(&base_path, &read(&base_path)?)?;
    let mut merged = resolve_base(&base_path, base_table, depth + 1)?;
    merge(&mut merged, table);
    Ok(merged)
}

/// Merges `over` into `base`: tables key by key, everything else replaced.
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

fn from_table<T: DeserializeOwned>(path: &Path, table: toml::Table) -> Result<T, ConfigError> {
    table_into(table).map_err(|(key, reason)| ConfigError::Schema {
        path: path.to_path_buf(),
        key,
        line: None,
        reason,
    })
}

/// Reads an already parsed TOML table (a merged robot file, a task's `config` section) into
/// `T`; on error the dotted key (`None` for the table itself) and the reason, in one line.
pub fn table_into<T: DeserializeOwned>(table: toml::Table) -> Result<T, (Option<String>, String)> {
    serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
        let key = e.path().to_string();
        let key = (key != "." && !key.is_empty()).then_some(key);
        let reason = e.into_inner().message().replace('\n', " ");
        (key, reason.trim().to_string())
    })
}

/// Loads and validates a mission file and the robot file it names (relative to the mission).
pub fn load_mission(path: &Path) -> Result<(MissionConfig, RobotConfig), ConfigError> {
    let mission: MissionConfig = parse_toml(path, &read(path)?)?;
    mission.validate().map_err(|e| invalid(path, e))?;
    let robot_path = robot_path(path, &mission);
    if !robot_path.is_file() {
        // Name the mission and its key: the robot path is only known from there.
        return Err(ConfigError::Invalid {
            path: path.to_path_buf(),
            key: "robot".into(),
            reason: format!(
                "{:?} resolves to {}, which {}",
                mission.robot,
                robot_path.display(),
                match std::fs::metadata(&robot_path) {
                    Ok(_) => "is not a file".to_string(),
                    Err(e) => format!("cannot be read: {e}"),
                }
            ),
        });
    }
    let robot = load_robot(&robot_path)?;
    mission
        .validate_against(&robot)
        .map_err(|e| invalid(path, e))?;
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

#[cfg(test)]
mod tests {
    use super::*;

    const ROBOT: &str = include_str!("../../../config/robots/ugv.toml");

    fn robot_err(text: &str) -> String {
        match parse_toml::<RobotConfig>(Path::new("r.toml"), text).map(|r| r.validate()) {
            Err(e) => e.to_string(),
            Ok(Err((key, reason))) => ConfigError::Invalid {
                path: "r.toml".into(),
                key,
                reason,
            }
            .to_string(),
            Ok(Ok(())) => String::new(),
        }
    }

    #[test]
    fn the_shipped_robot_file_is_valid() {
        assert_eq!(robot_err(ROBOT), "");
    }

    #[test]
    fn unknown_key_names_file_key_and_line() {
        let text = ROBOT.replace("rate_hz = 100", "rate_hz = 100\nrate = 3");
        let e = robot_err(&text);
        assert!(e.starts_with("r.toml: line "), "{e}");
        assert!(e.contains("`rate`"), "{e}");
        assert!(!e.contains('\n'), "one line: {e}");
    }

    #[test]
    fn wrong_type_names_the_key() {
        let text = ROBOT.replace("rate_hz = 100", "rate_hz = \"fast\"");
        let e = robot_err(&text);
        assert!(e.contains("control.rate_hz"), "{e}");
        assert!(!e.contains('\n'), "{e}");
    }

    #[test]
    fn out_of_range_names_the_key_and_reason() {
        let e = robot_err(&ROBOT.replace("radius_m = 0.45", "radius_m = -1.0"));
        assert_eq!(
            e,
            "r.toml: key `geometry.radius_m`: must be a finite number > 0, got -1"
        );
        let e = robot_err(&ROBOT.replace("budget_us = 300", "budget_us = 30000"));
        assert!(e.contains("graph.tasks.radio.budget_us"), "{e}");
        assert!(e.contains("over the 10000 µs control period"), "{e}");
    }

    #[test]
    fn a_robot_file_starts_from_its_base() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/robots");
        let teleop = load_robot(&dir.join("ugv_teleop.toml")).expect("loads");
        let base = load_robot(&dir.join("ugv.toml")).expect("loads");
        assert_eq!(teleop.limits.max_linear_mps, 0.45);
        assert_eq!(teleop.graph, base.graph, "the graph comes from the base");
        let real = load_robot(&dir.join("ugv_real.toml")).expect("loads");
        assert_eq!(real.backend, crate::robot::Backend::Real);
        assert_eq!(real.devices.wifi.len(), 5);
        // A wrong key in the merged file is still named.
        let tmp = std::env::temp_dir().join(format!("robot-base-{}.toml", std::process::id()));
        std::fs::write(
            &tmp,
            format!(
                "base = {:?}\n[limits]\nmax_linear = 1.0\n",
                dir.join("ugv.toml")
            ),
        )
        .expect("write");
        let e = load_robot(&tmp).expect_err("unknown key").to_string();
        assert!(e.contains("limits") && e.contains("max_linear"), "{e}");
        let _ = std::fs::remove_file(&tmp);
    }

    #[test]
    fn missing_file_is_an_io_error_naming_it() {
        let e = load_robot(Path::new("/nonexistent/robot.toml")).expect_err("missing");
        assert!(
            e.to_string()
                .starts_with("/nonexistent/robot.toml: cannot read file"),
            "{e}"
        );
    }

    #[test]
    fn the_shipped_missions_load() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/missions");
        let mut n = 0;
        for entry in std::fs::read_dir(&dir).expect("missions folder") {
            let p = entry.expect("entry").path();
            if p.extension().is_some_and(|e| e == "toml") {
                load_mission(&p).unwrap_or_else(|e| panic!("{e}"));
                n += 1;
            }
        }
        assert!(n >= 1);
    }

    #[test]
    fn mission_range_errors_name_nested_keys() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/missions/demo.toml");
        let text = std::fs::read_to_string(&dir).expect("demo");
        let text = text.replace(
            "{ x = 6.0, y = 3.5, r = 1.0 }",
            "{ x = 6.0, y = 3.5, r = 0.0 }",
        );
        let m: MissionConfig = parse_toml(Path::new("m.toml"), &text).expect("parses");
        assert_eq!(
            m.validate(),
            Err((
                "world.circles[0].r".to_string(),
                "must be a finite number > 0, got 0".to_string()
            ))
        );
    }
}
