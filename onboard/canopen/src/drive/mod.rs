//! The client side of a CiA 402 drive for a control loop: bring-up, cyclic CSV/CSP, faults.
//!
//! Sans-I/O, like the rest of the crate: the loop's read step hands every received frame to
//! [`Cia402Drive::on_frame`] (and bus faults to [`Cia402Drive::on_bus_fault`]); the update step
//! calls [`Cia402Drive::update`] once with this cycle's [`DriveCommand`], which queues at most
//! two frames (an SDO or NMT request and the RPDO) and returns the [`DriveStatus`]; the write
//! step flushes the queue and then sends SYNC, on which the drive applies the target and
//! answers with its TPDOs for the next cycle. Every call does a bounded amount of work and
//! nothing allocates.
//!
//! Bring-up: NMT reset communication -> boot-up -> SDO configuration ([`config`]) -> NMT start
//! -> operational heartbeat -> controlword shutdown / switch on / enable operation. Faults:
//! EMCY or a faulted statusword, heartbeat loss, bus-off, an unexpected boot-up, missing TPDOs,
//! a failed SDO. A rising `fault_reset` recovers: the controlword fault reset for the drive's
//! own faults, a new bring-up for the link's.

pub mod config;
pub mod status;

use hal::Nanos;
use hal::can::{CanFault, CanFrame};

pub use config::{CyclicMode, DriveConfig, DriveMappings, DriveScaling};
pub use status::{Actuals, DriveCommand, DriveCounters, DriveFault, DrivePhase, DriveStatus};

use crate::cia402::{self, Command, State};
use crate::cob::{self, Function};
use crate::emcy::{self, Emcy};
use crate::heartbeat::{HeartbeatConsumer, Liveness};
use crate::io::TxQueue;
use crate::nmt::{NmtCommand, NmtState};
use crate::pdo::Field;
use crate::sdo::{SdoClient, SdoError, SdoStep};
use config::{ConfigStep, MAX_CONFIG_STEPS};

/// How long a fault reset may take before the driver gives up on it (the drive keeps its fault
/// while the cause persists). Our choice: 20 SYNC periods of a 100 Hz loop.
const FAULT_RESET_TIMEOUT_NS: Nanos = 200_000_000;

#[derive(Debug, Clone, Copy, Default)]
struct Fields {
    controlword: Option<Field>,
    target: Option<Field>,
    statusword: Option<Field>,
    position: Option<Field>,
    velocity: Option<Field>,
    torque: Option<Field>,
}

/// A CiA 402 drive as a control loop sees it.
#[derive(Debug, Clone)]
pub struct Cia402Drive {
    cfg: DriveConfig,
    steps: heapless::Vec<ConfigStep, MAX_CONFIG_STEPS>,
    step: usize,
    retries: u8,
    sdo: SdoClient,
    sdo_event: Option<SdoStep>,
    heartbeat: HeartbeatConsumer,
    boot_seen: bool,
    phase_since: Nanos,
    fields: Fields,
    rpdo_cob: u16,
    last_reset_cmd: bool,
    resetting_since: Option<Nanos>,
    status: DriveStatus,
}

impl Cia402Drive {
    /// A driver for the drive of `cfg` (set-up: derives the mappings and the SDO steps).
    pub fn new(cfg: DriveConfig) -> Self {
        let maps = DriveMappings::new(cfg.mode);
        let target = cfg.mode.target_object();
        let fields = Fields {
            controlword: maps.rpdo1.field(cia402::obj::CONTROLWORD, 0),
            target: maps.rpdo1.field(target, 0),
            statusword: maps.tpdo1.field(cia402::obj::STATUSWORD, 0),
            position: maps.tpdo1.field(cia402::obj::POSITION_ACTUAL, 0),
            velocity: maps.tpdo2.field(cia402::obj::VELOCITY_ACTUAL, 0),
            torque: maps.tpdo2.field(cia402::obj::TORQUE_ACTUAL, 0),
        };
        Self {
            steps: config::bring_up_steps(&cfg, &maps),
            step: 0,
            retries: 0,
            sdo: SdoClient::new(cfg.sdo_timeout_ns),
            sdo_event: None,
            heartbeat: HeartbeatConsumer::new(cfg.heartbeat_timeout_ns),
            boot_seen: false,
            phase_since: 0,
            fields,
            rpdo_cob: cob::of(cob::RPDO[0], cfg.node),
            last_reset_cmd: false,
            resetting_since: None,
            status: DriveStatus::default(),
            cfg,
        }
    }

    /// The configuration.
    pub const fn config(&self) -> &DriveConfig {
        &self.cfg
    }

    /// The latest status (as the last [`Cia402Drive::update`] returned it).
    pub const fn status(&self) -> &DriveStatus {
        &self.status
    }

    /// Handles a received frame; true when it was this drive's.
    pub fn on_frame(&mut self, now: Nanos, f: &CanFrame) -> bool {
        let Some(id) = f.standard_id() else {
            return false;
        };
        let me = self.cfg.node;
        match cob::classify(id) {
            Function::Heartbeat(n) if n == me => {
                if self.heartbeat.on_heartbeat(now, f.data()) == Some(NmtState::BootUp) {
                    if self.status.phase == DrivePhase::Booting {
                        self.boot_seen = true;
                    } else if !matches!(
                        self.status.phase,
                        DrivePhase::Offline | DrivePhase::Faulted
                    ) {
                        self.declare(DriveFault::NodeReset);
                    }
                }
            }
            Function::Emcy(n) if n == me => {
                if let Some(e) = Emcy::decode(f.data()) {
                    self.on_emcy(e);
                }
            }
            Function::SdoTx(n) if n == me => {
                self.sdo_event = Some(self.sdo.on_response(now, f.data()))
            }
            Function::Tpdo(0, n) if n == me => {
                let d = f.data8();
                let a = &mut self.status.actual;
                if let Some(fl) = self.fields.statusword {
                    a.statusword = fl.get(d) as u16;
                }
                if let Some(fl) = self.fields.position {
                    a.position_counts = fl.get_signed(d);
                }
                self.status.state = State::from_statusword(a.statusword);
                self.status.stamp_ns = now;
                self.status.fresh = true;
                self.status.counters.tpdos += 1;
            }
            Function::Tpdo(1, n) if n == me => {
                let d = f.data8();
                if let Some(fl) = self.fields.velocity {
                    self.status.actual.velocity_counts = fl.get_signed(d);
                }
                if let Some(fl) = self.fields.torque {
                    self.status.actual.torque_permille = fl.get_signed(d) as i16;
                }
                self.status.counters.tpdos += 1;
            }
            _ => return false,
        }
        true
    }

    fn on_emcy(&mut self, e: Emcy) {
        self.status.last_emcy = Some(e);
        self.status.counters.emcys += 1;
        // Device errors (current, voltage, temperature, hardware, software, following error)
        // fault the drive; communication warnings (0x81xx) and resets do not.
        let class = e.code >> 12;
        if (2..=7).contains(&class) || e.code == emcy::code::FOLLOWING_ERROR {
            self.declare(DriveFault::Emcy(e.code));
        }
    }

    /// Handles a fault the bus reported: a bus-off faults the drive; other errors are counted.
    pub fn on_bus_fault(&mut self, fault: CanFault) {
        if fault.is_bus_off() {
            self.declare(DriveFault::BusOff);
        } else {
            self.status.counters.bus_errors += 1;
        }
    }

    fn declare(&mut self, fault: DriveFault) {
        if self.status.fault.is_none() {
            self.status.fault = Some(fault);
            self.status.counters.faults += 1;
        }
        self.status.phase = DrivePhase::Faulted;
        self.resetting_since = None;
    }

    fn enter(&mut self, phase: DrivePhase, now: Nanos) {
        self.status.phase = phase;
        self.phase_since = now;
    }

    fn begin_bring_up(&mut self, now: Nanos, tx: &mut TxQueue) {
        self.sdo.cancel();
        self.sdo_event = None;
        self.heartbeat.reset();
        self.boot_seen = false;
        self.step = 0;
        self.retries = 0;
        self.status.fault = None;
        self.status.state = None;
        self.status.counters.bring_ups += 1;
        tx.push(NmtCommand::ResetCommunication.frame(Some(self.cfg.node)));
        self.enter(DrivePhase::Booting, now);
    }

    /// One cycle: timers and the phase machine; queues at most two frames on `tx`.
    pub fn update(&mut self, now: Nanos, cmd: &DriveCommand, tx: &mut TxQueue) -> DriveStatus {
        let reset_edge = cmd.fault_reset && !self.last_reset_cmd;
        self.last_reset_cmd = cmd.fault_reset;
        self.check_liveness(now);
        match self.status.phase {
            DrivePhase::Offline => self.begin_bring_up(now, tx),
            DrivePhase::Booting => {
                if self.boot_seen {
                    self.enter(DrivePhase::Configuring(0), now);
                    self.configure(now, tx);
                } else if now.saturating_sub(self.phase_since) > self.cfg.boot_timeout_ns {
                    self.declare(DriveFault::BootTimeout);
                }
            }
            DrivePhase::Configuring(_) => self.configure(now, tx),
            DrivePhase::Starting => {
                if self.heartbeat.check(now) == Liveness::Alive(NmtState::Operational) {
                    self.enter(DrivePhase::Enabling, now);
                    self.cyclic(now, cmd, tx);
                } else if now.saturating_sub(self.phase_since) > self.cfg.boot_timeout_ns {
                    self.declare(DriveFault::BootTimeout);
                }
            }
            DrivePhase::Enabling
            | DrivePhase::Enabled
            | DrivePhase::Disabled
            | DrivePhase::QuickStop => self.cyclic(now, cmd, tx),
            DrivePhase::Faulted => self.faulted(now, reset_edge, cmd, tx),
        }
        let s = &mut self.status;
        s.position_rad = self.cfg.scaling.to_rad(s.actual.position_counts);
        s.velocity_radps = self.cfg.scaling.to_rad(s.actual.velocity_counts);
        s.torque_nm = self.cfg.scaling.to_torque_nm(s.actual.torque_permille);
        let out = *s;
        s.fresh = false;
        out
    }

    fn check_liveness(&mut self, now: Nanos) {
        let watching = matches!(
            self.status.phase,
            DrivePhase::Configuring(_)
                | DrivePhase::Starting
                | DrivePhase::Enabling
                | DrivePhase::Enabled
                | DrivePhase::Disabled
                | DrivePhase::QuickStop
        );
        if !watching {
            return;
        }
        if self.heartbeat.check(now) == Liveness::Lost {
            self.declare(DriveFault::HeartbeatLost);
        } else if matches!(
            self.status.phase,
            DrivePhase::Enabled | DrivePhase::QuickStop
        ) && now.saturating_sub(self.status.stamp_ns) > self.cfg.pdo_timeout_ns
        {
            self.declare(DriveFault::PdoTimeout);
        } else if matches!(
            self.status.state,
            Some(State::Fault | State::FaultReactionActive)
        ) && !matches!(
            self.status.phase,
            DrivePhase::Configuring(_) | DrivePhase::Starting
        ) {
            let code = self
                .status
                .last_emcy
                .filter(|e| !e.is_reset())
                .map(|e| e.code);
            self.declare(code.map_or(DriveFault::Drive, DriveFault::Emcy));
        }
    }

    fn configure(&mut self, now: Nanos, tx: &mut TxQueue) {
        let sdo_cob = cob::of(cob::SDO_RX, self.cfg.node);
        let event = self.sdo_event.take().unwrap_or_else(|| self.sdo.poll(now));
        match event {
            SdoStep::Wait => {}
            SdoStep::Send(bytes) => {
                tx.send(sdo_cob, &bytes);
                return;
            }
            SdoStep::Done => {
                if let Some(ConfigStep::Read(..)) = self.steps.get(self.step) {
                    let v = self.sdo.value();
                    let mut b = [0u8; 4];
                    b[..v.len().min(4)].copy_from_slice(&v[..v.len().min(4)]);
                    let device_type = u32::from_le_bytes(b);
                    if device_type & 0xFFFF != cia402::DEVICE_PROFILE {
                        self.declare(DriveFault::WrongDevice(device_type));
                        return;
                    }
                }
                self.step += 1;
                self.retries = 0;
            }
            SdoStep::Failed(err, abort) => {
                if let Some(a) = abort {
                    tx.send(sdo_cob, &a);
                }
                let (index, sub) = self
                    .steps
                    .get(self.step)
                    .map_or((0, 0), ConfigStep::address);
                match err {
                    SdoError::Timeout { .. } if self.retries < self.cfg.sdo_retries => {
                        self.retries += 1;
                        self.status.counters.sdo_retries += 1;
                    }
                    SdoError::Abort { code, .. } => {
                        return self.declare(DriveFault::Sdo {
                            index,
                            sub,
                            code: Some(code),
                        });
                    }
                    _ => {
                        return self.declare(DriveFault::Sdo {
                            index,
                            sub,
                            code: None,
                        });
                    }
                }
            }
        }
        if self.sdo.busy() {
            return;
        }
        let Some(step) = self.steps.get(self.step).copied() else {
            tx.push(NmtCommand::Start.frame(Some(self.cfg.node)));
            self.enter(DrivePhase::Starting, now);
            return;
        };
        self.status.phase = DrivePhase::Configuring(self.step as u8);
        let req = match step {
            ConfigStep::Read(index, sub) => self.sdo.upload(now, index, sub),
            ConfigStep::Write {
                index,
                sub,
                data,
                len,
            } => self
                .sdo
                .download(now, index, sub, &data[..usize::from(len)]),
        };
        if let Ok(bytes) = req {
            tx.send(sdo_cob, &bytes);
        }
    }

    fn cyclic(&mut self, now: Nanos, cmd: &DriveCommand, tx: &mut TxQueue) {
        let state = self.status.state;
        let command = if cmd.quick_stop {
            self.status.phase = DrivePhase::QuickStop;
            Command::QuickStop
        } else if !cmd.enable {
            self.status.phase = DrivePhase::Disabled;
            Command::Shutdown
        } else {
            let next = state.map_or(Command::DisableVoltage, cia402::next_enable_command);
            if state == Some(State::OperationEnabled) {
                if self.status.phase != DrivePhase::Enabled {
                    // Count the PDO timeout from the moment the drive follows.
                    self.status.stamp_ns = self.status.stamp_ns.max(now);
                }
                self.status.phase = DrivePhase::Enabled;
            } else {
                self.status.phase = DrivePhase::Enabling;
            }
            next
        };
        let target = self.target_counts(cmd);
        self.send_rpdo(command.controlword(), target, tx);
    }

    /// The target sent this cycle: the command's while enabled; otherwise zero velocity or the
    /// actual position, so that enabling never jumps.
    fn target_counts(&self, cmd: &DriveCommand) -> i32 {
        let enabled = self.status.phase == DrivePhase::Enabled;
        match self.cfg.mode {
            CyclicMode::Velocity if enabled => self.cfg.scaling.to_counts(cmd.target),
            CyclicMode::Velocity => 0,
            CyclicMode::Position if enabled => self.cfg.scaling.to_counts(cmd.target),
            CyclicMode::Position => self.status.actual.position_counts,
        }
    }

    fn send_rpdo(&mut self, controlword: u16, target: i32, tx: &mut TxQueue) {
        let mut data = [0u8; 8];
        if let (Some(c), Some(t)) = (self.fields.controlword, self.fields.target) {
            c.put(&mut data, u32::from(controlword));
            t.put(&mut data, target as u32);
            tx.send(self.rpdo_cob, &data[..usize::from(t.offset + t.len)]);
        }
    }

    fn faulted(&mut self, now: Nanos, reset_edge: bool, cmd: &DriveCommand, tx: &mut TxQueue) {
        let Some(fault) = self.status.fault else {
            return self.begin_bring_up(now, tx);
        };
        if fault.needs_bring_up() {
            if reset_edge {
                self.begin_bring_up(now, tx);
            }
            return;
        }
        // The drive's own fault: it stays operational on NMT, so the RPDO still reaches it.
        if reset_edge && self.resetting_since.is_none() {
            self.resetting_since = Some(now);
        }
        match self.resetting_since {
            Some(_) if self.status.state == Some(State::SwitchOnDisabled) => {
                self.resetting_since = None;
                self.status.fault = None;
                self.enter(DrivePhase::Enabling, now);
                self.cyclic(now, cmd, tx);
            }
            Some(t0) if now.saturating_sub(t0) > FAULT_RESET_TIMEOUT_NS => {
                self.resetting_since = None
            }
            Some(_) => self.send_rpdo(
                Command::FaultReset.controlword(),
                self.target_counts(cmd),
                tx,
            ),
            None => self.send_rpdo(
                Command::DisableVoltage.controlword(),
                self.target_counts(cmd),
                tx,
            ),
        }
    }
}
