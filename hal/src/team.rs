//! Another robot of the team as this one hears of it: its pose and velocity over the team link
//! (a UGV telling a MAV where it is for a handover). The link is a device like any other: a
//! reading with a status, stale when the peer has not been heard from lately.

use serde::{Deserialize, Serialize};

use crate::clock::Nanos;
use crate::device::Device;
use crate::reading::Reading;

/// A peer's state in the shared world frame (ENU).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PeerState {
    /// Position, m.
    pub position_m: [f64; 3],
    /// Velocity, m/s.
    pub velocity_mps: [f64; 3],
}

/// The team link to one peer. Its safe state is doing nothing (it only listens).
pub trait PeerLink: Device {
    /// The newest state heard, stamped when the peer measured it.
    fn read_peer(&mut self, now: Nanos) -> Reading<PeerState>;
}
