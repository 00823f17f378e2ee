//! Aerial picking and delivery with the EPM gripper (the picking paper, §IV; fig. 4): the graph
//! of `config/robots/mav.toml`.
//!
//! - [`camera`]: the down camera's endpoint. It captures into its own buffer and runs the
//!   §IV-C detector there (`vision::detect`, allocation-free), so a frame never enters a slot:
//!   slots are recorded every cycle and a frame is 900 kB; the detections are what is recorded.
//! - [`pick`]: `mav_pick`, fig. 4's state machine: detection over three frames, PID servoing on
//!   x, y with saturation and anti-windup, the approach (ε for t_wait > t_thresh, h → h_hover,
//!   the final descent and ascent), the grip check (eq. 5 with the magnet's state), transport,
//!   release; re-detection after losing sight and a return after losing the object. Beyond the
//!   reference: a Kalman tracker of the object's position and velocity with feed-forward.
//! - [`pid`]: the x, y controller.

pub mod camera;
pub mod pick;
pub mod pid;

use hal::camera::ObjectColour;
use serde::{Deserialize, Serialize};

/// The most objects one frame reports.
pub const MAX_SIGHTINGS: usize = 4;

/// One object in one frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sighting {
    /// Colour class.
    pub colour: ObjectColour,
    /// CoG on the undistorted camera's normalized image plane (x/z, y/z).
    pub normalized: [f64; 2],
    /// Area, fraction of the down-sampled image.
    pub area_fraction: f64,
}

impl Default for Sighting {
    fn default() -> Self {
        Self {
            colour: ObjectColour::Red,
            normalized: [0.0; 2],
            area_fraction: 0.0,
        }
    }
}

/// What the down camera's detector found in its newest frame (`camera.sightings`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Sightings {
    /// The frame's sequence number (0: no frame yet).
    pub frame: u32,
    /// When it was captured, ns.
    pub at_ns: u64,
    /// How many of `items` are valid, closest to the optical axis first.
    pub count: u8,
    /// The objects.
    pub items: [Sighting; MAX_SIGHTINGS],
}

impl Sightings {
    /// The valid sightings.
    pub fn as_slice(&self) -> &[Sighting] {
        &self.items[..usize::from(self.count).min(MAX_SIGHTINGS)]
    }
}

/// Fig. 4's states.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum PickPhase {
    /// Waiting for the MAV and the gripper; the magnet put in a known state.
    #[default]
    Prepare,
    /// Offboard and armed requested; climbing to the operation height.
    TakeOff,
    /// At height h, looking for an object (three frames in a row).
    Search,
    /// PID on x, y at height h until within ε for t_thresh.
    Align,
    /// Descending to h_hover, still servoing.
    Hover,
    /// The final descent onto the object.
    Descend,
    /// At the object: the magnet is switched on.
    Grip,
    /// Back to height h; the grip check decides.
    Ascend,
    /// To the drop zone with the object.
    Transport,
    /// Back to where the object was lost.
    Return,
    /// Hovering over the drop zone, then the magnet off.
    Release,
    /// Delivered.
    Done,
    /// Given up (attempts exhausted, the MAV lost, the gripper faulted): holding.
    Failed,
}

/// What the pick task reports every cycle (`pick.status`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PickStatus {
    /// The state.
    pub phase: PickPhase,
    /// Pick-ups tried: final descents that ended with the magnet on.
    pub pick_attempts: u32,
    /// Times the object was lost in flight.
    pub losses: u32,
    /// Times sight was lost during the approach.
    pub sight_losses: u32,
    /// The target's estimated position, m ENU (x, y).
    pub target_m: [f64; 2],
    /// Its estimated velocity, m/s (tracking; the finite difference without).
    pub target_velocity_mps: [f64; 2],
    /// Controller time of delivery, ns (0: not yet).
    pub delivered_ns: u64,
}
