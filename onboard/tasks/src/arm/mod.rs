//! The arm's touch (§1.3.2, annex D §V-A, annex E §III-D): the graph of
//! `config/robots/arm.toml`.
//!
//! - `arm_guard`: the faults of the joints, the sensor and the bus as safe-state reasons.
//! - `arm_touch`: a jerk-limited free motion to a standoff above the target (Ruckig, computed
//!   at start-up: see [`motion`]), a tare, then hybrid force/position control (`arm::hybrid`):
//!   approach, contact, the set normal force; the safe state on any guard reason, and a new
//!   approach once the reasons have been gone for a while.

pub mod guard;
pub mod motion;
pub mod touch;

use serde::{Deserialize, Serialize};

/// What the touch task reports every cycle (`touch.status`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TouchStatus {
    /// The task's phase.
    pub phase: TouchPhase,
    /// Measured normal force, N.
    pub normal_force_n: f64,
    /// Tip along the approach, m.
    pub s_m: f64,
    /// Set point along the approach, m.
    pub s_cmd_m: f64,
    /// Tip distance from the approach line, m (from the measured joints).
    pub orthogonal_error_m: f64,
    /// Stiffness estimate, N/m.
    pub stiffness_npm: f64,
    /// Controller time of the first contact of the current approach, ns (0: none yet).
    pub contact_ns: u64,
    /// Approaches started (1 + resumptions after safe states).
    pub approaches: u32,
}

/// The touch task's phases.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum TouchPhase {
    /// Waiting for every joint enabled and a fresh sensor.
    #[default]
    Waiting,
    /// The free motion to the standoff.
    Moving,
    /// At the standoff, still; the sensor is tared at the end.
    Settling,
    /// Approaching the surface.
    Approach,
    /// In contact, holding the force.
    Force,
    /// Safe state.
    Hold,
}
