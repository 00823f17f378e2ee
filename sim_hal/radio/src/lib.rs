//! Simulated radio world for the rescue robots (reference §1.3.3-1.3.4, annexes B and C).
//!
//! Access points under the log-distance model of annex B eq. 1 with spatially correlated
//! shadowing, Nakagami-m multipath fading that decorrelates over half a wavelength of travel, and
//! attenuating walls; scripted AP switch-offs and moves; roaming and link state with hysteresis;
//! and the five adapters of annex C fig. 3 as a `hal::wifi::WifiAdapters` ([`SimWifi`]). Ground
//! truth (local-mean RSS and its gradient) is exposed for metrics, and [`eval`] scores the DoA
//! estimators of the `doa` crate on teleoperation-style drives (annex C §3.4).
//!
//! Everything is reproducible from the seeds. Set-up allocates; a sample does not.
#![warn(missing_docs)]

pub mod config;
pub mod eval;
pub mod fading;
pub mod link;
pub mod rng;
pub mod shadowing;
pub mod sim_wifi;
pub mod walls;
pub mod world;

pub use config::{
    AdapterFailure, ApConfig, ApEvent, ConfigError, LinkConfig, RadioParams, SimWifiConfig,
    WallConfig, WorldConfig,
};
pub use link::LinkTracker;
pub use sim_wifi::SimWifi;
pub use world::RadioWorld;
