//! The tracked drive base over CANopen: two CiA 402 drives (left and right track) in cyclic
//! synchronous velocity mode on any `hal::can::CanBus` (SocketCAN, the simulated bus in
//! process, or its bridge to another process), as a `hal::base::DriveBase`.
//!
//! One cycle: [`DriveBase::read_odometry`] takes every received frame to the drivers and
//! integrates odometry from the drives' position feedback (encoder increments -> sprocket angle
//! through the gear -> track travel through the sprocket radius and the slip prior);
//! [`DriveBase::command`] ramps the twist within the robot's limits, turns it into sprocket
//! speeds, queues each drive's RPDO and, every `sync_divisor` cycles, SYNC, and flushes. Nothing
//! allocates or blocks; at most [`RX_PER_CYCLE`] frames are read per cycle.
//!
//! Faults ([`BaseFault`]): a drive's fault (EMCY over-current or another, a faulted statusword),
//! a lost link (bus-off, heartbeat, missing TPDOs, an unexpected reboot) or a storm of bus
//! errors stops both tracks in the cycle it is seen and makes `command` fail, so the safety task
//! holds the robot. After `recovery_delay` the base tries to recover (bus restart, fault reset,
//! a new bring-up), at most `max_recoveries` times per fault; then the fault latches.

pub mod bring_up;
pub mod config;
pub mod kinematics;

use canopen::drive::{Cia402Drive, DriveCommand, DriveFault, DrivePhase, DriveStatus};
use canopen::emcy;
use canopen::io::{self, TxQueue};
use canopen::sync::SyncProducer;
use hal::base::{DriveBase, Odometry, VelocityCommand};
use hal::can::{BusState, CanBus, CanController, CanFault, CanRxLog};
use hal::{ErrorKind, Nanos, Reading};

pub use bring_up::BringUpError;
pub use config::TrackedBaseConfig;
use kinematics::{TwistRamp, integrate};

/// Frames read per cycle at most: two drives send two TPDOs and a heartbeat each per SYNC; 64
/// leaves room for SDO traffic and EMCYs and bounds a babbling node's cost.
pub const RX_PER_CYCLE: usize = 64;

/// Bus errors within [`BUS_ERROR_WINDOW_NS`] above which the bus is not trusted (our choice:
/// 20 per second is ~3 % of the frames of two drives at 100 Hz; CAN repeats a destroyed frame,
/// so fewer are tolerated and counted).
pub const BUS_ERROR_LIMIT: u32 = 20;
/// The window of [`BUS_ERROR_LIMIT`].
pub const BUS_ERROR_WINDOW_NS: Nanos = 1_000_000_000;

/// A fault of the base, by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum BaseFault {
    /// The controller's CAN node went bus-off.
    BusOff = 0,
    /// A drive reported over-current (EMCY 0x2310).
    OverCurrent = 1,
    /// A drive reported another error by EMCY, or its statusword shows a fault.
    DriveFault = 2,
    /// A drive's heartbeat stopped.
    HeartbeatLost = 3,
    /// A drive sent no TPDO while enabled.
    PdoTimeout = 4,
    /// A drive rebooted on its own.
    NodeReset = 5,
    /// Too many bus errors (corrupted frames, error frames).
    BusErrors = 6,
    /// A bring-up failed (SDO, boot, wrong device).
    BringUp = 7,
}

impl BaseFault {
    /// Every fault, in order.
    pub const ALL: [Self; 8] = [
        Self::BusOff,
        Self::OverCurrent,
        Self::DriveFault,
        Self::HeartbeatLost,
        Self::PdoTimeout,
        Self::NodeReset,
        Self::BusErrors,
        Self::BringUp,
    ];

    /// The name in logs and reports.
    pub const fn name(self) -> &'static str {
        match self {
            Self::BusOff => "bus_off",
            Self::OverCurrent => "over_current",
            Self::DriveFault => "drive_fault",
            Self::HeartbeatLost => "heartbeat_lost",
            Self::PdoTimeout => "pdo_timeout",
            Self::NodeReset => "node_reset",
            Self::BusErrors => "bus_errors",
            Self::BringUp => "bring_up",
        }
    }

    /// The base fault of a drive's.
    pub const fn of(f: DriveFault) -> Self {
        match f {
            DriveFault::Emcy(emcy::code::OVER_CURRENT) => Self::OverCurrent,
            DriveFault::Emcy(_) | DriveFault::Drive => Self::DriveFault,
            DriveFault::HeartbeatLost => Self::HeartbeatLost,
            DriveFault::BusOff => Self::BusOff,
            DriveFault::NodeReset => Self::NodeReset,
            DriveFault::PdoTimeout => Self::PdoTimeout,
            DriveFault::Sdo { .. } | DriveFault::WrongDevice(_) | DriveFault::BootTimeout => {
                Self::BringUp
            }
        }
    }

    /// The generic kind a command fails with while this fault holds.
    pub const fn kind(self) -> ErrorKind {
        match self {
            Self::OverCurrent | Self::DriveFault => ErrorKind::DeviceFault,
            Self::BusErrors => ErrorKind::InvalidData,
            _ => ErrorKind::Disconnected,
        }
    }
}

/// The fault the base holds now.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActiveFault {
    /// Which.
    pub fault: BaseFault,
    /// The track whose drive raised it (0 left, 1 right; `None`: the bus).
    pub track: Option<usize>,
    /// When it was seen.
    pub since_ns: Nanos,
    /// The base cycle it was seen in.
    pub cycle: u64,
    /// Recovery attempts so far.
    pub attempts: u32,
    /// When the next attempt may start.
    pub next_attempt_ns: Nanos,
    /// Both tracks have been commanded to stop.
    pub stop_sent: bool,
}

/// What the base counted since start-up.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BaseReport {
    /// Faults seen, by [`BaseFault`] index.
    pub faults: [u32; 8],
    /// Faults recovered from.
    pub recoveries: u32,
    /// A fault outlived every recovery attempt.
    pub latched: Option<BaseFault>,
    /// The most cycles from a fault's detection to both tracks commanded to stop.
    pub detect_to_stop_cycles_max: u64,
    /// Bus errors seen (corrupted frames, error frames, overruns).
    pub bus_errors: u64,
    /// Frames received.
    pub frames_rx: u64,
    /// Frames sent.
    pub frames_tx: u64,
    /// Frames the transmit queue dropped.
    pub frames_dropped: u64,
    /// Cycles run.
    pub cycles: u64,
    /// Bus restarts the controller refused.
    pub restart_failures: u32,
}

/// The tracked base on bus `B`.
pub struct TrackedBase<B> {
    cfg: TrackedBaseConfig,
    bus: B,
    drives: [Cia402Drive; 2],
    status: [DriveStatus; 2],
    tx: TxQueue,
    sync: SyncProducer,
    ramp: TwistRamp,
    odom: Odometry,
    /// Position counts the odometry last integrated to (`None`: no reference, after start-up
    /// or a drive's reboot, which restarts its counter).
    last_counts: Option<[i32; 2]>,
    odom_stamp_ns: Nanos,
    fault: Option<ActiveFault>,
    quick_stop: bool,
    reset_pulse: bool,
    bus_errors_window: (Nanos, u32),
    rx_log: CanRxLog,
    report: BaseReport,
}

impl<B: CanBus + CanController> TrackedBase<B> {
    /// A base on `bus` with odometry starting at `start` (set-up; nothing is sent yet).
    pub fn new(cfg: TrackedBaseConfig, bus: B, start: Odometry) -> Self {
        Self {
            drives: [Cia402Drive::new(cfg.left), Cia402Drive::new(cfg.right)],
            status: [DriveStatus::default(); 2],
            tx: TxQueue::new(),
            sync: SyncProducer::new(0, 0, 0),
            ramp: TwistRamp::default(),
            odom: start,
            last_counts: None,
            odom_stamp_ns: 0,
            fault: None,
            quick_stop: false,
            reset_pulse: false,
            bus_errors_window: (0, 0),
            rx_log: CanRxLog::default(),
            report: BaseReport::default(),
            cfg,
            bus,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &TrackedBaseConfig {
        &self.cfg
    }

    /// The drives' latest statuses (left, right).
    pub fn drive_status(&self) -> &[DriveStatus; 2] {
        &self.status
    }

    /// The fault held now.
    pub fn fault(&self) -> Option<ActiveFault> {
        self.fault
    }

    /// Counters since start-up.
    pub fn report(&self) -> BaseReport {
        self.report
    }

    /// The bus (a mission's statistics, a test's fault injection).
    pub fn bus_mut(&mut self) -> &mut B {
        &mut self.bus
    }

    /// True when both drives follow their targets.
    pub fn is_enabled(&self) -> bool {
        self.status.iter().all(DriveStatus::is_enabled)
    }

    /// What the last read step received (the hal input a record keeps).
    pub fn rx_log(&self) -> &CanRxLog {
        &self.rx_log
    }

    /// The read step: every waiting frame to the drivers, then odometry.
    fn pump(&mut self, now: Nanos) {
        let drives = &mut self.drives;
        let report = &mut self.report;
        let window = &mut self.bus_errors_window;
        let log = &mut self.rx_log;
        log.clear();
        io::receive(&mut self.bus, RX_PER_CYCLE, |r| match r {
            Ok(f) => {
                log.push(Ok(&f));
                report.frames_rx += 1;
                for d in drives.iter_mut() {
                    if d.on_frame(now, &f) {
                        break;
                    }
                }
            }
            Err(fault) => {
                log.push(Err(fault));
                if !matches!(fault, CanFault::Restarted | CanFault::ErrorPassive) {
                    drives.iter_mut().for_each(|d| d.on_bus_fault(fault));
                }
                if let CanFault::Bus(_) = fault {
                    report.bus_errors += 1;
                    if now.saturating_sub(window.0) > BUS_ERROR_WINDOW_NS {
                        *window = (now, 0);
                    }
                    window.1 += 1;
                }
            }
        });
        if self.bus.bus_state() == BusState::BusOff {
            self.drives
                .iter_mut()
                .for_each(|d| d.on_bus_fault(CanFault::BusOff));
        }
    }

    fn integrate_odometry(&mut self) {
        let s = [self.drives[0].status(), self.drives[1].status()];
        if !(s[0].fresh && s[1].fresh) {
            return;
        }
        let counts = [s[0].actual.position_counts, s[1].actual.position_counts];
        let (v_l, v_r) = (
            self.cfg.left.scaling.to_rad(s[0].actual.velocity_counts),
            self.cfg.right.scaling.to_rad(s[1].actual.velocity_counts),
        );
        let stamp = s[0].stamp_ns.max(s[1].stamp_ns);
        if let Some(last) = self.last_counts {
            // Increments wrap like the drive's 32-bit counter.
            let dl = self
                .cfg
                .left
                .scaling
                .to_rad(counts[0].wrapping_sub(last[0]));
            let dr = self
                .cfg
                .right
                .scaling
                .to_rad(counts[1].wrapping_sub(last[1]));
            let (ds, dth) = self.cfg.geometry.body_increment(dl, dr);
            integrate(&mut self.odom, ds, dth);
        }
        let (v, w) = self.cfg.geometry.body_increment(v_l, v_r);
        self.odom.linear_mps = v;
        self.odom.angular_radps = w;
        self.odom_stamp_ns = stamp;
        self.last_counts = Some(counts);
    }

    /// More bus errors than the limit in the current window.
    fn bus_storm(&self, now: Nanos) -> bool {
        let (start, n) = self.bus_errors_window;
        n > BUS_ERROR_LIMIT && now.saturating_sub(start) <= BUS_ERROR_WINDOW_NS
    }

    /// Declares a fault the drives or the bus show, if none is held.
    fn watch(&mut self, now: Nanos) {
        let drive = (0..2).find_map(|k| {
            let st = self.drives[k].status();
            (st.phase == DrivePhase::Faulted)
                .then_some((k, st.fault.map_or(BaseFault::DriveFault, BaseFault::of)))
        });
        let storm = self.bus_storm(now);
        let seen = match drive {
            Some((k, f)) => Some((f, Some(k))),
            None if storm => Some((BaseFault::BusErrors, None)),
            None => None,
        };
        if self.fault.is_some() {
            return;
        }
        if let Some((fault, track)) = seen {
            let track = if fault == BaseFault::BusOff {
                None
            } else {
                track
            };
            // Not logged here: a log line may allocate inside the cycle. The report and the
            // safety task's events (logged between cycles) name it.
            self.report.faults[fault as usize] += 1;
            self.fault = Some(ActiveFault {
                fault,
                track,
                since_ns: now,
                cycle: self.report.cycles,
                attempts: 0,
                next_attempt_ns: now + self.cfg.recovery_delay_ns,
                stop_sent: false,
            });
            self.ramp = TwistRamp::default();
            if fault == BaseFault::NodeReset {
                self.last_counts = None;
            }
        }
    }

    /// While a fault holds: recover when it is gone, try the next recovery step when due.
    fn recover(&mut self, now: Nanos) {
        self.reset_pulse = false;
        let Some(mut f) = self.fault else {
            return;
        };
        let quiet = !self.bus_storm(now);
        // Stopped for the recovery delay at least, whatever the fault: a bus that calmed down
        // for a moment or a drive that was never disabled does not restart the motion at once.
        let waited = now.saturating_sub(f.since_ns) >= self.cfg.recovery_delay_ns;
        if waited
            && self.is_enabled()
            && self.bus.bus_state() != BusState::BusOff
            && quiet
            && f.stop_sent
        {
            self.report.recoveries += 1;
            self.fault = None;
            return;
        }
        if now < f.next_attempt_ns || self.report.latched.is_some() {
            return;
        }
        if f.attempts >= self.cfg.max_recoveries {
            self.report.latched = Some(f.fault);
            return;
        }
        if self.bus.bus_state() == BusState::BusOff {
            // Restart first; the drives are brought up again once the node is back.
            if self.bus.restart().is_err() {
                self.report.restart_failures += 1;
            }
            f.next_attempt_ns = now + self.cfg.period_ns * 10;
        } else {
            self.reset_pulse = true;
            f.attempts += 1;
            f.next_attempt_ns = now + self.cfg.recovery_delay_ns;
        }
        self.fault = Some(f);
    }

    /// The write step with twist `goal`.
    fn drive(&mut self, goal: VelocityCommand, now: Nanos) -> Result<(), ErrorKind> {
        self.recover(now);
        let stop = self.fault.is_some() || self.quick_stop;
        let dt = self.cfg.period_ns as f64 * 1e-9;
        let twist = if stop {
            self.ramp = TwistRamp::default();
            VelocityCommand::STOP
        } else {
            self.ramp.step(goal, &self.cfg.limits, dt)
        };
        let (wl, wr) = self.cfg.geometry.sprocket_speeds(twist);
        for (k, target) in [wl, wr].into_iter().enumerate() {
            let faulted = self.drives[k].status().phase == DrivePhase::Faulted;
            let cmd = DriveCommand {
                enable: true,
                quick_stop: self.quick_stop,
                fault_reset: self.reset_pulse && faulted,
                target,
            };
            self.status[k] = self.drives[k].update(now, &cmd, &mut self.tx);
        }
        if self
            .report
            .cycles
            .is_multiple_of(u64::from(self.cfg.sync_divisor))
        {
            self.tx.push(self.sync.frame());
        }
        self.flush(now);
        if let Some(f) = self.fault.as_mut()
            && !f.stop_sent
        {
            f.stop_sent = true;
            let c = self.report.cycles - f.cycle;
            self.report.detect_to_stop_cycles_max = self.report.detect_to_stop_cycles_max.max(c);
        }
        match self.fault {
            Some(f) => Err(f.fault.kind()),
            None => Ok(()),
        }
    }

    fn flush(&mut self, now: Nanos) {
        let before = self.tx.dropped();
        match self.tx.flush(&mut self.bus) {
            Ok(n) => self.report.frames_tx += n as u64,
            Err(fault) => {
                // A bus that refuses frames: the queue is this cycle's; the next cycle starts
                // over with fresh targets.
                self.tx.clear();
                self.drives.iter_mut().for_each(|d| d.on_bus_fault(fault));
                self.watch(now);
            }
        }
        self.report.frames_dropped += self.tx.dropped() - before;
    }
}

impl<B: CanBus + CanController> hal::Device for TrackedBase<B> {
    type Error = ErrorKind;

    /// Quick stop on both drives, sent at once (and on every later cycle).
    fn safe_state(&mut self, now: Nanos) -> Result<(), ErrorKind> {
        self.quick_stop = true;
        let _ = self.drive(VelocityCommand::STOP, now);
        if self.tx.is_empty() {
            Ok(())
        } else {
            Err(ErrorKind::Busy)
        }
    }
}

impl<B: CanBus + CanController> DriveBase for TrackedBase<B> {
    fn read_odometry(&mut self, now: Nanos) -> Reading<Odometry> {
        self.report.cycles += 1;
        self.pump(now);
        self.integrate_odometry();
        self.watch(now);
        let fresh_within = 2 * self.cfg.period_ns * u64::from(self.cfg.sync_divisor);
        match self.fault {
            Some(f) if self.last_counts.is_none() => {
                Reading::failed(self.odom, f.fault.kind(), now)
            }
            _ if self.last_counts.is_some() => {
                Reading::fresh(self.odom, self.odom_stamp_ns).aged(now, fresh_within)
            }
            _ => Reading::failed(self.odom, ErrorKind::Timeout, now),
        }
    }

    fn command(&mut self, cmd: VelocityCommand, now: Nanos) -> Result<(), ErrorKind> {
        self.drive(cmd, now)
    }
}
