//! The Zenoh session of the bridge: peer mode, multicast scouting off, only the bridge file's
//! endpoints (the contract: the bridge listens, the station connects).

use zenoh::{Session, Wait};

use crate::config::ZenohConfig;
use crate::error::BridgeError;

/// The key of `service` for `robot`: `tradr/{robot}/{service}`.
pub fn key(robot: &str, service: &str) -> String {
    format!("tradr/{robot}/{service}")
}

/// A Zenoh configuration in peer mode with exactly these endpoints and no multicast scouting
/// (a robot on a shared network must not link to whatever answers).
pub fn zenoh_config(listen: &[String], connect: &[String]) -> Result<zenoh::Config, BridgeError> {
    let mut c = zenoh::Config::default();
    let list = |v: &[String]| serde_json::to_string(v).unwrap_or_else(|_| "[]".into());
    for (key, value) in [
        ("mode", "\"peer\"".to_string()),
        ("listen/endpoints", list(listen)),
        ("connect/endpoints", list(connect)),
        ("scouting/multicast/enabled", "false".to_string()),
    ] {
        c.insert_json5(key, &value)
            .map_err(|e| BridgeError::zenoh(format!("config {key} = {value}"), e))?;
    }
    Ok(c)
}

/// Opens the session of the bridge file's `[zenoh]` section.
pub fn open(cfg: &ZenohConfig) -> Result<Session, BridgeError> {
    let c = zenoh_config(&cfg.listen, &cfg.connect)?;
    zenoh::open(c).wait().map_err(|e| {
        BridgeError::zenoh(
            format!(
                "opening the session (listen {:?}, connect {:?})",
                cfg.listen, cfg.connect
            ),
            e,
        )
    })
}
