//! The down-facing camera: frames are copied into a buffer the caller owns.

use serde::{Deserialize, Serialize};

use crate::clock::Nanos;
use crate::device::Device;
use crate::reading::Reading;

/// Pixel layout of a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum PixelFormat {
    /// 8-bit grey.
    #[default]
    Mono8,
    /// 8-bit red, green, blue.
    Rgb8,
}

/// What was written into the caller's buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct FrameInfo {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Bytes per row.
    pub stride: u32,
    /// Pixel layout.
    pub format: PixelFormat,
    /// Frame sequence number.
    pub sequence: u32,
}

impl FrameInfo {
    /// Bytes the frame occupies in the buffer.
    pub const fn len(&self) -> usize {
        self.stride as usize * self.height as usize
    }

    /// True for an empty frame.
    pub const fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A camera. Its safe state is doing nothing (it only observes).
pub trait Camera: Device {
    /// Copies the newest frame into `buf`; a buffer too small gives a failed reading with
    /// `InvalidData`, an unchanged frame a stale one.
    fn capture_into(&mut self, now: Nanos, buf: &mut [u8]) -> Reading<FrameInfo>;
}
