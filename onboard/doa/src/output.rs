//! The per-cycle result: the DoA, the gradient, a confidence, and why an estimate is not valid.

use hal::Nanos;
use hal::wifi::Bssid;

/// Which estimator produced an output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
#[repr(u8)]
pub enum EstimatorKind {
    /// The reference: central finite differences of the four corners (annex C eqs. 2-3).
    FiniteDifference = 0,
    /// Ours: a world-frame least-squares fit over a window of travel, all adapters, gain compensated.
    #[default]
    WorldFit = 1,
}

/// Why an output is or is not a valid estimate (after Ruckig's result codes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum DoaStatus {
    /// The DoA, gradient and confidence are an estimate.
    Valid = 0,
    /// No adapter has given a usable reading since start or since the last reset.
    NoInput = 1,
    /// The odometry pose or speed is not finite; nothing was ingested this cycle.
    InvalidPose = 2,
    /// The newest usable reading is older than `max_input_age_s`.
    StaleInput = 3,
    /// Fewer usable adapters than the estimator needs (the reference needs all four corners).
    TooFewAdapters = 4,
    /// The filters are (re)starting, after start-up or a change of access point.
    WarmingUp = 5,
    /// The fit's window spans less travel than `min_travel_m`.
    NotEnoughTravel = 6,
    /// The sample positions are nearly collinear: the gradient across them is not observable.
    IllConditioned = 7,
    /// The gradient is smaller than `min_gradient_db_per_m`: no direction to show.
    FlatField = 8,
}

impl DoaStatus {
    /// A short, stable, lower-case name for logs and JSON.
    pub const fn as_str(self) -> &'static str {
        match self {
            Self::Valid => "valid",
            Self::NoInput => "no_input",
            Self::InvalidPose => "invalid_pose",
            Self::StaleInput => "stale_input",
            Self::TooFewAdapters => "too_few_adapters",
            Self::WarmingUp => "warming_up",
            Self::NotEnoughTravel => "not_enough_travel",
            Self::IllConditioned => "ill_conditioned",
            Self::FlatField => "flat_field",
        }
    }
}

/// One cycle's DoA for the operator station and the controller.
///
/// When `status` is not [`DoaStatus::Valid`] the angles, the gradient and the confidence are 0;
/// the filtered RSS fields are still filled (NaN where an adapter has no current value).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DoaOutput {
    /// Whether this is an estimate, and if not, why.
    pub status: DoaStatus,
    /// The estimator that produced it.
    pub estimator: EstimatorKind,
    /// Stamp of the newest RSS sample used, hal clock ns.
    pub stamp_ns: Nanos,
    /// Direction of increasing RSS in the robot frame, rad, counter-clockwise from x (eq. 3).
    pub doa_robot_rad: f64,
    /// The same direction in the camera frame (robot DoA minus the camera yaw), rad.
    pub doa_camera_rad: f64,
    /// RSS gradient in the robot frame (x forward, y left), dB/m.
    pub gradient_db_per_m: [f64; 2],
    /// Confidence in the direction, in [0, 1].
    pub confidence: f64,
    /// Filtered RSS (EWMA then moving average) of the corners FR, FL, BR, BL, dBm; NaN if none.
    pub corner_rss_dbm: [f32; 4],
    /// Filtered RSS of the centre (link) adapter, dBm; NaN if none.
    pub centre_rss_dbm: f32,
    /// The access point all the RSS values refer to.
    pub bssid: Bssid,
    /// How many adapters contributed to the estimate.
    pub adapters_used: u8,
}

impl DoaOutput {
    /// An output without an estimate.
    pub const fn invalid(status: DoaStatus, estimator: EstimatorKind) -> Self {
        Self {
            status,
            estimator,
            stamp_ns: 0,
            doa_robot_rad: 0.0,
            doa_camera_rad: 0.0,
            gradient_db_per_m: [0.0; 2],
            confidence: 0.0,
            corner_rss_dbm: [f32::NAN; 4],
            centre_rss_dbm: f32::NAN,
            bssid: Bssid([0; 6]),
            adapters_used: 0,
        }
    }

    /// True when the output holds an estimate.
    pub const fn is_valid(&self) -> bool {
        matches!(self.status, DoaStatus::Valid)
    }
}
