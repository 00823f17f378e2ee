//! Reading and writing world files in JSON, with errors that name the file and the reason.

use super::World;
use std::path::{Path, PathBuf};

/// Why a world file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    /// The file could not be read.
    #[error("cannot read world file {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The text is not a world: bad JSON, a missing or unknown key, a value of the wrong type.
    #[error("world file {}: {source}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's reason, with line and column.
        source: serde_json::Error,
    },
    /// The world parsed but its values are unusable.
    #[error("world file {}: {reason}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
}

impl World {
    /// Reads and validates a world file.
    pub fn load(path: &Path) -> Result<World, WorldError> {
        let text = std::fs::read_to_string(path).map_err(|source| WorldError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        World::from_json(&text, path)
    }

    /// Parses and validates world JSON; `origin` names the source in errors.
    pub fn from_json(text: &str, origin: &Path) -> Result<World, WorldError> {
        let world: World = serde_json::from_str(text).map_err(|source| WorldError::Parse {
            path: origin.to_path_buf(),
            source,
        })?;
        world.validate().map_err(|reason| WorldError::Invalid {
            path: origin.to_path_buf(),
            reason,
        })?;
        Ok(world)
    }

    /// The world as pretty JSON in the file format [`World::load`] reads.
    pub fn to_json(&self) -> String {
        // A World holds only numbers and vectors, which serde_json always encodes; non-finite
        // numbers become null, which `from_json` then rejects.
        serde_json::to_string_pretty(self).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"{"obstacles":[{"x":0.0,"y":0.0,"r":1.0}],
        "start":{"x":-5.0,"y":-5.0,"theta":0.0},"goal":{"x":5.0,"y":5.0,"theta":0.0},
        "formation":[{"x":0.0,"y":0.0},{"x":1.0,"y":1.0}],"clearance":0.5}"#;

    fn parse(s: &str) -> Result<World, WorldError> {
        World::from_json(s, Path::new("test.json"))
    }

    #[test]
    fn good_world_round_trips() {
        let w = parse(GOOD).expect("good world");
        assert_eq!(w.obstacles.len(), 1);
        assert_eq!(w.formation.len(), 2);
        let again = parse(&w.to_json()).expect("round trip");
        assert_eq!(w, again);
    }

    #[test]
    fn unknown_key_is_rejected_with_its_name() {
        let bad = GOOD.replace("\"clearance\"", "\"speed\":1.0,\"clearance\"");
        let err = parse(&bad).expect_err("unknown key").to_string();
        assert!(err.contains("test.json") && err.contains("speed"), "{err}");
        let nested = GOOD.replace("\"r\":1.0", "\"r\":1.0,\"z\":2.0");
        let err = parse(&nested).expect_err("unknown nested key").to_string();
        assert!(err.contains('z') && err.contains("unknown field"), "{err}");
    }

    #[test]
    fn bad_values_are_rejected_with_a_reason() {
        let cases = [
            (
                GOOD.replace("\"clearance\":0.5", "\"clearance\":-0.1"),
                "clearance",
            ),
            (GOOD.replace("\"r\":1.0", "\"r\":-1.0"), "obstacles[0].r"),
            (
                GOOD.replace("[{\"x\":0.0,\"y\":0.0},{\"x\":1.0,\"y\":1.0}]", "[]"),
                "at least one robot",
            ),
            (
                GOOD.replace("\"x\":-5.0,\"y\":-5.0", "\"x\":0.5,\"y\":0.5"),
                "start is in collision",
            ),
            (
                GOOD.replace("\"x\":5.0,\"y\":5.0", "\"x\":-0.5,\"y\":-1.2"),
                "goal is in collision",
            ),
            (
                GOOD.replace("\"clearance\":0.5", "\"clearance\":\"big\""),
                "invalid type",
            ),
            (
                GOOD.replace(",\"clearance\":0.5", ""),
                "missing field `clearance`",
            ),
        ];
        for (text, want) in cases {
            let err = parse(&text).expect_err(want).to_string();
            assert!(
                err.contains(want) && err.contains("test.json"),
                "want {want:?} in {err}"
            );
        }
    }

    #[test]
    fn shipped_example_world_loads_and_is_solved() {
        let path = Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/worlds/single_obstacle.json"
        ));
        let w = World::load(path).expect("shipped world");
        assert_eq!(w.obstacles.len(), 1);
        let r = crate::rrt::plan(&w, &crate::rrt::PlanConfig::default()).expect("plan");
        assert!(r.success && r.clearance_ok);
    }

    #[test]
    fn missing_file_names_the_file() {
        let err = World::load(Path::new("/nonexistent/world.json")).expect_err("missing");
        assert!(err.to_string().contains("/nonexistent/world.json"), "{err}");
    }
}
