//! Teleoperation messages (§1.3.4, annex C): the operator's commands to the controller and the
//! robot's camera frames for the operator station. Both cross computers through the Zenoh bridge;
//! inside the robot they are iceoryx2 samples like every other message.

use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// Control modes of [`OperatorCommand::mode`] (annex C §3.1 and the reviewers' point 3: the
/// mode is how inputs become track and camera motion, orthogonal to the camera view).
pub mod control_mode {
    /// Tank control: the inputs are the base's forward speed and yaw rate; the camera pans
    /// relative to the base on its own input.
    pub const TANK: u32 = 0;
    /// Free look control: the operator moves the camera in the world frame and drives along
    /// its view; the base turns to follow the camera.
    pub const FREE_LOOK: u32 = 1;
}

/// One operator command, station -> controller, sent at the station's command rate while a key
/// or stick is held (and as zeros when released). The controller stops the base when commands
/// stop arriving (its `command_timeout_s`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct OperatorCommand {
    /// Command number from the station, increasing (0 is never sent).
    pub seq: u64,
    /// The station's wall clock at sending, ns since the UNIX epoch (latency figures only; the
    /// controller never compares it with its own clock).
    pub sent_unix_ns: u64,
    /// [`control_mode`].
    pub mode: u32,
    /// Padding.
    pub reserved: u32,
    /// Forward speed demand in [-1, 1] of the robot's limit: along the base (tank) or along the
    /// camera's view (free look).
    pub forward: f64,
    /// Yaw-rate demand of the base in [-1, 1] of the robot's limit (tank only).
    pub turn: f64,
    /// Camera pan-rate demand in [-1, 1] of the camera's limit: relative to the base (tank) or
    /// in the world frame (free look).
    pub pan: f64,
}

impl OperatorCommand {
    /// Whether every field is in range and the mode is known (a controller ignores others).
    pub fn is_valid(&self) -> bool {
        let unit = |v: f64| v.is_finite() && (-1.0..=1.0).contains(&v);
        self.seq > 0
            && (self.mode == control_mode::TANK || self.mode == control_mode::FREE_LOOK)
            && unit(self.forward)
            && unit(self.turn)
            && unit(self.pan)
    }
}

/// Camera image width, px. Our choice: a small frame that the bridge compresses in well under a
/// millisecond and a page scales up; the study's video was 640 × 480.
pub const CAMERA_WIDTH: usize = 160;
/// Camera image height, px.
pub const CAMERA_HEIGHT: usize = 120;
/// Bytes of one RGB frame.
pub const CAMERA_BYTES: usize = CAMERA_WIDTH * CAMERA_HEIGHT * 3;

/// One RGB camera frame with the pose it was taken at, camera -> bridge (which compresses it for
/// the station). Not a loop port: the control loop never carries images.
#[repr(C)]
#[derive(Clone, Copy, ZeroCopySend)]
pub struct CameraFrameMsg {
    /// Frame number, increasing.
    pub seq: u64,
    /// Camera time of the exposure, ns.
    pub stamp_ns: u64,
    /// Camera pan relative to the base, rad (counter-clockwise positive).
    pub pan_rad: f64,
    /// Width, px (at most [`CAMERA_WIDTH`]).
    pub width: u32,
    /// Height, px (at most [`CAMERA_HEIGHT`]).
    pub height: u32,
    /// Row-major RGB, `width * height * 3` bytes used.
    pub rgb: [u8; CAMERA_BYTES],
}

impl Default for CameraFrameMsg {
    fn default() -> Self {
        Self {
            seq: 0,
            stamp_ns: 0,
            pan_rad: 0.0,
            width: CAMERA_WIDTH as u32,
            height: CAMERA_HEIGHT as u32,
            rgb: [0; CAMERA_BYTES],
        }
    }
}

impl CameraFrameMsg {
    /// The used pixels, or `None` when the size fields exceed the buffer.
    pub fn pixels(&self) -> Option<&[u8]> {
        let (w, h) = (self.width as usize, self.height as usize);
        (w <= CAMERA_WIDTH && h <= CAMERA_HEIGHT).then(|| &self.rgb[..w * h * 3])
    }
}

/// Only the header serialises: frames cross computers compressed (the bridge's job), never as
/// JSON arrays of bytes.
impl Serialize for CameraFrameMsg {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut st = s.serialize_struct("CameraFrameMsg", 5)?;
        st.serialize_field("seq", &self.seq)?;
        st.serialize_field("stamp_ns", &self.stamp_ns)?;
        st.serialize_field("pan_rad", &self.pan_rad)?;
        st.serialize_field("width", &self.width)?;
        st.serialize_field("height", &self.height)?;
        st.end()
    }
}

#[derive(Deserialize)]
struct CameraHeader {
    seq: u64,
    stamp_ns: u64,
    pan_rad: f64,
    width: u32,
    height: u32,
}

/// The header, with black pixels.
impl<'de> Deserialize<'de> for CameraFrameMsg {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let h = CameraHeader::deserialize(d)?;
        if h.width as usize > CAMERA_WIDTH || h.height as usize > CAMERA_HEIGHT {
            return Err(serde::de::Error::custom(format!(
                "{} × {} px, more than {CAMERA_WIDTH} × {CAMERA_HEIGHT}",
                h.width, h.height
            )));
        }
        Ok(Self {
            seq: h.seq,
            stamp_ns: h.stamp_ns,
            pan_rad: h.pan_rad,
            width: h.width,
            height: h.height,
            rgb: [0; CAMERA_BYTES],
        })
    }
}

/// The header and the pixel count (not 57 600 bytes of numbers).
impl core::fmt::Debug for CameraFrameMsg {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("CameraFrameMsg")
            .field("seq", &self.seq)
            .field("stamp_ns", &self.stamp_ns)
            .field("pan_rad", &self.pan_rad)
            .field("width", &self.width)
            .field("height", &self.height)
            .finish_non_exhaustive()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_out_of_range_or_of_unknown_modes_are_invalid() {
        let ok = OperatorCommand {
            seq: 1,
            forward: 1.0,
            turn: -1.0,
            pan: 0.5,
            ..Default::default()
        };
        assert!(ok.is_valid());
        assert!(!OperatorCommand { seq: 0, ..ok }.is_valid());
        assert!(!OperatorCommand { mode: 2, ..ok }.is_valid());
        assert!(!OperatorCommand { forward: 1.5, ..ok }.is_valid());
        assert!(
            !OperatorCommand {
                turn: f64::NAN,
                ..ok
            }
            .is_valid()
        );
        assert!(
            !OperatorCommand {
                pan: f64::INFINITY,
                ..ok
            }
            .is_valid()
        );
    }

    #[test]
    fn a_frame_header_round_trips_and_oversized_frames_are_refused() {
        let mut f = Box::<CameraFrameMsg>::default();
        f.seq = 7;
        f.pan_rad = 0.25;
        let text = serde_json::to_string(&*f).expect("serialises");
        assert!(text.len() < 120, "{text}");
        let back: CameraFrameMsg = serde_json::from_str(&text).expect("parses");
        assert_eq!((back.seq, back.pan_rad, back.width), (7, 0.25, 160));
        assert_eq!(back.pixels().map(<[u8]>::len), Some(CAMERA_BYTES));
        let big = r#"{"seq":1,"stamp_ns":0,"pan_rad":0,"width":161,"height":120}"#;
        assert!(serde_json::from_str::<CameraFrameMsg>(big).is_err());
    }
}
