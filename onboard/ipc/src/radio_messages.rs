//! Radio messages: WiFi samples for the radio planner (WMG, RCAMP) and DoA for the operator station.

use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

use crate::messages::{Point2, Pose2};

/// Adapters per radio message (as many as `hal::wifi::MAX_ADAPTERS`).
pub const RADIO_MAX_ADAPTERS: usize = 8;

/// A BSSID padded to 8 bytes (the last two are zero).
pub type BssidBytes = [u8; 8];

/// Link-state codes of [`RadioSample::link_state`].
pub mod link_code {
    /// The link adapter is not associated.
    pub const DISCONNECTED: u32 = 0;
    /// The link adapter is associated with [`super::RadioSample::link_bssid`].
    pub const CONNECTED: u32 = 1;
}

/// One read of every WiFi adapter with the estimated pose it was taken at, published by the
/// controller whenever a new sample arrives (5 Hz by default): controller -> radio planner and
/// operator station.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Serialize, Deserialize)]
pub struct RadioSample {
    /// Sample number, increasing.
    pub seq: u64,
    /// Controller time of the sample, ns.
    pub stamp_ns: u64,
    /// Estimated pose of the robot centre at the sample.
    pub pose: Pose2,
    /// How many adapters are in use.
    pub count: u32,
    /// Index of the link (centre) adapter.
    pub link_adapter: u32,
    /// [`link_code`] of the link adapter.
    pub link_state: u32,
    /// Padding.
    pub reserved: u32,
    /// The AP the link adapter is associated with.
    pub link_bssid: BssidBytes,
    /// Per-adapter RSS, dBm; NaN where the reading is not fresh.
    pub rss_dbm: [f32; RADIO_MAX_ADAPTERS],
    /// Per-adapter `hal::Status` byte.
    pub status: [u8; RADIO_MAX_ADAPTERS],
    /// Per-adapter AP the RSS refers to.
    pub bssid: [BssidBytes; RADIO_MAX_ADAPTERS],
}

impl Default for RadioSample {
    fn default() -> Self {
        Self {
            seq: 0,
            stamp_ns: 0,
            pose: Pose2::default(),
            count: 0,
            link_adapter: 0,
            link_state: link_code::DISCONNECTED,
            reserved: 0,
            link_bssid: [0; 8],
            rss_dbm: [f32::NAN; RADIO_MAX_ADAPTERS],
            status: [0; RADIO_MAX_ADAPTERS],
            bssid: [[0; 8]; RADIO_MAX_ADAPTERS],
        }
    }
}

impl RadioSample {
    /// RSS of the link adapter, dBm, when fresh.
    pub fn link_rss_dbm(&self) -> Option<f32> {
        let i = self.link_adapter as usize;
        let ok = i < (self.count as usize).min(RADIO_MAX_ADAPTERS) && self.status[i] == 0;
        ok.then_some(self.rss_dbm[i]).filter(|r| r.is_finite())
    }

    /// Whether the link adapter is associated.
    pub fn connected(&self) -> bool {
        self.link_state == link_code::CONNECTED
    }
}

/// Direction of arrival of the link AP's signal with the per-corner RSS, for the operator
/// station (annex C): controller -> operator station. Mirrors `doa::DoaOutput`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Serialize, Deserialize)]
pub struct DoaReport {
    /// Report number, increasing.
    pub seq: u64,
    /// Stamp of the newest RSS sample used, ns.
    pub stamp_ns: u64,
    /// `doa::DoaStatus` code: 0 is a valid estimate.
    pub status: u32,
    /// `doa::EstimatorKind` code: 0 the reference finite differences (annex C eqs. 2-3), 1 the
    /// world fit.
    pub estimator: u32,
    /// DoA in the robot frame (x forward, y left), rad.
    pub doa_robot_rad: f64,
    /// DoA in the camera frame, rad.
    pub doa_camera_rad: f64,
    /// Confidence in [0, 1].
    pub confidence: f64,
    /// RSS gradient in the robot frame, dB/m.
    pub gradient_robot: Point2,
    /// Filtered RSS of the corners FR, FL, BR, BL, dBm; NaN where there is none.
    pub corner_rss_dbm: [f32; 4],
    /// Filtered RSS of the centre (link) adapter, dBm; NaN if none.
    pub centre_rss_dbm: f32,
    /// How many adapters contributed.
    pub adapters_used: u32,
    /// The AP the RSS values refer to.
    pub bssid: BssidBytes,
}

impl Default for DoaReport {
    fn default() -> Self {
        Self {
            seq: 0,
            stamp_ns: 0,
            status: 1,
            estimator: 0,
            doa_robot_rad: 0.0,
            doa_camera_rad: 0.0,
            confidence: 0.0,
            gradient_robot: Point2::default(),
            corner_rss_dbm: [f32::NAN; 4],
            centre_rss_dbm: f32::NAN,
            adapters_used: 0,
            bssid: [0; 8],
        }
    }
}
