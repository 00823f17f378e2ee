//! The bridge file (`config/bridge/*.toml`): which robot, which Zenoh endpoints, which services go
//! out and in at what rate, and whether a simulated link gates them; read with the project's
//! one-line errors (`settings::parse_toml`) and validated key by key.

use std::path::Path;

use ipc::catalogue::{self, Message, Service, ServiceVisitor};
use serde::Deserialize;
use settings::{ConfigError, parse_toml};

/// Services that may come in: only those whose messages the bridge can check before they reach
/// the controller (a station must not publish path plans or base commands on a loop port). A
/// formation plan comes from the team's coordinator to every robot of a distributed formation.
pub const INBOUND: [&str; 2] = [
    catalogue::OPERATOR_COMMAND.name,
    catalogue::FORMATION_PLAN.name,
];

/// The one payload type a link gate reads.
pub const GATE_SERVICES: [&str; 1] = [catalogue::RADIO_SAMPLE.name];

/// A bridge file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BridgeConfig {
    /// The robot's name, in its iceoryx2 service names and its Zenoh keys (`tradr/{robot}/...`).
    pub robot: String,
    /// The Zenoh session.
    #[serde(default)]
    pub zenoh: ZenohConfig,
    /// Services forwarded robot -> station.
    #[serde(default)]
    pub out: Vec<OutService>,
    /// Services forwarded station -> robot.
    #[serde(default, rename = "in")]
    pub inbound: Vec<InService>,
    /// The simulated link's gate, if any.
    pub link: Option<LinkConfig>,
}

/// The Zenoh session's endpoints (peer mode; multicast scouting is always off, so only these
/// endpoints make links).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ZenohConfig {
    /// Endpoints to listen on, e.g. `tcp/127.0.0.1:7447`.
    #[serde(default = "default_listen")]
    pub listen: Vec<String>,
    /// Endpoints to connect to.
    #[serde(default)]
    pub connect: Vec<String>,
}

/// The contract's default: the bridge listens on the loopback, the station connects.
fn default_listen() -> Vec<String> {
    vec!["tcp/127.0.0.1:7447".into()]
}

impl Default for ZenohConfig {
    fn default() -> Self {
        Self {
            listen: default_listen(),
            connect: Vec::new(),
        }
    }
}

/// One service forwarded robot -> station.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutService {
    /// The catalogue name (`doa`, `robot_state`, ...; or `camera_frame`).
    pub service: String,
    /// At most this many messages a second go out; the others are dropped and counted.
    pub max_rate_hz: f64,
    /// JPEG quality 1..=100 (`camera_frame` only).
    pub jpeg_quality: Option<u8>,
}

/// One service forwarded station -> robot.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InService {
    /// The catalogue name (one of [`INBOUND`]).
    pub service: String,
}

/// The simulated link (simulation only): nothing passes while it is down.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkConfig {
    /// The RadioSample service whose newest sample's `connected()` opens the gate.
    pub gate: String,
}

/// Whether the catalogue's `visit` knows `name` (without opening anything).
struct Known;
impl ServiceVisitor for Known {
    type Output = ();
    fn visit<T: Message>(self, _: &'static Service<T>) {}
}

/// Whether `name` can go out: a loop port of the catalogue, or the camera.
pub fn known_out(name: &str) -> bool {
    name == catalogue::CAMERA_FRAME.name || catalogue::visit(name, Known).is_some()
}

fn out_names() -> String {
    let mut names: Vec<&str> = catalogue::NAMES.to_vec();
    names.push(catalogue::CAMERA_FRAME.name);
    names.join(", ")
}

/// A robot name is part of an iceoryx2 service name and of a Zenoh key: one path segment of
/// letters, digits, `_` and `-` (no `/`, and none of Zenoh's wildcards `*`, `$`, `?`, `#`).
fn valid_robot(name: &str) -> bool {
    !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

impl BridgeConfig {
    /// Checks every value; the error is the dotted key and why.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let err = |k: String, r: String| Err((k, r));
        if !valid_robot(&self.robot) {
            return err(
                "robot".into(),
                format!(
                    "{:?}: must be letters, digits, `_` or `-` (it is part of service names and Zenoh keys)",
                    self.robot
                ),
            );
        }
        for (key, list) in [
            ("zenoh.listen", &self.zenoh.listen),
            ("zenoh.connect", &self.zenoh.connect),
        ] {
            for (i, e) in list.iter().enumerate() {
                // Only the TCP transport is compiled in (Cargo.toml).
                let ok = e.strip_prefix("tcp/").is_some_and(|a| {
                    a.rsplit_once(':')
                        .is_some_and(|(h, p)| !h.is_empty() && p.parse::<u16>().is_ok())
                });
                if !ok {
                    return err(
                        format!("{key}[{i}]"),
                        format!("{e:?}: must be tcp/HOST:PORT (the only transport built in)"),
                    );
                }
            }
        }
        if self.zenoh.listen.is_empty() && self.zenoh.connect.is_empty() {
            return err(
                "zenoh".into(),
                "neither listen nor connect: the bridge could reach no one".into(),
            );
        }
        for (i, o) in self.out.iter().enumerate() {
            let key = |k: &str| format!("out[{i}].{k}");
            if !known_out(&o.service) {
                return err(
                    key("service"),
                    format!("unknown service {:?}; known: {}", o.service, out_names()),
                );
            }
            if self.out[..i].iter().any(|p| p.service == o.service) {
                return err(key("service"), format!("{:?} is listed twice", o.service));
            }
            if !(o.max_rate_hz.is_finite() && o.max_rate_hz > 0.0) {
                return err(
                    key("max_rate_hz"),
                    format!("{}: must be a positive number of Hz", o.max_rate_hz),
                );
            }
            let camera = o.service == catalogue::CAMERA_FRAME.name;
            match (camera, o.jpeg_quality) {
                (true, None) => {
                    return err(
                        key("jpeg_quality"),
                        "missing: camera frames go out as JPEG of this quality (1..=100)".into(),
                    );
                }
                (true, Some(q)) if !(1..=100).contains(&q) => {
                    return err(key("jpeg_quality"), format!("{q}: must be in 1..=100"));
                }
                (false, Some(_)) => {
                    return err(
                        key("jpeg_quality"),
                        format!("only for {}", catalogue::CAMERA_FRAME.name),
                    );
                }
                _ => {}
            }
        }
        for (i, s) in self.inbound.iter().enumerate() {
            let key = format!("in[{i}].service");
            if !INBOUND.contains(&s.service.as_str()) {
                return err(
                    key,
                    format!(
                        "{:?} cannot come in; known: {} (only messages the bridge can check)",
                        s.service,
                        INBOUND.join(", ")
                    ),
                );
            }
            if self.inbound[..i].iter().any(|p| p.service == s.service) {
                return err(key, format!("{:?} is listed twice", s.service));
            }
        }
        if let Some(link) = &self.link
            && !GATE_SERVICES.contains(&link.gate.as_str())
        {
            return err(
                "link.gate".into(),
                format!(
                    "unknown gate service {:?}; known: {}",
                    link.gate,
                    GATE_SERVICES.join(", ")
                ),
            );
        }
        if self.out.is_empty() && self.inbound.is_empty() {
            return err(
                "out".into(),
                "no [[out]] and no [[in]] services: nothing to bridge".into(),
            );
        }
        Ok(())
    }
}

/// What the command line may set over the file (one file for every robot of a team, each
/// computer naming its own robot and the team's endpoint).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Overrides {
    /// Replaces `robot`.
    pub robot: Option<String>,
    /// Replaces `zenoh.connect` when not empty.
    pub connect: Vec<String>,
}

impl Overrides {
    fn apply(&self, cfg: &mut BridgeConfig) {
        if let Some(r) = &self.robot {
            cfg.robot.clone_from(r);
        }
        if !self.connect.is_empty() {
            cfg.zenoh.connect.clone_from(&self.connect);
        }
    }
}

/// Parses and validates `text`, the contents of `path`.
pub fn parse(path: &Path, text: &str) -> Result<BridgeConfig, ConfigError> {
    parse_with(path, text, &Overrides::default())
}

/// Parses `text`, applies the command line's `overrides`, and validates the result (a bad
/// override is named by the key it replaced).
pub fn parse_with(
    path: &Path,
    text: &str,
    overrides: &Overrides,
) -> Result<BridgeConfig, ConfigError> {
    let mut cfg: BridgeConfig = parse_toml(path, text)?;
    overrides.apply(&mut cfg);
    cfg.validate()
        .map_err(|(key, reason)| ConfigError::Invalid {
            path: path.to_path_buf(),
            key,
            reason,
        })?;
    Ok(cfg)
}

/// Reads, parses and validates the bridge file at `path`.
pub fn load(path: &Path) -> Result<BridgeConfig, ConfigError> {
    load_with(path, &Overrides::default())
}

/// [`load`] with the command line's overrides.
pub fn load_with(path: &Path, overrides: &Overrides) -> Result<BridgeConfig, ConfigError> {
    let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Io {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    parse_with(path, &text, overrides)
}
