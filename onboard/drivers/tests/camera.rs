//! The capture thread and its triple buffer, with a source that stands in for the sensor: it
//! paints each frame with one value, so a torn frame (half of one, half of the next) shows.
//! The V4L2 side is tested in `camera::v4l2`'s unit tests (no camera on a CI machine).

use std::alloc::System;
use std::sync::Arc;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

use drivers::camera::{FrameSource, MAX_CONSECUTIVE_ERRORS, SourceError, ThreadedCamera};
use hal::camera::{Camera, FrameInfo, PixelFormat};
use hal::{Device, ErrorKind, Status};
use runtime::alloc_count::{CountingAllocator, thread_allocations};

#[global_allocator]
static GLOBAL: CountingAllocator<System> = CountingAllocator(System);

const W: u32 = 64;
const H: u32 = 48;

/// Frames every `period`, each filled with its number; fails as told.
struct Painter {
    period: Duration,
    next: Instant,
    painted: u8,
    /// Fail every capture from this frame on (0: never); fatal or not.
    fail_from: u32,
    fatal: bool,
    calls: Arc<AtomicU32>,
}

impl Painter {
    fn new(period_ms: u64) -> Self {
        Self {
            period: Duration::from_millis(period_ms),
            next: Instant::now(),
            painted: 0,
            fail_from: 0,
            fatal: false,
            calls: Arc::default(),
        }
    }
}

impl FrameSource for Painter {
    fn info(&self) -> FrameInfo {
        FrameInfo {
            width: W,
            height: H,
            stride: W * 3,
            format: PixelFormat::Rgb8,
            sequence: 0,
        }
    }

    fn next_frame(&mut self, out: &mut [u8], timeout: Duration) -> Result<bool, SourceError> {
        let n = self.calls.fetch_add(1, Ordering::Relaxed) + 1;
        let now = Instant::now();
        if self.next > now + timeout {
            std::thread::sleep(timeout);
            return Ok(false);
        }
        std::thread::sleep(self.next.saturating_duration_since(now));
        self.next += self.period;
        if self.fail_from != 0 && n >= self.fail_from {
            return Err(SourceError {
                what: "the test's failure".into(),
                kind: ErrorKind::InvalidData,
                fatal: self.fatal,
            });
        }
        self.painted = self.painted.wrapping_add(1);
        // Slowly, so a reader racing the writer would see a torn frame.
        for row in out.chunks_mut((W * 3) as usize) {
            row.fill(self.painted);
            std::hint::spin_loop();
        }
        Ok(true)
    }
}

fn frame_len() -> usize {
    (W * H * 3) as usize
}

#[test]
fn frames_arrive_whole_newest_first_and_unchanged_frames_are_stale() {
    let mut cam = ThreadedCamera::new("test-camera", Painter::new(5));
    let mut buf = vec![0u8; frame_len()];
    let first = cam.capture_into(0, &mut buf);
    assert_eq!(
        first.status,
        Status::Failed(ErrorKind::Disconnected),
        "before activate"
    );
    cam.activate(0).expect("activate");
    let t0 = Instant::now();
    let (mut fresh, mut stale, mut last_seq) = (0u32, 0u32, 0u32);
    while t0.elapsed() < Duration::from_millis(300) {
        let r = cam.capture_into(0, &mut buf);
        match r.status {
            Status::Fresh => {
                fresh += 1;
                assert!(r.value.sequence > last_seq, "sequence goes up");
                last_seq = r.value.sequence;
                let v = buf[0];
                assert!(buf.iter().all(|&b| b == v), "a torn frame");
                assert_eq!(r.value.len(), frame_len());
                assert_eq!(r.value.format, PixelFormat::Rgb8);
            }
            Status::Stale => {
                stale += 1;
                assert_eq!(r.value.sequence, last_seq);
            }
            Status::Failed(k) => assert_eq!(k, ErrorKind::Timeout, "only before the first frame"),
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    // 300 ms at 5 ms a frame, read every ~1 ms: most frames seen, many reads between them.
    assert!(fresh >= 20, "{fresh} fresh frames");
    assert!(stale >= fresh, "{stale} stale reads for {fresh} fresh");
    assert!(cam.stats().frames >= u64::from(fresh));
    cam.deactivate(0).expect("deactivate");
}

#[test]
fn deactivate_stops_the_thread_and_activate_starts_it_again() {
    let mut cam = ThreadedCamera::new("test-camera", Painter::new(5));
    let mut buf = vec![0u8; frame_len()];
    cam.activate(0).expect("activate");
    std::thread::sleep(Duration::from_millis(50));
    let t = Instant::now();
    cam.deactivate(0).expect("deactivate");
    assert!(
        t.elapsed() < Duration::from_secs(1),
        "stop took {:?}",
        t.elapsed()
    );
    let frames = cam.stats().frames;
    assert!(frames > 0);
    assert_eq!(
        cam.capture_into(0, &mut buf).status,
        Status::Failed(ErrorKind::Disconnected)
    );
    std::thread::sleep(Duration::from_millis(30));
    assert_eq!(cam.stats().frames, frames, "no capture while stopped");
    cam.activate(0).expect("activate again");
    let t = Instant::now();
    while cam.stats().frames == frames && t.elapsed() < Duration::from_secs(2) {
        std::thread::sleep(Duration::from_millis(2));
    }
    assert!(cam.stats().frames > frames, "captures again");
}

#[test]
fn a_camera_that_keeps_failing_is_lost_and_a_fatal_error_loses_it_at_once() {
    for fatal in [false, true] {
        let mut p = Painter::new(1);
        p.fail_from = 3;
        p.fatal = fatal;
        let calls = Arc::clone(&p.calls);
        let mut cam = ThreadedCamera::new("test-camera", p);
        let mut buf = vec![0u8; frame_len()];
        cam.activate(0).expect("activate");
        let t = Instant::now();
        while !matches!(
            cam.capture_into(0, &mut buf).status,
            Status::Failed(ErrorKind::InvalidData)
        ) && t.elapsed() < Duration::from_secs(2)
        {
            std::thread::sleep(Duration::from_millis(1));
        }
        assert_eq!(
            cam.capture_into(0, &mut buf).status,
            Status::Failed(ErrorKind::InvalidData),
            "fatal {fatal}"
        );
        let expected = if fatal { 3 } else { 2 + MAX_CONSECUTIVE_ERRORS };
        assert_eq!(calls.load(Ordering::Relaxed), expected, "fatal {fatal}");
        assert_eq!(cam.stats().errors, u64::from(expected - 2));
        cam.deactivate(0).expect("deactivate");
    }
}

#[test]
fn a_short_buffer_is_refused() {
    let mut cam = ThreadedCamera::new("test-camera", Painter::new(1));
    cam.activate(0).expect("activate");
    let mut buf = vec![0u8; frame_len() - 1];
    assert_eq!(
        cam.capture_into(0, &mut buf).status,
        Status::Failed(ErrorKind::InvalidData)
    );
    cam.deactivate(0).expect("deactivate");
}

#[test]
fn capture_into_does_not_allocate() {
    let mut cam = ThreadedCamera::new("test-camera", Painter::new(2));
    let mut buf = vec![0u8; frame_len()];
    cam.activate(0).expect("activate");
    let (mut fresh, mut allocs) = (0, 0);
    let t = Instant::now();
    while t.elapsed() < Duration::from_millis(200) {
        let before = thread_allocations();
        let r = cam.capture_into(0, &mut buf);
        allocs += thread_allocations() - before;
        fresh += u32::from(r.is_fresh());
        std::thread::sleep(Duration::from_millis(1));
    }
    assert!(fresh >= 10, "{fresh} fresh frames");
    assert_eq!(allocs, 0, "allocations in capture_into");
    cam.deactivate(0).expect("deactivate");
}
