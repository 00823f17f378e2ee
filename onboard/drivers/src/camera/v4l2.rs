//! A V4L2 capture device (a UVC or CSI camera) as a [`FrameSource`], through the `linuxvideo`
//! crate: pure Rust over the V4L2 ioctls (no libv4l, no bindgen at build time), memory-mapped
//! streaming buffers.
//!
//! Opening negotiates the calibration's size in YUYV (every UVC camera offers it uncompressed)
//! or RGB3, and the frame interval of the robot file's rate. A camera that changes the size is
//! refused: the intrinsics were calibrated at that size. MJPEG is refused too (decoding a JPEG
//! per frame is work this driver does not do yet). Each frame is converted to packed RGB8 in
//! the capture thread ([`super::convert`]).

use std::os::fd::AsRawFd;
use std::time::Duration;

use hal::ErrorKind;
use hal::camera::{FrameInfo, PixelFormat};
use linuxvideo::format::{PixFormat, PixelFormat as V4lFormat};
use linuxvideo::stream::ReadStream;
use linuxvideo::{CapabilityFlags, Device, Fract};

use super::capture::{FrameSource, SourceError};
use super::convert::{ConvertError, rgb3_to_rgb8, yuyv_to_rgb8};

/// What to open.
#[derive(Debug, Clone, PartialEq)]
pub struct V4l2Config {
    /// The device node, for example `/dev/video0`.
    pub device: String,
    /// The calibration's image width, pixels.
    pub width: u32,
    /// The calibration's image height, pixels.
    pub height: u32,
    /// Frames per second to ask for.
    pub rate_hz: f64,
}

/// Why a camera could not be opened.
#[derive(Debug, thiserror::Error)]
#[error("camera {device}: {reason}")]
pub struct OpenError {
    /// The device node.
    pub device: String,
    /// What failed.
    pub reason: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Wire {
    Yuyv,
    Rgb3,
}

/// An open, streaming V4L2 camera.
pub struct V4l2Source {
    device: String,
    stream: ReadStream,
    wire: Wire,
    width: u32,
    height: u32,
    stride: usize,
    /// The frame interval the driver chose, s.
    pub interval_s: f64,
}

impl std::fmt::Debug for V4l2Source {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("V4l2Source")
            .field("device", &self.device)
            .field("wire", &self.wire)
            .field("width", &self.width)
            .field("height", &self.height)
            .finish_non_exhaustive()
    }
}

fn describe(e: &std::io::Error) -> String {
    match e.raw_os_error() {
        Some(libc::ENOTTY) => "not a V4L2 device (VIDIOC_QUERYCAP: inappropriate ioctl)".into(),
        Some(libc::ENOENT) => "no such device node".into(),
        Some(libc::EACCES) => "permission denied (is the user in the `video` group?)".into(),
        Some(libc::EBUSY) => "busy: another program is streaming from it".into(),
        _ => e.to_string(),
    }
}

impl V4l2Source {
    /// Opens the camera, negotiates the format and starts streaming.
    pub fn open(c: &V4l2Config) -> Result<Self, OpenError> {
        let err = |reason: String| OpenError {
            device: c.device.clone(),
            reason,
        };
        if !(c.rate_hz.is_finite() && c.rate_hz > 0.0) {
            return Err(err(format!("rate {} Hz", c.rate_hz)));
        }
        let dev = Device::open(&c.device).map_err(|e| err(describe(&e)))?;
        let caps = dev
            .capabilities()
            .map_err(|e| err(describe(&e)))?
            .device_capabilities();
        if !caps.contains(CapabilityFlags::VIDEO_CAPTURE | CapabilityFlags::STREAMING) {
            return Err(err(format!(
                "it cannot stream video capture (capabilities {caps:?})"
            )));
        }
        let capture = dev
            .video_capture(PixFormat::new(c.width, c.height, V4lFormat::YUYV))
            .map_err(|e| err(format!("VIDIOC_S_FMT: {}", describe(&e))))?;
        let f = capture.format();
        let (fw, fh, stride) = (f.width(), f.height(), f.bytes_per_line() as usize);
        let wire = match f.pixel_format() {
            V4lFormat::YUYV => Wire::Yuyv,
            V4lFormat::RGB3 => Wire::Rgb3,
            other => {
                return Err(err(format!(
                    "it offers {other} at {fw}x{fh}, this driver reads YUYV or RGB3"
                )));
            }
        };
        if (fw, fh) != (c.width, c.height) {
            return Err(err(format!(
                "it gives {fw}x{fh}, the calibration (camera.intrinsics) is for {}x{}",
                c.width, c.height
            )));
        }
        // 1/rate as a fraction of microseconds; the driver picks the nearest it can do.
        let want = Fract::new((1e6 / c.rate_hz).round().max(1.0) as u32, 1_000_000);
        let interval_s = match capture.set_frame_interval(want) {
            Ok(got) => f64::from(got.numerator()) / f64::from(got.denominator().max(1)),
            Err(e) => {
                log::warn!(
                    "camera {}: frame interval not set ({}); the camera's own rate applies",
                    c.device,
                    describe(&e)
                );
                0.0
            }
        };
        let stream = capture
            .into_stream()
            .map_err(|e| err(format!("streaming: {}", describe(&e))))?;
        log::info!(
            "camera {}: {}x{} {:?}, frame interval {:.1} ms",
            c.device,
            c.width,
            c.height,
            wire,
            interval_s * 1e3
        );
        Ok(Self {
            device: c.device.clone(),
            stream,
            wire,
            width: c.width,
            height: c.height,
            stride,
            interval_s,
        })
    }
}

fn convert_error(e: ConvertError) -> std::io::Error {
    std::io::Error::new(std::io::ErrorKind::InvalidData, e)
}

impl FrameSource for V4l2Source {
    fn info(&self) -> FrameInfo {
        FrameInfo {
            width: self.width,
            height: self.height,
            stride: self.width * 3,
            format: PixelFormat::Rgb8,
            sequence: 0,
        }
    }

    fn next_frame(&mut self, out: &mut [u8], timeout: Duration) -> Result<bool, SourceError> {
        let mut pfd = libc::pollfd {
            fd: self.stream.as_raw_fd(),
            events: libc::POLLIN,
            revents: 0,
        };
        // SAFETY: one valid pollfd; the fd belongs to the open stream.
        let rc = unsafe { libc::poll(&mut pfd, 1, timeout.as_millis() as libc::c_int) };
        if rc == 0 {
            return Ok(false);
        }
        if rc < 0 {
            let e = std::io::Error::last_os_error();
            if e.kind() == std::io::ErrorKind::Interrupted {
                return Ok(false);
            }
            return Err(SourceError {
                what: format!("poll: {e}"),
                kind: ErrorKind::Other,
                fatal: false,
            });
        }
        if pfd.revents & (libc::POLLERR | libc::POLLHUP | libc::POLLNVAL) != 0
            && pfd.revents & libc::POLLIN == 0
        {
            return Err(SourceError {
                what: "the device reports an error (unplugged?)".into(),
                kind: ErrorKind::Disconnected,
                fatal: true,
            });
        }
        let (wire, w, h, stride) = (self.wire, self.width, self.height, self.stride);
        let r = self.stream.dequeue(|view| {
            if view.is_error() {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::InvalidData,
                    "the driver flagged the buffer as corrupt",
                ));
            }
            match wire {
                Wire::Yuyv => yuyv_to_rgb8(&view, w, h, stride, out),
                Wire::Rgb3 => rgb3_to_rgb8(&view, w, h, stride, out),
            }
            .map_err(convert_error)
        });
        match r {
            Ok(_) => Ok(true),
            Err(e) => {
                let gone = e.raw_os_error() == Some(libc::ENODEV);
                Err(SourceError {
                    what: format!("VIDIOC_DQBUF: {}", describe(&e)),
                    kind: if gone {
                        ErrorKind::Disconnected
                    } else {
                        ErrorKind::InvalidData
                    },
                    fatal: gone,
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(device: &str) -> V4l2Config {
        V4l2Config {
            device: device.into(),
            width: 640,
            height: 480,
            rate_hz: 20.0,
        }
    }

    #[test]
    fn a_missing_node_is_named_with_the_reason() {
        let e = V4l2Source::open(&config("/dev/video-does-not-exist")).err();
        let msg = e.map(|e| e.to_string()).unwrap_or_default();
        assert_eq!(msg, "camera /dev/video-does-not-exist: no such device node");
    }

    #[test]
    fn a_node_that_is_not_a_camera_is_refused() {
        // /dev/null answers no V4L2 ioctl.
        let e = V4l2Source::open(&config("/dev/null")).err();
        let msg = e.map(|e| e.to_string()).unwrap_or_default();
        assert!(msg.contains("not a V4L2 device"), "{msg}");
    }

    #[test]
    fn a_bad_rate_is_refused_before_opening() {
        let mut c = config("/dev/null");
        c.rate_hz = 0.0;
        let msg = V4l2Source::open(&c)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert_eq!(msg, "camera /dev/null: rate 0 Hz");
    }
}
