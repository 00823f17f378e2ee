//! The capture thread and the camera the control loop reads.
//!
//! A camera delivers a frame when its sensor has one (every 50 ms at 20 Hz), and waiting for it
//! would block the cycle; so a thread of its own waits on the [`FrameSource`] and hands each
//! frame over through a triple buffer (the `triple_buffer` crate: wait-free, one writer and one
//! reader, the reader always gets the newest complete frame and never a torn one). Its three
//! frame buffers are allocated before the thread starts; after that neither side allocates.
//! [`ThreadedCamera::capture_into`] copies the newest frame into the caller's buffer (one
//! `memcpy` of 0.9 MB at 640 × 480, about 0.1 ms).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU8, AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use hal::camera::{Camera, FrameInfo};
use hal::{ErrorKind, Nanos, Reading, Status};

use crate::clock::monotonic_now;

/// How long the thread waits for a frame before it looks at its stop flag again (our choice:
/// it bounds how long `deactivate` takes).
pub const POLL_TIMEOUT: Duration = Duration::from_millis(100);

/// Consecutive failed captures after which the camera counts as lost (our choice: one second of
/// frames at 20 Hz; a UVC camera that hiccups drops one or two).
pub const MAX_CONSECUTIVE_ERRORS: u32 = 20;

/// Why a source could not deliver a frame.
#[derive(Debug, thiserror::Error)]
#[error("{what}")]
pub struct SourceError {
    /// What happened, for the log.
    pub what: String,
    /// Its class.
    pub kind: ErrorKind,
    /// True when retrying cannot help (the device is gone).
    pub fatal: bool,
}

/// Something that blocks until its next frame: a V4L2 device ([`super::v4l2::V4l2Source`]), or
/// a renderer in tests.
pub trait FrameSource: Send + 'static {
    /// The frames it delivers (after conversion): size, stride and format.
    fn info(&self) -> FrameInfo;

    /// Waits at most `timeout` for the next frame and writes it into `out` (at least
    /// `info().len()` bytes); `Ok(false)` when none came in time.
    fn next_frame(&mut self, out: &mut [u8], timeout: Duration) -> Result<bool, SourceError>;
}

/// A boxed source, so the real camera and a bench's stand-in are one type.
impl FrameSource for Box<dyn FrameSource> {
    fn info(&self) -> FrameInfo {
        (**self).info()
    }

    fn next_frame(&mut self, out: &mut [u8], timeout: Duration) -> Result<bool, SourceError> {
        (**self).next_frame(out, timeout)
    }
}

/// What the thread and the camera share.
#[derive(Debug, Default)]
struct Shared {
    stop: AtomicBool,
    /// 0 while capturing; else the `ErrorKind` that ended the thread.
    lost: AtomicU8,
    frames: AtomicU64,
    errors: AtomicU64,
}

/// One frame in the triple buffer.
#[derive(Debug, Clone, Default)]
struct Slot {
    data: Vec<u8>,
    sequence: u32,
    stamp_ns: Nanos,
}

/// Counters of a threaded camera.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CaptureStats {
    /// Frames the thread captured.
    pub frames: u64,
    /// Captures that failed.
    pub errors: u64,
}

/// A camera read through a capture thread. `activate` starts the thread, `deactivate` stops it
/// (and gets the source back, so it can start again).
pub struct ThreadedCamera<S: FrameSource> {
    name: String,
    info: FrameInfo,
    source: Option<S>,
    thread: Option<JoinHandle<(S, triple_buffer::Input<Slot>)>>,
    input: Option<triple_buffer::Input<Slot>>,
    output: triple_buffer::Output<Slot>,
    shared: Arc<Shared>,
    last: Option<(u32, Nanos)>,
}

impl<S: FrameSource> ThreadedCamera<S> {
    /// Wraps `source`; the thread is named `name` (at most 15 bytes show in `top`).
    pub fn new(name: &str, source: S) -> Self {
        let info = source.info();
        let slot = Slot {
            data: vec![0; info.len()],
            ..Slot::default()
        };
        let (input, output) = triple_buffer::triple_buffer(&slot);
        Self {
            name: name.to_string(),
            info,
            source: Some(source),
            thread: None,
            input: Some(input),
            output,
            shared: Arc::default(),
            last: None,
        }
    }

    /// The frames' layout.
    pub fn info(&self) -> FrameInfo {
        self.info
    }

    /// What the thread has counted.
    pub fn stats(&self) -> CaptureStats {
        CaptureStats {
            frames: self.shared.frames.load(Ordering::Relaxed),
            errors: self.shared.errors.load(Ordering::Relaxed),
        }
    }

    fn start(&mut self) -> Result<(), ErrorKind> {
        if self.thread.is_some() {
            return Ok(());
        }
        let (Some(mut source), Some(mut input)) = (self.source.take(), self.input.take()) else {
            return Err(ErrorKind::Disconnected);
        };
        self.shared.stop.store(false, Ordering::Relaxed);
        self.shared.lost.store(0, Ordering::Relaxed);
        let shared = Arc::clone(&self.shared);
        let name = self.name.clone();
        let spawned = std::thread::Builder::new()
            .name(name.chars().take(15).collect())
            .spawn(move || {
                capture_loop(&name, &mut source, &mut input, &shared);
                (source, input)
            });
        match spawned {
            Ok(h) => {
                self.thread = Some(h);
                Ok(())
            }
            Err(e) => {
                log::error!("{}: capture thread: {e}", self.name);
                Err(ErrorKind::Other)
            }
        }
    }

    fn stop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.thread.take() {
            match h.join() {
                Ok((source, input)) => {
                    self.source = Some(source);
                    self.input = Some(input);
                }
                Err(_) => log::error!("{}: the capture thread panicked", self.name),
            }
        }
    }
}

fn capture_loop<S: FrameSource>(
    name: &str,
    source: &mut S,
    input: &mut triple_buffer::Input<Slot>,
    shared: &Shared,
) {
    let mut sequence = input.input_buffer().sequence;
    let mut consecutive = 0u32;
    while !shared.stop.load(Ordering::Relaxed) {
        let slot = input.input_buffer_mut();
        match source.next_frame(&mut slot.data, POLL_TIMEOUT) {
            Ok(true) => {
                sequence = sequence.wrapping_add(1).max(1);
                slot.sequence = sequence;
                slot.stamp_ns = monotonic_now();
                input.publish();
                shared.frames.fetch_add(1, Ordering::Relaxed);
                consecutive = 0;
            }
            Ok(false) => {}
            Err(e) => {
                shared.errors.fetch_add(1, Ordering::Relaxed);
                consecutive += 1;
                if consecutive == 1 {
                    log::warn!("{name}: capture failed: {e}");
                }
                if e.fatal || consecutive >= MAX_CONSECUTIVE_ERRORS {
                    log::error!("{name}: camera lost after {consecutive} failed captures: {e}");
                    shared.lost.store(e.kind as u8, Ordering::Relaxed);
                    return;
                }
            }
        }
    }
}

impl<S: FrameSource> Drop for ThreadedCamera<S> {
    fn drop(&mut self) {
        self.stop();
    }
}

impl<S: FrameSource> hal::Device for ThreadedCamera<S> {
    type Error = ErrorKind;

    fn activate(&mut self, _now: Nanos) -> Result<(), ErrorKind> {
        self.start()
    }

    fn deactivate(&mut self, _now: Nanos) -> Result<(), ErrorKind> {
        self.stop();
        Ok(())
    }

    /// A camera only observes: its safe state is to go on as it is.
    fn safe_state(&mut self, _now: Nanos) -> Result<(), ErrorKind> {
        Ok(())
    }
}

impl<S: FrameSource> Camera for ThreadedCamera<S> {
    fn capture_into(&mut self, now: Nanos, buf: &mut [u8]) -> Reading<FrameInfo> {
        let lost = self.shared.lost.load(Ordering::Relaxed);
        if lost != 0 || self.thread.is_none() {
            let kind = ErrorKind::from_u8(lost).unwrap_or(ErrorKind::Disconnected);
            return Reading::failed(FrameInfo::default(), kind, now);
        }
        let n = self.info.len();
        let Some(dst) = buf.get_mut(..n) else {
            return Reading::failed(FrameInfo::default(), ErrorKind::InvalidData, now);
        };
        self.output.update();
        let slot = self.output.output_buffer();
        let info = FrameInfo {
            sequence: slot.sequence,
            ..self.info
        };
        match self.last {
            // Nothing captured yet.
            None if slot.sequence == 0 => {
                Reading::failed(FrameInfo::default(), ErrorKind::Timeout, now)
            }
            Some((seq, at)) if seq == slot.sequence => Reading {
                value: info,
                status: Status::Stale,
                stamp_ns: at,
            },
            _ => {
                let Some(src) = slot.data.get(..n) else {
                    return Reading::failed(FrameInfo::default(), ErrorKind::InvalidData, now);
                };
                dst.copy_from_slice(src);
                self.last = Some((slot.sequence, slot.stamp_ns));
                Reading::fresh(info, slot.stamp_ns)
            }
        }
    }
}
