//! The EPM driver against the real firmware on the simulated board (`sim_hal::epm`): over the
//! in-memory line, and over a real serial port (a pseudo-terminal) through termios.

use std::alloc::System;

use drivers::epm::{EpmLink, EpmLinkConfig, SerialPort};
use epm_firmware::{ByteLink, Reply};
use hal::Device;
use hal::epm::grip::{Grip, GripConfig, GripDetector};
use hal::epm::{EpmCommand, EpmDriver, EpmFaults, EpmRefusal, EpmState, EpmStatus};
use hal::mav::MavState;
use hal::{ErrorKind, Nanos, Reading, Status};
use sim_hal::epm::{SimBoardConfig, SimEpmBoard, SimEpmLink};

use runtime::alloc_count::{CountingAllocator, thread_allocations};

// Counts per thread, so the tests running beside each other do not blur each other's counts.
#[global_allocator]
static GLOBAL: CountingAllocator<System> = CountingAllocator(System);

const MS: Nanos = 1_000_000;
/// The control loop's period in these tests (ours: 100 Hz).
const CYCLE: Nanos = 10 * MS;

struct Rig<L> {
    board: SimEpmBoard,
    driver: EpmLink<L>,
    now: Nanos,
    last: Reading<EpmStatus>,
}

impl<L: ByteLink> Rig<L> {
    /// One control cycle: the world (the board) advances, then the loop reads the device.
    fn cycle(&mut self) -> Reading<EpmStatus> {
        self.now += CYCLE;
        self.board.advance_to(self.now);
        self.last = self.driver.read_status(self.now);
        self.last
    }

    fn run_until(&mut self, what: &str, limit: Nanos, pred: impl Fn(&Reading<EpmStatus>) -> bool) {
        let end = self.now + limit;
        while !pred(&self.cycle()) {
            assert!(self.now < end, "never {what}: {:?}", self.last);
        }
    }

    fn charged(&mut self) {
        self.run_until("ready", 3_000 * MS, |r| r.is_fresh() && r.value.ready);
    }
}

fn rig() -> Rig<SimEpmLink> {
    let (board, link) = SimEpmBoard::new(SimBoardConfig::default());
    let mut driver = EpmLink::new(link, EpmLinkConfig::default());
    driver.activate(0).expect("activate");
    Rig {
        board,
        driver,
        now: 0,
        last: Reading::default(),
    }
}

#[test]
fn charges_magnetizes_and_demagnetizes_through_the_simulated_board() {
    let mut r = rig();
    let first = r.cycle();
    assert_eq!(
        first.status,
        Status::Failed(ErrorKind::Timeout),
        "no status yet"
    );
    r.run_until("a status", 100 * MS, |s| s.is_fresh());
    assert_eq!(
        r.last.value.state,
        EpmState::Unknown,
        "the board starts not knowing"
    );
    r.charged();
    assert!(r.last.value.charging);
    r.driver
        .request(EpmCommand::Magnetize, r.now)
        .expect("sent");
    let asked = r.now;
    r.run_until("magnetized", 100 * MS, |s| {
        s.value.state == EpmState::Magnetized
    });
    // The status after a pulse is asked for at once, not a status period later.
    assert!(r.now - asked <= 2 * CYCLE, "{} ms", (r.now - asked) / MS);
    assert_eq!(r.board.truth().magnet, epm_firmware::MagnetState::On);
    let s = r.last.value;
    assert_eq!(s.pulse_count, 1);
    assert!(
        (2.3..2.8).contains(&s.energy_used_j),
        "{} J",
        s.energy_used_j
    );
    let (board, _) = r.driver.board().expect("status");
    assert!((2_500..2_510).contains(&board.last_width_us));
    // The board's 1 s minimum interval between pulses.
    for _ in 0..100 {
        r.cycle();
    }
    assert!(r.last.value.ready, "recharged within the interval");
    r.driver
        .request(EpmCommand::Demagnetize, r.now)
        .expect("sent");
    r.run_until("released", 100 * MS, |s| {
        s.value.state == EpmState::Demagnetized
    });
    assert_eq!(r.board.truth().magnet, epm_firmware::MagnetState::Off);
    assert_eq!(r.driver.stats().bad_frames, 0);
}

#[test]
fn read_status_and_request_do_not_allocate() {
    let mut r = rig();
    let (mut in_driver, mut requests) = (0, 0);
    for k in 1..=600u64 {
        r.now = k * CYCLE;
        // The simulated board may allocate; only the driver's calls count.
        r.board.advance_to(r.now);
        let before = thread_allocations();
        let s = r.driver.read_status(r.now);
        if s.value.ready && k % 150 == 0 {
            let cmd = [EpmCommand::Magnetize, EpmCommand::Demagnetize][requests % 2];
            requests += usize::from(r.driver.request(cmd, r.now).is_ok());
        }
        in_driver += thread_allocations() - before;
    }
    assert!(requests >= 3, "pulses were requested ({requests})");
    assert!(r.board.truth().pulses >= 2, "and fired");
    assert_eq!(in_driver, 0, "allocations inside read_status/request");
}

#[test]
fn refusals_come_back_in_the_status_and_a_second_request_waits() {
    let mut r = rig();
    r.run_until("a status", 100 * MS, |s| s.is_fresh());
    r.driver
        .request(EpmCommand::Magnetize, r.now)
        .expect("sent");
    assert_eq!(
        r.driver.request(EpmCommand::Demagnetize, r.now),
        Err(ErrorKind::Busy),
        "one command waits for its reply at a time"
    );
    r.run_until("the refusal", 200 * MS, |s| s.value.last_refusal.is_some());
    assert_eq!(r.last.value.last_refusal, Some(EpmRefusal::NotCharged));
    assert!(matches!(
        r.driver.last_reply(),
        Some(Reply::Nack {
            reason: epm_firmware::Refusal::NotCharged,
            ..
        })
    ));
    assert_eq!(r.driver.stats().refusals, 1);
    assert_eq!(r.board.truth().pulses, 0);
}

#[test]
fn a_lost_ack_is_retried_and_never_fires_a_second_pulse() {
    let mut r = rig();
    r.charged();
    // Right after a status arrived the next request is a period away: the ack is the next
    // thing the board sends, and it is lost.
    let stamp = r.last.stamp_ns;
    r.run_until("a new status", 100 * MS, |s| s.stamp_ns != stamp);
    r.driver
        .request(EpmCommand::Magnetize, r.now)
        .expect("sent");
    r.board.lose_replies(7); // the ack's whole frame
    for _ in 0..30 {
        if !r.driver.is_waiting() {
            break;
        }
        r.cycle();
    }
    assert!(matches!(
        r.driver.last_reply(),
        Some(Reply::Ack { command: 3, .. })
    ));
    assert_eq!(r.driver.stats().retries, 1);
    assert_eq!(
        r.board.truth().pulses,
        1,
        "the retry was answered from memory"
    );
    r.run_until("magnetized", 100 * MS, |s| {
        s.value.state == EpmState::Magnetized
    });
}

#[test]
fn silence_makes_the_reading_stale_and_fresh_again() {
    let mut r = rig();
    r.run_until("a status", 100 * MS, |s| s.is_fresh());
    r.board.set_link_up(false);
    r.run_until("stale", 1_000 * MS, |s| s.status == Status::Stale);
    assert!(r.driver.stats().timeouts > 0);
    r.board.set_link_up(true);
    r.run_until("fresh", 200 * MS, |s| s.is_fresh());
}

#[test]
fn safe_state_keeps_the_magnet_and_sends_nothing() {
    let mut r = rig();
    r.charged();
    r.driver.safe_state(r.now).expect("safe");
    assert_eq!(
        r.driver.request(EpmCommand::Magnetize, r.now),
        Err(ErrorKind::NotSupported)
    );
    r.run_until("stale", 1_000 * MS, |s| s.status == Status::Stale);
    assert_eq!(r.board.truth().pulses, 0);
    // Deactivating after activate turns the charger off.
    r.driver.activate(r.now).expect("activate");
    r.run_until("fresh", 200 * MS, |s| s.is_fresh());
    r.driver.deactivate(r.now).expect("deactivate");
    for _ in 0..5 {
        r.cycle();
    }
    assert!(!r.board.power().charger_on());
}

#[test]
fn faults_and_the_grip_check_read_through_the_driver() {
    let mut r = rig();
    r.charged();
    r.driver
        .request(EpmCommand::Magnetize, r.now)
        .expect("sent");
    r.run_until("magnetized", 100 * MS, |s| {
        s.value.state == EpmState::Magnetized
    });
    // The MAV carries a 0.52 kg plate (table III): its weight pulls down.
    let mut grip = GripDetector::new(GripConfig::default());
    let load = MavState {
        external_force_n: [0.0, 0.0, -0.52 * 9.81],
        ..MavState::default()
    };
    let mut g = Grip::Unknown;
    for _ in 0..30 {
        let epm = r.cycle();
        g = grip.update(&epm, &Reading::fresh(load, r.now), r.now);
    }
    assert_eq!(g, Grip::Holding);
    // A bridge fault latches on the board and shows in the status.
    r.board.power_mut().faults.bridge_fault_pin = true;
    r.run_until("the fault", 200 * MS, |s| !s.value.faults.is_empty());
    assert_eq!(r.last.value.faults, EpmFaults::BRIDGE);
    assert_eq!(
        r.last.value.state,
        EpmState::Magnetized,
        "the magnet holds through it"
    );
    assert!(!r.last.value.charging);
    r.board.power_mut().faults.bridge_fault_pin = false;
    r.driver.clear_faults(r.now).expect("sent");
    r.run_until("cleared", 200 * MS, |s| s.value.faults.is_empty());
}

/// The controlling side of a pseudo-terminal, non-blocking: the board's end of the "cable".
struct PtyMaster(std::os::fd::OwnedFd);

impl PtyMaster {
    /// A new pseudo-terminal: its master and the path of its slave (the serial port).
    fn open() -> (Self, String) {
        use std::os::fd::FromRawFd;
        // SAFETY: plain libc calls on the descriptor they return; `name` is large enough for a
        // /dev/pts path and `ptsname_r` NUL-terminates it.
        unsafe {
            let fd = libc::posix_openpt(libc::O_RDWR | libc::O_NOCTTY | libc::O_NONBLOCK);
            assert!(fd >= 0, "posix_openpt: {}", std::io::Error::last_os_error());
            assert_eq!(libc::grantpt(fd), 0);
            assert_eq!(libc::unlockpt(fd), 0);
            let mut name = [0 as libc::c_char; 128];
            assert_eq!(libc::ptsname_r(fd, name.as_mut_ptr(), name.len()), 0);
            let path = std::ffi::CStr::from_ptr(name.as_ptr())
                .to_string_lossy()
                .into_owned();
            (Self(std::os::fd::OwnedFd::from_raw_fd(fd)), path)
        }
    }

    /// Moves bytes both ways between the pseudo-terminal and the simulated board's line.
    fn pump(&mut self, line: &mut SimEpmLink) {
        use std::os::fd::AsRawFd;
        let fd = self.0.as_raw_fd();
        let mut buf = [0u8; 256];
        loop {
            // SAFETY: `buf` is valid for its length; the descriptor is open.
            let n = unsafe { libc::read(fd, buf.as_mut_ptr().cast(), buf.len()) };
            if n <= 0 {
                break;
            }
            line.write(&buf[..n as usize]).expect("sim line");
        }
        let n = line.read(&mut buf).expect("sim line");
        // SAFETY: as above.
        let w = unsafe { libc::write(fd, buf.as_ptr().cast(), n) };
        assert_eq!(w, n as isize, "the pty takes a status answer whole");
    }
}

#[test]
fn the_same_driver_runs_over_a_real_serial_port() {
    let (mut master, slave) = PtyMaster::open();
    let port = SerialPort::open(&slave, 115_200).expect("open the pty as a serial port");
    assert_eq!(port.path(), slave);
    let (mut board, mut line) = SimEpmBoard::new(SimBoardConfig::default());
    let mut driver = EpmLink::new(port, EpmLinkConfig::default());
    driver.activate(0).expect("activate");
    let mut now = 0;
    let mut cycle = |driver: &mut EpmLink<SerialPort>| {
        now += CYCLE;
        master.pump(&mut line);
        board.advance_to(now);
        master.pump(&mut line);
        (driver.read_status(now), now)
    };
    let mut requested = false;
    for _ in 0..400 {
        let (s, t) = cycle(&mut driver);
        if s.is_fresh() && s.value.ready && !requested {
            driver.request(EpmCommand::Magnetize, t).expect("sent");
            requested = true;
        }
        if s.value.state == EpmState::Magnetized {
            assert_eq!(s.value.pulse_count, 1);
            assert_eq!(driver.stats().bad_frames, 0);
            return;
        }
    }
    panic!("never magnetized over the pty: {:?}", driver.stats());
}
