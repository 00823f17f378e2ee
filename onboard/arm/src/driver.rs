//! Six CiA 402 joints in cyclic synchronous position mode on one CAN bus, as a
//! `hal::arm::Arm`: the read step drains the bus (bounded) into the six
//! `canopen::drive::Cia402Drive`s; the write step updates each with its joint's target (bring-up,
//! enabling, CSP targets, faults), sends their frames, then SYNC, on which the joints take the
//! targets and answer with their TPDOs for the next read.
//!
//! Recovery: a joint that faulted is reset by the driver after `recover_after_ns` and again
//! every `recover_after_ns` while the fault lasts (a rising fault reset: the controlword's for
//! the drive's own faults, NMT reset communication and a new bring-up for a lost link). The
//! other joints keep holding their targets meanwhile. Nothing allocates.

use canopen::TxQueue;
use canopen::drive::{Cia402Drive, DriveCommand, DriveConfig, DriveFault, DrivePhase};
use canopen::sync::SyncProducer;
use hal::arm::{Arm, ArmHealth, JointCommand, JointCommandMode, JointState, MAX_JOINTS};
use hal::can::{AsCanFault, CanBus, CanFrame};
use hal::{Device, ErrorKind, Nanos, Reading};

use crate::JOINTS;

/// Frames one read takes at most: 12 TPDOs per SYNC, heartbeats, EMCYs and the sensor's
/// frames the arm's socket also sees; our bound.
pub const MAX_FRAMES_PER_READ: usize = 96;

/// The driver's set-up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CanArmConfig {
    /// The six joints' drive configurations (CSP).
    pub joints: [DriveConfig; JOINTS],
    /// Wait this long in a fault before a reset, and between resets, ns.
    pub recover_after_ns: Nanos,
    /// The window of `recent_bus_errors`, ns.
    pub bus_error_window_ns: Nanos,
}

/// The driver.
pub struct CanArm<B> {
    bus: B,
    cfg: CanArmConfig,
    drives: [Cia402Drive; JOINTS],
    tx: TxQueue,
    sync: SyncProducer,
    faulted_since: [Option<Nanos>; JOINTS],
    reset_pulse: [bool; JOINTS],
    hold: Option<[f64; JOINTS]>,
    health: ArmHealth,
    window_start: Nanos,
    window_errors: u32,
    last_lost: u8,
}

impl<B: CanBus> CanArm<B> {
    /// A driver for the joints of `cfg` on `bus`.
    pub fn new(bus: B, cfg: CanArmConfig) -> Self {
        Self {
            bus,
            drives: cfg.joints.map(Cia402Drive::new),
            tx: TxQueue::new(),
            sync: SyncProducer::new(0, 0, 0),
            faulted_since: [None; JOINTS],
            reset_pulse: [false; JOINTS],
            hold: None,
            health: ArmHealth::default(),
            window_start: 0,
            window_errors: 0,
            last_lost: 0,
            cfg,
        }
    }

    /// The drive of joint `k` (statuses for reports and tests).
    pub fn drive(&self, k: usize) -> Option<&Cia402Drive> {
        self.drives.get(k)
    }

    /// The bus (a test's fault injection).
    pub fn bus_mut(&mut self) -> &mut B {
        &mut self.bus
    }

    fn on_frame(&mut self, now: Nanos, f: &CanFrame) {
        for d in &mut self.drives {
            if d.on_frame(now, f) {
                break;
            }
        }
    }

    fn count_bus_error(&mut self, now: Nanos) {
        if now.saturating_sub(self.window_start) > self.cfg.bus_error_window_ns {
            self.window_start = now;
            self.window_errors = 0;
        }
        self.window_errors += 1;
        self.health.bus_errors += 1;
    }

    fn update_health(&mut self, now: Nanos) {
        let mut h = self.health;
        h.enabled = 0;
        h.faulted = 0;
        h.heartbeat_lost = 0;
        let (mut faults, mut bring_ups) = (0, 0);
        for (k, d) in self.drives.iter().enumerate() {
            let s = d.status();
            if s.phase == DrivePhase::Enabled {
                h.enabled |= 1 << k;
            }
            if s.phase == DrivePhase::Faulted {
                h.faulted |= 1 << k;
            }
            // A frozen joint stops its TPDOs (the 50 ms PDO timeout) before its heartbeat (the
            // 100 ms heartbeat timeout): either silence is a lost joint.
            if matches!(
                s.fault,
                Some(DriveFault::HeartbeatLost | DriveFault::PdoTimeout)
            ) {
                h.heartbeat_lost |= 1 << k;
            }
            faults += s.counters.faults;
            bring_ups += s.counters.bring_ups;
        }
        h.heartbeat_losses += (h.heartbeat_lost & !self.last_lost).count_ones();
        self.last_lost = h.heartbeat_lost;
        h.faults = faults;
        h.bring_ups = bring_ups;
        h.all_enabled = h.enabled == (1 << JOINTS) - 1;
        if now.saturating_sub(self.window_start) > self.cfg.bus_error_window_ns {
            self.window_start = now;
            self.window_errors = 0;
        }
        h.recent_bus_errors = self.window_errors;
        self.health = h;
    }

    fn actual(&self) -> [f64; JOINTS] {
        core::array::from_fn(|k| {
            let d = &self.drives[k];
            d.config().scaling.to_rad(d.status().actual.position_counts)
        })
    }

    /// Faulted joints get a rising fault reset every `recover_after_ns`.
    fn recovery(&mut self, now: Nanos, k: usize) -> bool {
        if self.reset_pulse[k] {
            self.reset_pulse[k] = false;
            return false;
        }
        if self.drives[k].status().phase != DrivePhase::Faulted {
            self.faulted_since[k] = None;
            return false;
        }
        let since = *self.faulted_since[k].get_or_insert(now);
        if now.saturating_sub(since) >= self.cfg.recover_after_ns {
            self.faulted_since[k] = Some(now);
            self.reset_pulse[k] = true;
            self.health.recoveries += 1;
            return true;
        }
        false
    }
}

impl<B: CanBus> Device for CanArm<B> {
    type Error = ErrorKind;

    /// Holds every joint where it is: one write with the actual positions as targets (a
    /// joint not yet enabled is sent its actual position by the drive driver anyway).
    fn safe_state(&mut self, now: Nanos) -> Result<(), ErrorKind> {
        self.hold = Some(self.actual());
        let r = self.command(&JointCommand::default(), now);
        self.hold = None;
        r.or(Ok(()))
    }
}

impl<B: CanBus> Arm for CanArm<B> {
    fn read_joints(&mut self, now: Nanos) -> Reading<JointState> {
        for _ in 0..MAX_FRAMES_PER_READ {
            match self.bus.receive() {
                Ok(f) => self.on_frame(now, &CanFrame::from_frame(&f)),
                Err(nb::Error::WouldBlock) => break,
                Err(nb::Error::Other(e)) => {
                    let fault = e.fault();
                    self.count_bus_error(now);
                    for d in &mut self.drives {
                        d.on_bus_fault(fault);
                    }
                }
            }
        }
        self.update_health(now);
        let mut st = JointState {
            count: JOINTS as u8,
            ..JointState::default()
        };
        let mut stamp = Nanos::MAX;
        for (k, d) in self.drives.iter().enumerate() {
            let s = d.status();
            let sc = d.config().scaling;
            st.position[k] = sc.to_rad(s.actual.position_counts);
            st.velocity[k] = sc.to_rad(s.actual.velocity_counts);
            st.effort[k] = sc.to_torque_nm(s.actual.torque_permille);
            stamp = stamp.min(s.stamp_ns);
        }
        let stamp = if stamp == Nanos::MAX { 0 } else { stamp };
        if self.health.all_enabled {
            Reading::fresh(st, stamp)
        } else if self.health.faulted != 0 {
            Reading::failed(st, ErrorKind::DeviceFault, stamp)
        } else {
            Reading::failed(st, ErrorKind::Busy, stamp)
        }
    }

    fn command(&mut self, cmd: &JointCommand, now: Nanos) -> Result<(), ErrorKind> {
        let mut targets = [0.0; JOINTS];
        let rejected = self.hold.is_none()
            && (cmd.mode != JointCommandMode::Position
                || cmd.values.iter().take(JOINTS).any(|v| !v.is_finite()));
        let hold = self.hold.or_else(|| rejected.then(|| self.actual()));
        for (k, t) in targets.iter_mut().enumerate() {
            *t = hold.map_or(cmd.values[k.min(MAX_JOINTS - 1)], |h| h[k]);
        }
        for (k, &target) in targets.iter().enumerate() {
            let fault_reset = self.recovery(now, k);
            let dc = DriveCommand {
                enable: true,
                quick_stop: false,
                fault_reset,
                target,
            };
            self.drives[k].update(now, &dc, &mut self.tx);
        }
        self.tx.push(self.sync.frame());
        let r = self.tx.flush(&mut self.bus);
        if r.is_err() {
            // A bus-off: the drives learn it from the read; frames for a dead bus are dropped.
            self.tx.clear();
        }
        if rejected {
            Err(ErrorKind::NotSupported)
        } else {
            Ok(())
        }
    }

    fn health(&self) -> ArmHealth {
        self.health
    }
}
