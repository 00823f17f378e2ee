//! A simulated CiA 402 drive on the simulated bus: the `canopen` crate's node (dictionary, NMT,
//! SDO server, PDOs, heartbeat, EMCY) and CiA 402 state machine, written once for both sides,
//! in front of a motor and gear model ([`super::motor`]) with an incremental encoder.
//!
//! CSV (mode 9): the target velocity becomes the velocity loop's set point at each SYNC. CSP
//! (mode 8): a position loop (proportional plus the target's own velocity as feed-forward) sets
//! it. A quick stop or a fault ramps the set point to zero at the quick stop deceleration. The
//! current limit saturates the torque; staying at it longer than the trip time faults the
//! drive with EMCY 0x2310 (over-current). Injectable: an external load, a fault of any code, a
//! frozen firmware (silent: heartbeat loss), a power cycle.

use canopen::cia402::{
    self, Cia402Device, Mode, State, device::QUICK_STOP_RAMP_THEN_DISABLE, obj, sw,
};
use canopen::emcy::{self, Emcy};
use canopen::nmt::NmtAction;
use canopen::node::{NodeCore, NodeEvent};
use canopen::od::{Access, Entry, OdError};
use canopen::{NodeId, TxQueue};
use hal::Nanos;
use hal::can::{CanFault, CanFrame};

use super::motor::{Motor, MotorParams, STEP_NS};
use super::network::SimCanDevice;

/// Dictionary entries of the simulated drive: the communication objects and 16 of CiA 402.
const OD_ENTRIES: usize = 128;

/// While the power stage is on, the drive checks its current limit at least this often (our
/// choice: 1 ms, the fastest SYNC period we run).
const WATCH_NS: Nanos = 1_000_000;

/// Set-up of a simulated drive.
#[derive(Debug, Clone, PartialEq)]
pub struct SimDriveConfig {
    /// Node id, 1..=127.
    pub node: u8,
    /// Device name (0x1008).
    pub name: String,
    /// Encoder increments per motor revolution (our default: a 4096-line encoder, ×4).
    pub counts_per_motor_rev: f64,
    /// Motor and gear.
    pub motor: MotorParams,
    /// From power-on to the boot-up message (our choice: 50 ms).
    pub boot_ns: Nanos,
    /// Quick stop deceleration at the motor, rad/s² (0x6085 in increments/s²).
    pub quick_stop_decel_radps2: f64,
    /// CSP position loop gain, 1/s (our choice: 50/s, ten times below the velocity loop's
    /// bandwidth of 1/5 ms, so the cascade stays well damped).
    pub position_gain_per_s: f64,
    /// Operation enabled without a SYNC for this long: the master is lost, the drive faults
    /// with EMCY 0x8130 and ramps down (our choice: 100 ms, ten periods of a 100 Hz SYNC;
    /// 0 disables the watchdog).
    pub sync_watchdog_ns: Nanos,
    /// Output shaft angle at power-on, rad (an arm joint's absolute encoder at its home).
    pub start_rad: f64,
}

impl SimDriveConfig {
    /// A drive at `node` with our default motor.
    pub fn new(node: u8, name: &str) -> Self {
        Self {
            node,
            name: name.to_string(),
            counts_per_motor_rev: 16_384.0,
            motor: MotorParams::default(),
            boot_ns: 50_000_000,
            quick_stop_decel_radps2: 5_000.0,
            position_gain_per_s: 50.0,
            sync_watchdog_ns: 100_000_000,
            start_rad: 0.0,
        }
    }
}

/// Why a simulated drive could not be built.
#[derive(Debug, Clone, PartialEq)]
pub enum SimDriveError {
    /// The node id is not 1..=127.
    NodeId(u8),
    /// The dictionary did not take an entry.
    Od(OdError),
}

/// The simulated drive.
pub struct SimDrive {
    cfg: SimDriveConfig,
    node: NodeCore<OD_ENTRIES>,
    machine: Cia402Device,
    motor: Motor,
    physics_ns: Nanos,
    boot_at: Option<Nanos>,
    load_nm: f64,
    frozen: bool,
    set_point: f64,
    target_pos_rad: f64,
    ff_radps: f64,
    last_sync_ns: Option<Nanos>,
}

impl SimDrive {
    /// A drive that boots `cfg.boot_ns` after time 0.
    pub fn new(cfg: SimDriveConfig) -> Result<Self, SimDriveError> {
        let id = NodeId::new(cfg.node).ok_or(SimDriveError::NodeId(cfg.node))?;
        let profile = cia402::DEVICE_PROFILE | 0x0002_0000; // servo drive (CiA 402 0x1000 bits 16-23)
        let mut node = NodeCore::new(id, profile, &cfg.name, 0).map_err(SimDriveError::Od)?;
        let rated_mnm = (cfg.motor.rated_torque_nm * 1000.0) as u32;
        let qs = (cfg.quick_stop_decel_radps2 * cfg.counts_per_motor_rev / core::f64::consts::TAU)
            as u32;
        let entries = [
            Entry::u16(obj::ERROR_CODE, 0, Access::Ro, 0).mappable(),
            Entry::u16(obj::CONTROLWORD, 0, Access::Rw, 0).mappable(),
            Entry::u16(obj::STATUSWORD, 0, Access::Ro, 0).mappable(),
            Entry::i16(
                obj::QUICK_STOP_OPTION,
                0,
                Access::Rw,
                QUICK_STOP_RAMP_THEN_DISABLE,
            ),
            Entry::i8(obj::MODES_OF_OPERATION, 0, Access::Rw, 0).mappable(),
            Entry::i8(obj::MODES_DISPLAY, 0, Access::Ro, 0).mappable(),
            Entry::i32(obj::POSITION_ACTUAL, 0, Access::Ro, 0).mappable(),
            Entry::i32(obj::VELOCITY_ACTUAL, 0, Access::Ro, 0).mappable(),
            Entry::i16(obj::TARGET_TORQUE, 0, Access::Rw, 0).mappable(),
            Entry::u16(obj::MAX_CURRENT, 0, Access::Rw, 3000),
            Entry::u32(obj::MOTOR_RATED_TORQUE, 0, Access::Ro, rated_mnm),
            Entry::i16(obj::TORQUE_ACTUAL, 0, Access::Ro, 0).mappable(),
            Entry::i32(obj::TARGET_POSITION, 0, Access::Rw, 0).mappable(),
            Entry::u32(obj::QUICK_STOP_DECELERATION, 0, Access::Rw, qs),
            Entry::u32(obj::SUPPORTED_MODES, 0, Access::Const, (1 << 7) | (1 << 8)),
            Entry::i32(obj::TARGET_VELOCITY, 0, Access::Rw, 0).mappable(),
        ];
        for e in entries {
            node.insert(e).map_err(SimDriveError::Od)?;
        }
        node.finish_setup();
        node.power_on_reset();
        let theta_rad = cfg.start_rad * cfg.motor.gear_ratio;
        Ok(Self {
            boot_at: Some(cfg.boot_ns),
            cfg,
            node,
            machine: Cia402Device::new(QUICK_STOP_RAMP_THEN_DISABLE),
            motor: Motor {
                theta_rad,
                ..Motor::default()
            },
            physics_ns: 0,
            load_nm: 0.0,
            frozen: false,
            set_point: 0.0,
            target_pos_rad: 0.0,
            ff_radps: 0.0,
            last_sync_ns: None,
        })
    }

    /// The CiA 402 state (ground truth for tests).
    pub fn state(&self) -> State {
        self.machine.state()
    }

    /// The motor (ground truth: angle, velocity, torque at the motor shaft).
    pub fn motor(&self) -> &Motor {
        &self.motor
    }

    /// The output shaft angle after the gear, rad.
    pub fn output_rad(&self) -> f64 {
        self.motor.theta_rad / self.cfg.motor.gear_ratio
    }

    /// An external load at the motor shaft, N·m (a blocked track: above the torque limit).
    pub fn set_load_nm(&mut self, load: f64) {
        self.load_nm = load;
    }

    /// Freezes the firmware (nothing sent or received; the power stage coasts) or thaws it.
    pub fn set_frozen(&mut self, frozen: bool) {
        self.frozen = frozen;
    }

    /// A fault of the drive's own with EMCY `code`, reported at the next step.
    pub fn inject_fault(&mut self, code: u16, tx: &mut TxQueue) {
        self.trip(code, tx);
    }

    /// A power cycle at `now`: everything resets and the drive boots again.
    pub fn power_cycle(&mut self, now: Nanos) {
        self.node.power_on_reset();
        self.machine = Cia402Device::new(QUICK_STOP_RAMP_THEN_DISABLE);
        self.boot_at = Some(now + self.cfg.boot_ns);
        self.frozen = false;
        self.last_sync_ns = None;
    }

    fn counts_per_rad(&self) -> f64 {
        self.cfg.counts_per_motor_rev / core::f64::consts::TAU
    }

    fn trip(&mut self, code: u16, tx: &mut TxQueue) {
        if self.machine.fault().is_some() {
            self.node.od.set_u32(obj::ERROR_CODE, 0, u32::from(code));
            let register = if code >> 12 == 2 {
                emcy::register::CURRENT
            } else {
                0
            };
            self.node
                .send_emcy(Emcy::new(code, emcy::register::GENERIC | register), tx);
            self.set_point = self.motor.omega_radps;
        }
    }

    fn apply_controlword(&mut self, tx: &mut TxQueue) {
        let word = self.node.od.u32_at(obj::CONTROLWORD, 0) as u16;
        let mode = Mode::from_i8(self.node.od.u32_at(obj::MODES_OF_OPERATION, 0) as i8);
        let cyclic = matches!(mode, Some(Mode::CyclicPosition | Mode::CyclicVelocity));
        let before = self.machine.state();
        // Without a cyclic mode the drive cannot follow anything: it refuses to enable.
        if !cyclic && word & cia402::cw::ENABLE_OPERATION != 0 && before == State::SwitchedOn {
            return;
        }
        let t = self.machine.on_controlword(word);
        if t == Some(15) {
            self.node.od.set_u32(obj::ERROR_CODE, 0, 0);
            self.node.send_emcy(Emcy::new(emcy::code::NO_ERROR, 0), tx);
        }
        if self.machine.state() == State::OperationEnabled && before != State::OperationEnabled {
            // Enabling takes the actual values as the start: no jump.
            self.target_pos_rad = self.motor.theta_rad;
            self.ff_radps = 0.0;
            self.set_point = self.motor.omega_radps;
        }
        if self.machine.state() == State::QuickStopActive && before != State::QuickStopActive {
            self.set_point = self.motor.omega_radps;
        }
    }

    fn on_sync(&mut self, now: Nanos, tx: &mut TxQueue) {
        let od = &self.node.od;
        let cpr = self.counts_per_rad();
        match Mode::from_i8(od.u32_at(obj::MODES_OF_OPERATION, 0) as i8) {
            Some(Mode::CyclicVelocity) => {
                self.set_point = f64::from(od.u32_at(obj::TARGET_VELOCITY, 0) as i32) / cpr;
            }
            Some(Mode::CyclicPosition) => {
                let target = f64::from(od.u32_at(obj::TARGET_POSITION, 0) as i32) / cpr;
                let dt = self.last_sync_ns.map_or(0.0, |t| (now - t) as f64 * 1e-9);
                self.ff_radps = if dt > 0.0 {
                    (target - self.target_pos_rad) / dt
                } else {
                    0.0
                };
                self.target_pos_rad = target;
            }
            _ => {}
        }
        self.last_sync_ns = Some(now);
        self.publish_actuals();
        self.node.send_sync_tpdos(tx);
    }

    fn publish_actuals(&mut self) {
        let cpr = self.counts_per_rad();
        let m = self.motor;
        let od = &mut self.node.od;
        // The encoder counts whole increments.
        od.set_u32(
            obj::POSITION_ACTUAL,
            0,
            (m.theta_rad * cpr).floor() as i32 as u32,
        );
        od.set_u32(
            obj::VELOCITY_ACTUAL,
            0,
            (m.omega_radps * cpr).round() as i32 as u32,
        );
        let permille = (m.torque_nm / self.cfg.motor.rated_torque_nm * 1000.0).round() as i16;
        od.set_u32(obj::TORQUE_ACTUAL, 0, permille as u16 as u32);
        let mode = od.u32_at(obj::MODES_OF_OPERATION, 0);
        od.set_u32(obj::MODES_DISPLAY, 0, mode);
        let state = self.machine.state();
        let mut extra = 0;
        if m.saturated {
            extra |= sw::INTERNAL_LIMIT;
        }
        if state == State::OperationEnabled {
            extra |= sw::FOLLOWING;
        }
        let word = self
            .machine
            .statusword(state != State::NotReadyToSwitchOn, extra);
        od.set_u32(obj::STATUSWORD, 0, u32::from(word));
    }

    /// Integrates the motor to `now` and runs the state machine's automatic transitions.
    fn advance(&mut self, now: Nanos, tx: &mut TxQueue) {
        let p = self.cfg.motor;
        while self.physics_ns + STEP_NS <= now {
            self.physics_ns += STEP_NS;
            let dt = STEP_NS as f64 * 1e-9;
            let state = self.machine.state();
            let cmd = match state {
                State::OperationEnabled => Some(
                    match Mode::from_i8(self.node.od.u32_at(obj::MODES_OF_OPERATION, 0) as i8) {
                        Some(Mode::CyclicPosition) => {
                            self.ff_radps
                                + self.cfg.position_gain_per_s
                                    * (self.target_pos_rad - self.motor.theta_rad)
                        }
                        _ => self.set_point,
                    },
                ),
                State::QuickStopActive | State::FaultReactionActive => {
                    let step = self.cfg.quick_stop_decel_radps2 * dt;
                    self.set_point -= self.set_point.clamp(-step, step);
                    Some(self.set_point)
                }
                _ => None,
            };
            if cmd.is_none() && self.motor.omega_radps == 0.0 {
                self.motor.torque_nm = 0.0;
                self.motor.saturated = false;
                self.motor.saturated_ns = 0;
                self.physics_ns = now - (now - self.physics_ns) % STEP_NS;
                break;
            }
            self.motor.step(&p, cmd, self.load_nm, STEP_NS);
            if self.motor.saturated_ns > p.overcurrent_trip_ns && state.power_on() {
                self.trip(emcy::code::OVER_CURRENT, tx);
            }
            let stopped = self.set_point == 0.0 && self.motor.omega_radps.abs() < 1e-3;
            match self.machine.state() {
                State::QuickStopActive if stopped => {
                    self.machine.quick_stop_done();
                }
                State::FaultReactionActive if stopped || self.motor.saturated => {
                    // A stalled motor cannot ramp: the reaction ends at once (power off).
                    self.machine.fault_reaction_done();
                }
                _ => {}
            }
        }
    }
}

impl SimCanDevice for SimDrive {
    fn on_frame(&mut self, now: Nanos, frame: &CanFrame, tx: &mut TxQueue) {
        if self.frozen || self.boot_at.is_some() {
            return;
        }
        self.advance(now, tx);
        match self.node.on_frame(now, frame, tx) {
            NodeEvent::Sync => self.on_sync(now, tx),
            NodeEvent::Rpdo(_) => self.apply_controlword(tx),
            NodeEvent::SdoWritten => {
                let option = self.node.od.u32_at(obj::QUICK_STOP_OPTION, 0) as i16;
                self.machine.set_quick_stop_option(option);
                self.apply_controlword(tx);
            }
            NodeEvent::Nmt(NmtAction::ResetNode) => {
                self.machine = Cia402Device::new(QUICK_STOP_RAMP_THEN_DISABLE);
                self.machine.initialised();
            }
            NodeEvent::Nmt(NmtAction::ResetCommunication) => {
                // Without communication the drive must not keep driving: disable voltage.
                if self.machine.state() != State::Fault {
                    self.machine.on_controlword(0);
                }
            }
            NodeEvent::Nmt(NmtAction::None) | NodeEvent::None => {}
        }
        self.publish_actuals();
    }

    fn on_fault(&mut self, _now: Nanos, fault: CanFault) {
        if fault.is_bus_off() {
            // A drive whose controller went bus-off has lost its master: fault reaction.
            let _ = self.machine.fault();
        }
    }

    fn step(&mut self, now: Nanos, tx: &mut TxQueue) {
        if let Some(at) = self.boot_at {
            if now < at {
                return;
            }
            self.boot_at = None;
            self.physics_ns = now;
            self.machine.initialised();
            self.node.boot(now, tx);
            self.publish_actuals();
        }
        self.advance(now, tx);
        let wd = self.cfg.sync_watchdog_ns;
        if wd > 0
            && !self.frozen
            && self.machine.state() == State::OperationEnabled
            && self
                .last_sync_ns
                .is_some_and(|t| now.saturating_sub(t) > wd)
        {
            self.trip(emcy::code::HEARTBEAT, tx);
        }
        self.node.poll(now, tx);
        if self.frozen {
            // The timers run on; nothing leaves the frozen firmware.
            tx.clear();
        }
    }

    fn next_wakeup(&self) -> Nanos {
        if let Some(at) = self.boot_at {
            return at;
        }
        let hb = self.node.next_due();
        if self.machine.state().power_on() || self.motor.omega_radps != 0.0 {
            hb.min(self.physics_ns + WATCH_NS)
        } else {
            hb
        }
    }
}
