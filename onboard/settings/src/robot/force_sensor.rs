//! The wrist force sensor of a robot file (`[force_sensor]`): its CAN frame layout (so another
//! sensor revision needs no code change), the calibration sheet's sensitivities, and its
//! stale and fault criteria.

use hal::force_frame::FrameLayout;
use serde::{Deserialize, Serialize};

use crate::{Validator, positive};

/// `[force_sensor]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceSensorSettings {
    /// Where the counter, status and Fx, Fy, Fz sit in the frame.
    pub frame: FrameLayout,
    /// Counts per newton of Fx, Fy, Fz (the calibration sheet).
    pub counts_per_n: [f64; 3],
    /// Status bits that mean a fault.
    #[serde(default = "default_mask")]
    pub fault_mask: u32,
    /// The sensor's streaming rate, Hz.
    #[serde(default = "default_rate")]
    pub rate_hz: f64,
    /// No frame for this long: the reading is stale, ms.
    #[serde(default = "default_stale")]
    pub stale_ms: f64,
    /// No frame for this long: the sensor is lost, ms.
    #[serde(default = "default_lost")]
    pub lost_ms: f64,
}

fn default_mask() -> u32 {
    0xFF
}
fn default_rate() -> f64 {
    1000.0
}
fn default_stale() -> f64 {
    // Five samples at 1 kHz.
    5.0
}
fn default_lost() -> f64 {
    // Our choice: two 200 Hz cycles without a sample, so the safe state follows within two
    // cycles of the silence (the bound).
    10.0
}

impl ForceSensorSettings {
    /// Checks every value; keys under `force_sensor.`.
    pub(crate) fn validate(&self, v: &mut Validator) {
        if let Err(e) = self.frame.validate() {
            v.check(
                format!("force_sensor.frame.{}", e.field),
                Err(e.reason.into()),
            );
        }
        for (k, c) in self.counts_per_n.iter().enumerate() {
            v.check(format!("force_sensor.counts_per_n[{k}]"), positive(*c));
        }
        v.check("force_sensor.rate_hz", positive(self.rate_hz));
        v.check("force_sensor.stale_ms", positive(self.stale_ms));
        v.check("force_sensor.lost_ms", positive(self.lost_ms));
        if self.lost_ms < self.stale_ms {
            v.check(
                "force_sensor.lost_ms",
                Err("must not be below stale_ms".into()),
            );
        }
    }
}
