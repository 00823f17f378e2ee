//! Configuration of the radio world and the simulated adapters.
//!
//! The types live in `settings::radio` (missions and robot files carry them, and the settings must
//! not depend on simulator crates); they are re-exported here unchanged. What stays is the error a
//! simulator set-up reports, with the key it concerns.

pub use settings::radio::{
    AdapterFailure, ApConfig, ApEvent, LinkConfig, MissionRadio, RadioParams, RobotRadio,
    SPEED_OF_LIGHT_MPS, SimWifiConfig, SimWifiSettings, WallConfig, WorldConfig, bssid_serde,
};

/// A configuration value out of its range, with the key it sits under.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("radio config: `{key}` {reason}")]
pub struct ConfigError {
    /// The key, as written in the file (`aps[1].events[0].at_s`).
    pub key: String,
    /// What is wrong with it.
    pub reason: String,
}

pub(crate) fn check(ok: bool, key: impl Into<String>, reason: &str) -> Result<(), ConfigError> {
    if ok {
        Ok(())
    } else {
        Err(ConfigError {
            key: key.into(),
            reason: reason.to_owned(),
        })
    }
}
