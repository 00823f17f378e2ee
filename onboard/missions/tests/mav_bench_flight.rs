//! `onboard run`'s MAV path on a bench: the picking world runs in real time behind the real
//! interfaces, and `real::mav::fly` flies one pick through them as it would on the vehicle:
//!
//! - MAVLink 2 over UDP to the world's autopilot (the real `MavLink` driver);
//! - the EPM board's protocol over a pseudo-terminal (the real `SerialPort` and `EpmLink`; a
//!   pump thread joins the pty to the simulated board's line);
//! - the down camera through the real capture thread and triple buffer, its frames rendered
//!   from the world at 20 Hz (the stand-in for the V4L2 device, which a CI machine lacks).
//!
//! The autopilot's telemetry goes quiet once for 0.6 s mid-flight. The world's truth decides: the object lies in the drop zone and the MAV has landed and
//! disarmed; the loop never allocated. The seed was fixed before the first run.

use std::alloc::System;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use drivers::camera::{FrameSource, SourceError, ThreadedCamera};
use drivers::clock::monotonic_now;
use drivers::epm::{EpmLink, EpmLinkConfig, SerialPort};
use drivers::mav::MavLink;
use epm_firmware::ByteLink;
use hal::Nanos;
use hal::camera::FrameInfo;
use missions::kinds::mav_pick::setup::world;
use missions::real::RunOptions;
use missions::real::mav::{MavHardware, fly};
use runtime::alloc_count::CountingAllocator;
use sim_hal::mav::world::{MavWorld, Place};

#[global_allocator]
static GLOBAL: CountingAllocator<System> = CountingAllocator(System);

/// The trial's seed (fixed before the first run; not one of the figure missions').
const SEED: u64 = 77_001;

type World = Arc<Mutex<MavWorld>>;

fn lock(w: &World) -> std::sync::MutexGuard<'_, MavWorld> {
    w.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// The world's camera as a blocking frame source: a frame every 1/rate of wall time.
struct WorldCamera {
    world: World,
    t0: Nanos,
    info: FrameInfo,
    period: Duration,
    next: Instant,
}

impl FrameSource for WorldCamera {
    fn info(&self) -> FrameInfo {
        self.info
    }

    fn next_frame(&mut self, out: &mut [u8], timeout: Duration) -> Result<bool, SourceError> {
        let wait = self.next.saturating_duration_since(Instant::now());
        if wait > timeout {
            std::thread::sleep(timeout);
            return Ok(false);
        }
        std::thread::sleep(wait);
        self.next += self.period;
        let r = lock(&self.world).capture_into(monotonic_now() - self.t0, out);
        match r.status {
            hal::Status::Fresh => Ok(true),
            hal::Status::Stale => Ok(false),
            hal::Status::Failed(kind) => Err(SourceError {
                what: format!("the world's camera: {kind:?}"),
                kind,
                fatal: false,
            }),
        }
    }
}

/// A pseudo-terminal: (master, the slave's path, the slave kept open).
fn pty() -> (OwnedFd, String, OwnedFd) {
    let (mut master, mut slave) = (-1, -1);
    // SAFETY: two valid out-pointers; no name, termios or window size.
    let rc = unsafe {
        libc::openpty(
            &mut master,
            &mut slave,
            std::ptr::null_mut(),
            std::ptr::null(),
            std::ptr::null(),
        )
    };
    assert_eq!(rc, 0, "openpty: {}", std::io::Error::last_os_error());
    // SAFETY: openpty returned two fresh descriptors we now own.
    let (master, slave) = unsafe { (OwnedFd::from_raw_fd(master), OwnedFd::from_raw_fd(slave)) };
    // SAFETY: a valid descriptor; O_NONBLOCK on a pty master is allowed.
    unsafe {
        let fl = libc::fcntl(master.as_raw_fd(), libc::F_GETFL);
        libc::fcntl(master.as_raw_fd(), libc::F_SETFL, fl | libc::O_NONBLOCK);
    }
    let mut name = [0 as libc::c_char; 128];
    // SAFETY: `name` is writable for its length.
    let rc = unsafe { libc::ttyname_r(slave.as_raw_fd(), name.as_mut_ptr(), name.len()) };
    assert_eq!(rc, 0, "ttyname_r");
    // SAFETY: ttyname_r wrote a NUL-terminated string.
    let path = unsafe { std::ffi::CStr::from_ptr(name.as_ptr()) }
        .to_string_lossy()
        .into_owned();
    (master, path, slave)
}

/// When the autopilot's link towards us goes quiet, s after the start, and for how long: a
/// radio's or a serial link's gap, no telemetry for 0.6 s while our setpoints still arrive (the
/// pick task must hold on, not give up; the driver's heartbeat timeout is 1 s).
const GAP_FROM_S: f64 = 12.0;
const GAP_S: f64 = 0.6;

/// Advances the world to wall time and moves the EPM line's bytes between the pty and the
/// board, every millisecond, until `stop`; its telemetry goes quiet once.
fn run_world(world: World, t0: Nanos, master: OwnedFd, stop: Arc<AtomicBool>) {
    let mut line = lock(&world).take_epm_link().expect("the board's line");
    let mut buf = [0u8; 256];
    while !stop.load(Ordering::Relaxed) {
        let t_s = (monotonic_now() - t0) as f64 * 1e-9;
        lock(&world).autopilot_mut().controls_mut().silent =
            (GAP_FROM_S..GAP_FROM_S + GAP_S).contains(&t_s);
        // SAFETY: `buf` is writable for its length; the fd is open.
        let n = unsafe { libc::read(master.as_raw_fd(), buf.as_mut_ptr().cast(), buf.len()) };
        if n > 0 {
            let _ = line.write(&buf[..n as usize]);
        }
        lock(&world).advance_to(monotonic_now() - t0);
        if let Ok(n) = line.read(&mut buf)
            && n > 0
        {
            // SAFETY: `buf[..n]` is initialised; the fd is open.
            unsafe { libc::write(master.as_raw_fd(), buf.as_ptr().cast(), n) };
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}

#[test]
fn one_pick_flies_through_the_real_interfaces_in_real_time() {
    // Logging on at info, as an operator would run it: the drivers' news (offboard, armed, a
    // refusal) comes from inside the cycle and must not allocate there (`runtime::rt_log`).
    let logger = env_logger::Builder::new()
        .is_test(true)
        .parse_filters("info")
        .build();
    let level = logger.filter();
    runtime::rt_log::install(Box::new(logger), level).expect("the logger");
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let robot_path = root.join("config/robots/mav.toml");
    let mission_path = root.join("tests/missions/pick_short.toml");
    let mut robot = settings::load_robot(&robot_path).expect("robot");
    let (mission, _) = settings::load_mission(&mission_path).expect("mission");
    let m = mission.mav_pick.clone().expect("[mav_pick]");
    let camera = robot.camera.clone().expect("[camera]");
    let goal = mission.goals[0];
    let (w, draw) = world(&m, &goal, &camera, SEED).expect("world");
    let info = FrameInfo {
        width: camera.intrinsics.width,
        height: camera.intrinsics.height,
        stride: camera.intrinsics.width * 3,
        format: hal::camera::PixelFormat::Rgb8,
        sequence: 0,
    };
    assert_eq!(info.len(), w.frame_len());
    let addr = w.autopilot_addr();
    let world: World = Arc::new(Mutex::new(w));
    let t0 = monotonic_now();

    let (master, slave_path, _slave) = pty();
    let stop = Arc::new(AtomicBool::new(false));
    let sim = {
        let (world, stop) = (Arc::clone(&world), Arc::clone(&stop));
        std::thread::spawn(move || run_world(world, t0, master, stop))
    };

    let mut link = robot.devices.mavlink.clone().expect("devices.mavlink");
    link.connection = format!("udpout:{addr}");
    robot.devices.mavlink = Some(link.clone());
    let source: Box<dyn FrameSource> = Box::new(WorldCamera {
        world: Arc::clone(&world),
        t0,
        info,
        period: Duration::from_secs_f64(1.0 / camera.rate_hz),
        next: Instant::now(),
    });
    let hw = MavHardware {
        mav: Some(MavLink::from_settings(&link).expect("MAVLink")),
        epm: Some(EpmLink::new(
            SerialPort::open(&slave_path, 115_200).expect("the pty"),
            EpmLinkConfig::default(),
        )),
        camera: Some(ThreadedCamera::new("camera", source)),
    };
    let opts = RunOptions {
        mission: Some(mission_path.clone()),
        ns: Some(format!("bench-{}", std::process::id())),
        seconds: Some(m.trial_timeout_s),
        json: false,
    };
    let started = Instant::now();
    let report = fly(&robot_path, &robot, &opts, hw).expect("the flight");
    stop.store(true, Ordering::Relaxed);
    let _ = sim.join();
    let w = lock(&world);
    let delivered = w.objects().iter().any(|o| o.place == Place::Delivered);
    let secs = started.elapsed().as_secs_f64();
    eprintln!("{draw:?}: {report:?} in {secs:.1} s");
    assert!(
        delivered,
        "the world has the object in the drop zone: {report:?}"
    );
    assert!(report.delivered, "{report:?}");
    assert!(
        report.safe_state_confirmed && !report.armed_at_end,
        "landed and disarmed"
    );
    assert!(report.ended_as_asked());
    assert_eq!(report.alloc_per_cycle_max, 0, "the loop allocated");
    assert!(report.frames > 100, "{} frames", report.frames);
    assert!(
        report.pulse_energy_j > 0.0,
        "the board accounted its pulses"
    );
    // The loop held the robot file's 50 Hz, and a setpoint went out in nearly every cycle (not
    // while preparing: the stream starts with the take-off).
    let rate = report.cycles as f64 / report.duration_s;
    assert!(rate >= 45.0, "{rate:.1} cycles/s");
    let share = f64::from(report.mavlink.setpoints_sent) / report.cycles as f64;
    assert!(
        share >= 0.75,
        "setpoints in {:.0} % of the cycles",
        100.0 * share
    );
    assert_eq!(report.mavlink.garbage_bytes, 0);
    assert_eq!(report.mavlink.heartbeat_losses, 0);
}
