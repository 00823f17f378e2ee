//! Radio direction of arrival (DoA) for teleoperation (reference §1.3.4, annex C).
//!
//! Runs inside the real-time controller: `no_std`, no allocation, no panics. Each adapter's RSS
//! is smoothed by the EWMA of annex C eq. 1 and the moving average of §3.2 (window by the
//! 10 lambda rule of footnote 3). Two estimators turn the filtered RSS into a gradient and a DoA:
//!
//! - [`EstimatorKind::FiniteDifference`], the reference, kept as the baseline: central finite
//!   differences of the four corner adapters (eq. 2) and `atan2` (eq. 3);
//! - [`EstimatorKind::WorldFit`], ours: a world-frame least-squares fit of the local gradient
//!   over a short window of travel, with every adapter, the odometry poses and the antenna gain
//!   patterns; it survives a failed adapter and reports a confidence from its own fit. What it
//!   assumes it learns: the adapters' gain offsets from turns on the spot ([`calibration`],
//!   against the centre adapter), and the AP power and path-loss exponent of its magnitude prior
//!   online ([`path_loss`]: the AP located by the fitted bearings, the exponent from the
//!   gradients toward it).
//!
//! One [`Doa::update`] per control cycle returns a [`DoaOutput`] with the DoA in the robot and the
//! camera frame, the gradient, a confidence, per-corner filtered RSS for the operator station, and
//! a [`DoaStatus`] that says why an estimate is not valid. Frames follow REP-103 (x forward,
//! y left); angles are counter-clockwise; RSS in dBm, gradients in dB/m.
#![no_std]
#![warn(missing_docs)]

pub mod angle;
pub mod calibration;
pub mod config;
pub mod estimate;
pub mod ewma;
pub mod finite_diff;
pub mod geometry;
pub mod input;
pub mod maf;
pub mod output;
pub mod path_loss;
pub mod pattern;
pub mod plane_fit;
pub mod task;
pub mod window;
pub mod world_fit;

pub use config::{ConfigError, DoaConfig, WorldFitConfig};
pub use geometry::{AdapterGeometry, ugv_default_adapters};
pub use output::{DoaOutput, DoaStatus, EstimatorKind};
pub use pattern::AntennaPattern;
pub use task::Doa;
