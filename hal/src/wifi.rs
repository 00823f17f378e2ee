//! WiFi adapters: per-adapter received signal strength, link state and access-point identity.

use serde::{Deserialize, Serialize};

use crate::clock::Nanos;
use crate::device::Device;
use crate::reading::Reading;

/// The most adapters one robot carries (the UGV of annex C has five).
pub const MAX_ADAPTERS: usize = 8;

/// A 48-bit access-point identity (BSSID).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, PartialOrd, Ord, Serialize, Deserialize,
)]
pub struct Bssid(pub [u8; 6]);

/// Whether the adapter is associated with an access point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum LinkState {
    /// Associated; RSS refers to the associated AP.
    Connected,
    /// Not associated (RSS, if any, is of the strongest AP heard).
    #[default]
    Disconnected,
}

/// Where an adapter sits on the robot (annex C fig. 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AdapterPlacement {
    /// Front-right corner, directional antenna.
    FrontRight,
    /// Front-left corner, directional antenna.
    FrontLeft,
    /// Back-right corner, directional antenna.
    BackRight,
    /// Back-left corner, directional antenna.
    BackLeft,
    /// Centre, omnidirectional: the link adapter.
    #[default]
    Centre,
}

impl AdapterPlacement {
    /// The placement's name in robot files and reports (`front_right`, ..., `centre`).
    pub const fn name(self) -> &'static str {
        match self {
            Self::FrontRight => "front_right",
            Self::FrontLeft => "front_left",
            Self::BackRight => "back_right",
            Self::BackLeft => "back_left",
            Self::Centre => "centre",
        }
    }
}

/// One adapter's measurement.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct RssSample {
    /// Received signal strength, dBm.
    pub rss_dbm: f32,
    /// Association state.
    pub link: LinkState,
    /// The AP the RSS refers to.
    pub bssid: Bssid,
}

/// All adapters' readings of one cycle, in the robot config's adapter order.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WifiReadings {
    /// How many entries of `adapters` are in use.
    pub count: u8,
    /// Per-adapter readings; entries past `count` are unused.
    pub adapters: [Reading<RssSample>; MAX_ADAPTERS],
}

impl Default for WifiReadings {
    fn default() -> Self {
        Self {
            count: 0,
            adapters: [Reading::failed(
                RssSample {
                    rss_dbm: f32::NAN,
                    link: LinkState::Disconnected,
                    bssid: Bssid([0; 6]),
                },
                crate::ErrorKind::Disconnected,
                0,
            ); MAX_ADAPTERS],
        }
    }
}

impl WifiReadings {
    /// The readings in use.
    pub fn as_slice(&self) -> &[Reading<RssSample>] {
        let n = (self.count as usize).min(MAX_ADAPTERS);
        &self.adapters[..n]
    }
}

/// A set of up to [`MAX_ADAPTERS`] WiFi adapters read together. Failures show in the readings'
/// status; the error type is for the lifecycle. Its safe state is doing nothing (it only
/// listens).
pub trait WifiAdapters: Device {
    /// How many adapters the set has.
    fn adapter_count(&self) -> usize;

    /// Where adapter `index` sits on the robot.
    fn placement(&self, index: usize) -> AdapterPlacement;

    /// Fills `out` with every adapter's latest reading; never blocks.
    fn read_all(&mut self, now: Nanos, out: &mut WifiReadings);
}

/// A robot without WiFi: zero adapters (missions without a radio world).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct NoWifi;

impl Device for NoWifi {
    type Error = crate::ErrorKind;

    fn safe_state(&mut self, _now: Nanos) -> Result<(), Self::Error> {
        Ok(())
    }
}

impl WifiAdapters for NoWifi {
    fn adapter_count(&self) -> usize {
        0
    }

    fn placement(&self, _index: usize) -> AdapterPlacement {
        AdapterPlacement::Centre
    }

    fn read_all(&mut self, _now: Nanos, out: &mut WifiReadings) {
        out.count = 0;
    }
}
