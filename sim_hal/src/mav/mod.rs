//! A simulated autopilot that speaks MAVLink 2 over UDP on loopback, as PX4's SITL does, so the
//! real driver (`drivers::mav`) is what runs against it.
//!
//! It runs in its own thread in real time: the quadrotor ([`model`]) stepped at 250 Hz, PX4's
//! modes (OFFBOARD, AUTO.LOITER as hold, AUTO.LAND, POSCTL as manual) in HEARTBEAT's custom
//! mode, COMMAND_LONG `DO_SET_MODE`, `COMPONENT_ARM_DISARM` and `NAV_LAND` answered with
//! COMMAND_ACK, and PX4's own rules: offboard is refused unless setpoints arrived within the
//! last 0.5 s and falls back to hold when they stop for 0.5 s (COM_OF_LOSS_T); disarming is
//! refused in the air; after a landing it disarms itself. It sends HEARTBEAT at 1 Hz,
//! LOCAL_POSITION_NED and ATTITUDE at 50 Hz, EXTENDED_SYS_STATE at 5 Hz and its external-force
//! estimate as DEBUG_VECT `FEXT` (N, NED) at 50 Hz, to whoever last sent it a datagram.
//!
//! Tests reach in through [`SimAutopilot::control`] (go silent, drop ACKs, a pilot's mode
//! switch) and read ground truth through [`SimAutopilot::report`]. Signing, when configured, is
//! the `mavlink` crate's own `SigningData`, a second implementation beside the driver's.

pub mod gripper;
pub mod model;
pub mod world;

use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use hal::Nanos;

use hal::mav::MavMode;
use mavlink::dialects::common::{
    ATTITUDE_DATA, COMMAND_ACK_DATA, DEBUG_VECT_DATA, EXTENDED_SYS_STATE_DATA, HEARTBEAT_DATA,
    LOCAL_POSITION_NED_DATA, MavAutopilot, MavCmd, MavLandedState, MavMessage, MavModeFlag,
    MavResult, MavState, MavType, MavVtolState,
};
use mavlink::{MAVLinkV2MessageRaw, MavHeader, MavlinkVersion, Message};

pub use model::{Quad, QuadParams, Target, WindParams};

/// The simulated autopilot's settings.
#[derive(Debug, Clone)]
pub struct SimAutopilotConfig {
    /// The airframe and its controller.
    pub quad: QuadParams,
    /// Wind and gusts.
    pub wind: WindParams,
    /// Start position on the ground, m ENU.
    pub start_m: [f64; 3],
    /// Our system and component ids. Default 1, 1.
    pub system_id: u8,
    /// Component id.
    pub component_id: u8,
    /// Sign what we send and require signed frames, with this key.
    pub signing_key: Option<[u8; 32]>,
    /// Physics rate, Hz. Default 250.
    pub physics_hz: f64,
}

impl Default for SimAutopilotConfig {
    fn default() -> Self {
        Self {
            quad: QuadParams::default(),
            wind: WindParams::default(),
            start_m: [0.0; 3],
            system_id: 1,
            component_id: 1,
            signing_key: None,
            physics_hz: 250.0,
        }
    }
}

/// What a test can change while it flies.
#[derive(Debug, Clone, Default)]
pub struct Controls {
    /// Send nothing (the link towards the companion is down); commands are still obeyed.
    pub silent: bool,
    /// ACKs still to drop (the command is carried out; its answer is lost).
    pub drop_acks: u32,
    /// A mode switch by the pilot's radio, applied at the next step.
    pub pilot_mode: Option<MavMode>,
    /// A load's force on the vehicle besides the gripper's object, N ENU.
    pub load_n: [f64; 3],
    /// Grip this object at this offset from its centre (m) at the next step: the EPM switched
    /// on in contact. `release` drops it.
    pub grip: Option<(gripper::GripObject, f64)>,
    /// Release the held object at the next step.
    pub release: bool,
    /// The held object still rests on what it lay on (the gripper has not lifted it yet): its
    /// weight does not hang from the vehicle.
    pub supported: bool,
}

/// A command as it arrived.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandSeen {
    /// Seconds since start.
    pub t_s: f64,
    /// The command.
    pub command: MavCmd,
    /// Its confirmation field (0 first, then the resend count).
    pub confirmation: u8,
    /// The answer (sent or dropped).
    pub result: MavResult,
    /// Whether the ACK was dropped.
    pub ack_dropped: bool,
}

/// What the autopilot saw and did, and the truth of the vehicle.
#[derive(Debug, Clone, Default)]
pub struct Report {
    /// Seconds since start.
    pub t_s: f64,
    /// Position, m ENU.
    pub position_m: [f64; 3],
    /// Velocity, m/s ENU.
    pub velocity_mps: [f64; 3],
    /// Mode.
    pub mode: MavMode,
    /// Armed.
    pub armed: bool,
    /// Mode changes: (seconds since start, new mode).
    pub modes: Vec<(f64, MavMode)>,
    /// Arrival times of SET_POSITION_TARGET_LOCAL_NED, s.
    pub setpoint_times_s: Vec<f64>,
    /// The last setpoint, m ENU.
    pub last_setpoint_m: Option<[f64; 3]>,
    /// Commands received.
    pub commands: Vec<CommandSeen>,
    /// HEARTBEATs from the companion.
    pub companion_heartbeats: u32,
    /// Datagrams that held no good frame (CRC, signature, unknown).
    pub bad_datagrams: u32,
    /// The true external force, N ENU.
    pub external_force_n: [f64; 3],
    /// The autopilot's estimate, N ENU.
    pub force_estimate_n: [f64; 3],
    /// The wind, m/s ENU.
    pub wind_mps: [f64; 3],
    /// The gripper holds an object.
    pub holding: bool,
    /// Objects lost in flight, and why.
    pub losses: Vec<(f64, gripper::Loss)>,
}

impl Report {
    /// The mean setpoint rate over the arrivals after `from_s`, Hz.
    pub fn setpoint_rate_hz(&self, from_s: f64) -> f64 {
        let t: Vec<f64> = self
            .setpoint_times_s
            .iter()
            .copied()
            .filter(|&t| t >= from_s)
            .collect();
        match (t.first(), t.last()) {
            (Some(a), Some(b)) if b > a => (t.len() - 1) as f64 / (b - a),
            _ => 0.0,
        }
    }

    /// When the mode first became `mode` after `from_s`.
    pub fn mode_at(&self, mode: MavMode, from_s: f64) -> Option<f64> {
        self.modes
            .iter()
            .find(|(t, m)| *t >= from_s && *m == mode)
            .map(|(t, _)| *t)
    }
}

struct Shared {
    controls: Controls,
    report: Report,
}

/// The autopilot thread and its handles.
pub struct SimAutopilot {
    addr: SocketAddr,
    shared: Arc<Mutex<Shared>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl std::fmt::Debug for SimAutopilot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SimAutopilot")
            .field("addr", &self.addr)
            .finish()
    }
}

impl SimAutopilot {
    /// Binds 127.0.0.1 on a free port and starts flying.
    pub fn spawn(config: SimAutopilotConfig) -> std::io::Result<Self> {
        let socket = UdpSocket::bind("127.0.0.1:0")?;
        socket.set_nonblocking(true)?;
        let addr = socket.local_addr()?;
        let shared = Arc::new(Mutex::new(Shared {
            controls: Controls::default(),
            report: Report::default(),
        }));
        let stop = Arc::new(AtomicBool::new(false));
        let mut ap = Autopilot::new(config, socket);
        let (sh, st) = (shared.clone(), stop.clone());
        let thread = std::thread::Builder::new()
            .name("sim-autopilot".into())
            .spawn(move || ap.run(&sh, &st))?;
        Ok(Self {
            addr,
            shared,
            stop,
            thread: Some(thread),
        })
    }

    /// Where the autopilot listens (`udpout:` this, for the driver).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Changes the controls.
    pub fn control(&self, f: impl FnOnce(&mut Controls)) {
        if let Ok(mut s) = self.shared.lock() {
            f(&mut s.controls);
        }
    }

    /// A copy of the report.
    pub fn report(&self) -> Report {
        self.shared
            .lock()
            .map(|s| s.report.clone())
            .unwrap_or_default()
    }
}

impl Drop for SimAutopilot {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The same autopilot stepped by its caller, for lock-step simulation: [`SteppedAutopilot::
/// advance_to`] runs the physics steps up to a time and answers what arrived on its socket in
/// between, in the caller's thread. The driver still talks to it over UDP on loopback.
pub struct SteppedAutopilot {
    addr: SocketAddr,
    ap: Autopilot,
    shared: Shared,
}

impl std::fmt::Debug for SteppedAutopilot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SteppedAutopilot")
            .field("addr", &self.addr)
            .field("t_s", &self.ap.t_s)
            .finish()
    }
}

impl SteppedAutopilot {
    /// Binds 127.0.0.1 on a free port, on the ground at time 0.
    pub fn bind(config: SimAutopilotConfig) -> std::io::Result<Self> {
        let socket = UdpSocket::bind("127.0.0.1:0")?;
        socket.set_nonblocking(true)?;
        let addr = socket.local_addr()?;
        Ok(Self {
            addr,
            ap: Autopilot::new(config, socket),
            shared: Shared {
                controls: Controls::default(),
                report: Report::default(),
            },
        })
    }

    /// Where the autopilot listens (`udpout:` this, for the driver).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The simulated time, ns.
    pub fn now(&self) -> Nanos {
        (self.ap.t_s * 1e9).round() as Nanos
    }

    /// The physics step, ns.
    pub fn step_ns(&self) -> Nanos {
        (1e9 / self.ap.config.physics_hz).round() as Nanos
    }

    /// Runs one physics step.
    pub fn tick(&mut self) {
        self.ap.tick(&mut self.shared);
    }

    /// Runs the physics steps due up to `t` (ns).
    pub fn advance_to(&mut self, t: Nanos) {
        let dt = 1.0 / self.ap.config.physics_hz;
        let t_s = t as f64 * 1e-9;
        while self.ap.t_s + 0.5 * dt <= t_s {
            self.ap.tick(&mut self.shared);
        }
    }

    /// The controls, to change between steps.
    pub fn controls_mut(&mut self) -> &mut Controls {
        &mut self.shared.controls
    }

    /// What the autopilot saw and did.
    pub fn report(&self) -> &Report {
        &self.shared.report
    }

    /// The vehicle (ground truth: wind, the true external force).
    pub fn quad(&self) -> &Quad {
        &self.ap.quad
    }

    /// The gripper (ground truth: what it holds).
    pub fn gripper(&self) -> &gripper::Gripper {
        &self.ap.gripper
    }
}

/// PX4's custom mode bits for `mode`.
fn px4_custom(mode: MavMode) -> u32 {
    let (main, sub): (u32, u32) = match mode {
        MavMode::Offboard => (6, 0),
        MavMode::Hold => (4, 3),
        MavMode::Land => (4, 6),
        MavMode::Manual | MavMode::Unknown => (3, 0),
    };
    (main << 16) | (sub << 24)
}

fn enu_ned(v: [f64; 3]) -> [f32; 3] {
    [v[1] as f32, v[0] as f32, -v[2] as f32]
}

fn ned_enu(v: [f32; 3]) -> [f64; 3] {
    [f64::from(v[1]), f64::from(v[0]), -f64::from(v[2])]
}

struct Autopilot {
    config: SimAutopilotConfig,
    socket: UdpSocket,
    peer: Option<SocketAddr>,
    signing: Option<mavlink::SigningData>,
    quad: Quad,
    gripper: gripper::Gripper,
    mode: MavMode,
    armed: bool,
    /// Where hold and land keep the vehicle.
    anchor: [f64; 3],
    anchor_yaw: f64,
    /// The newest setpoint and when it arrived, s.
    setpoint: Option<(Target, f64)>,
    landed_since: Option<f64>,
    seq: u8,
    /// Simulated time since start, s: one physics step a tick (real time paces the ticks in
    /// [`SimAutopilot`]; [`SteppedAutopilot`] steps them from the lock-step clock).
    t_s: f64,
    /// Real time: the thread's start; `t_s` is then the wall time since it, so what the report
    /// says matches what a driver on the monotonic clock measures even when a busy machine
    /// makes the thread skip steps. `None`: lock-step, one step of simulated time a tick.
    wall_start: Option<Instant>,
    tick: u64,
}

impl Autopilot {
    fn new(config: SimAutopilotConfig, socket: UdpSocket) -> Self {
        let quad = Quad::new(config.quad, config.wind, config.start_m);
        let signing = config.signing_key.map(|k| {
            mavlink::SigningData::from_config(mavlink::SigningConfig::new(k, 0, true, false))
        });
        Self {
            anchor: config.start_m,
            config,
            socket,
            peer: None,
            signing,
            quad,
            gripper: gripper::Gripper::new(),
            mode: MavMode::Hold,
            armed: false,
            anchor_yaw: 0.0,
            setpoint: None,
            landed_since: None,
            seq: 0,
            t_s: 0.0,
            wall_start: None,
            tick: 0,
        }
    }

    fn t(&self) -> f64 {
        self.t_s
    }

    fn run(&mut self, shared: &Mutex<Shared>, stop: &AtomicBool) {
        let period = Duration::from_secs_f64(1.0 / self.config.physics_hz);
        let mut next = Instant::now();
        self.wall_start = Some(next);
        while !stop.load(Ordering::Relaxed) {
            let Ok(mut sh) = shared.lock() else { return };
            self.tick(&mut sh);
            drop(sh);
            next += period;
            let now = Instant::now();
            if next > now {
                std::thread::sleep(next - now);
            } else {
                // Fell behind (a busy machine): do not try to catch up in a burst.
                next = now;
            }
        }
    }

    /// One physics step: the controls, what arrived, the vehicle, what is due to be sent.
    fn tick(&mut self, sh: &mut Shared) {
        if let Some(start) = self.wall_start {
            self.t_s = start.elapsed().as_secs_f64();
        }
        let dt = 1.0 / self.config.physics_hz;
        let per_s = self.config.physics_hz.round() as u64;
        if let Some(m) = sh.controls.pilot_mode.take() {
            self.set_mode(m, &mut sh.report);
        }
        if let Some((obj, offset)) = sh.controls.grip.take() {
            self.gripper.grip(obj, offset);
        }
        if std::mem::take(&mut sh.controls.release) {
            self.gripper.release();
        }
        // The object hangs from the vehicle: its weight and inertia at the vehicle's
        // vertical acceleration (the thrust's, less gravity, as the last step left it).
        let a_up = self.quad.a_thrust[2] + self.quad.f_ext[2] / self.config.quad.mass_kg;
        let on_ground = self.quad.on_ground() || sh.controls.supported;
        let grip = if on_ground {
            Ok([0.0; 3])
        } else {
            self.gripper.step(a_up)
        };
        let f_obj = match grip {
            Ok(f) => f,
            Err(loss) => {
                let t = self.t();
                sh.report.losses.push((t, loss));
                [0.0; 3]
            }
        };
        let load = sh.controls.load_n;
        self.quad.f_load = [load[0] + f_obj[0], load[1] + f_obj[1], load[2] + f_obj[2]];
        let mut buf = [0u8; 2048];
        while let Ok((n, from)) = self.socket.recv_from(&mut buf) {
            self.peer = Some(from);
            self.on_datagram(&buf[..n], sh);
        }
        self.step(dt, &mut sh.report);
        if self.wall_start.is_none() {
            self.t_s += dt;
        }
        let tick = self.tick;
        if !sh.controls.silent {
            if tick.is_multiple_of(per_s) {
                self.send_heartbeat();
            }
            if tick.is_multiple_of((per_s / 50).max(1)) {
                self.send_state();
            }
            if tick.is_multiple_of((per_s / 5).max(1)) {
                self.send_extended();
            }
        }
        self.fill(&mut sh.report);
        self.tick += 1;
    }

    fn fill(&self, r: &mut Report) {
        r.t_s = self.t();
        r.position_m = self.quad.p;
        r.velocity_mps = self.quad.v;
        r.mode = self.mode;
        r.armed = self.armed;
        r.external_force_n = self.quad.f_ext;
        r.force_estimate_n = self.quad.f_est;
        r.wind_mps = self.quad.wind;
        r.holding = self.gripper.held.is_some();
    }

    fn set_mode(&mut self, mode: MavMode, r: &mut Report) {
        if mode != MavMode::Offboard {
            self.anchor = self.quad.p;
            self.anchor_yaw = self.quad.yaw;
        }
        if mode != self.mode {
            self.mode = mode;
            r.modes.push((self.t(), mode));
        }
    }

    fn step(&mut self, dt: f64, r: &mut Report) {
        let now = self.t_s;
        let fresh = self.setpoint.is_some_and(|(_, t)| now - t < 0.5);
        if self.mode == MavMode::Offboard && !fresh {
            // PX4's offboard loss failsafe (COM_OF_LOSS_T 0.5 s, COM_OBL_RC_ACT hold).
            self.set_mode(MavMode::Hold, r);
        }
        let target = match self.mode {
            MavMode::Offboard => self.setpoint.map(|(t, _)| t),
            MavMode::Land => Some(Target {
                position_m: [self.anchor[0], self.anchor[1], 0.0],
                velocity_mps: [0.0; 3],
                yaw_rad: self.anchor_yaw,
                descend_mps: Some(0.7),
            }),
            _ => Some(Target {
                position_m: self.anchor,
                velocity_mps: [0.0; 3],
                yaw_rad: self.anchor_yaw,
                descend_mps: None,
            }),
        };
        let on_ground = self.quad.on_ground();
        // Disarmed, or armed on the ground in hold: the motors do not lift it.
        let flying = self.armed && (!on_ground || self.mode == MavMode::Offboard);
        self.quad
            .step(dt, if flying { target.as_ref() } else { None });
        if self.armed && self.mode == MavMode::Land && self.quad.on_ground() {
            let since = *self.landed_since.get_or_insert(now);
            if now - since > 1.0 {
                // PX4 disarms after landing (COM_DISARM_LAND; ours 1 s).
                self.armed = false;
            }
        } else {
            self.landed_since = None;
        }
    }

    fn on_datagram(&mut self, bytes: &[u8], sh: &mut Shared) {
        let mut rest = bytes;
        let mut good = false;
        while rest.len() >= 12 && rest[0] == 0xFD {
            let flags = rest[2];
            let len = 12 + usize::from(rest[1]) + if flags & 1 != 0 { 13 } else { 0 };
            if len > rest.len() || len > mavlink::consts::MAX_FRAME_SIZE {
                break;
            }
            let mut frame = [0u8; mavlink::consts::MAX_FRAME_SIZE];
            frame[..len].copy_from_slice(&rest[..len]);
            rest = &rest[len..];
            let raw = MAVLinkV2MessageRaw::from_bytes_unparsed(frame);
            if !raw.has_valid_crc::<MavMessage>() {
                continue;
            }
            if let Some(s) = &self.signing
                && !s.verify_signature(&raw)
            {
                continue;
            }
            let Ok(msg) = MavMessage::parse(MavlinkVersion::V2, raw.message_id(), raw.payload())
            else {
                continue;
            };
            good = true;
            self.on_message(msg, sh);
        }
        if !good {
            sh.report.bad_datagrams += 1;
        }
    }

    fn on_message(&mut self, msg: MavMessage, sh: &mut Shared) {
        match msg {
            MavMessage::HEARTBEAT(_) => sh.report.companion_heartbeats += 1,
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(d) => {
                let t = Target {
                    position_m: ned_enu([d.x, d.y, d.z]),
                    velocity_mps: ned_enu([d.vx, d.vy, d.vz]),
                    yaw_rad: std::f64::consts::FRAC_PI_2 - f64::from(d.yaw),
                    descend_mps: None,
                };
                sh.report.setpoint_times_s.push(self.t());
                sh.report.last_setpoint_m = Some(t.position_m);
                self.setpoint = Some((t, self.t_s));
            }
            MavMessage::COMMAND_LONG(d) => {
                let result = self.command(&d, &mut sh.report);
                let drop_ack = sh.controls.drop_acks > 0;
                if drop_ack {
                    sh.controls.drop_acks -= 1;
                }
                sh.report.commands.push(CommandSeen {
                    t_s: self.t(),
                    command: d.command,
                    confirmation: d.confirmation,
                    result,
                    ack_dropped: drop_ack,
                });
                if !drop_ack && !sh.controls.silent {
                    self.send(&MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
                        command: d.command,
                        result,
                    }));
                }
            }
            _ => {}
        }
    }

    fn command(
        &mut self,
        d: &mavlink::dialects::common::COMMAND_LONG_DATA,
        r: &mut Report,
    ) -> MavResult {
        let on_ground = self.quad.on_ground();
        match d.command {
            MavCmd::MAV_CMD_DO_SET_MODE => {
                let mode = match (d.param2 as u32, d.param3 as u32) {
                    (6, _) => MavMode::Offboard,
                    (4, 3) => MavMode::Hold,
                    (4, 6) => MavMode::Land,
                    (1..=3 | 5 | 7, _) => MavMode::Manual,
                    _ => return MavResult::MAV_RESULT_UNSUPPORTED,
                };
                let fresh = self.setpoint.is_some_and(|(_, t)| self.t_s - t < 0.5);
                if mode == MavMode::Offboard && !fresh {
                    // PX4: no offboard without a setpoint stream.
                    return MavResult::MAV_RESULT_DENIED;
                }
                self.set_mode(mode, r);
                MavResult::MAV_RESULT_ACCEPTED
            }
            MavCmd::MAV_CMD_NAV_LAND => {
                self.set_mode(MavMode::Land, r);
                MavResult::MAV_RESULT_ACCEPTED
            }
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM => {
                let arm = d.param1 > 0.5;
                if !arm && !on_ground && d.param2 as i32 != 21196 {
                    return MavResult::MAV_RESULT_DENIED;
                }
                self.armed = arm;
                MavResult::MAV_RESULT_ACCEPTED
            }
            _ => MavResult::MAV_RESULT_UNSUPPORTED,
        }
    }

    fn send(&mut self, msg: &MavMessage) {
        let Some(peer) = self.peer else { return };
        let header = MavHeader {
            system_id: u32::from(self.config.system_id),
            component_id: self.config.component_id,
            sequence: self.seq,
        };
        self.seq = self.seq.wrapping_add(1);
        let mut raw = MAVLinkV2MessageRaw::new();
        match &self.signing {
            Some(s) => {
                raw.serialize_message_for_signing(header, msg);
                s.sign_message(&mut raw);
            }
            None => raw.serialize_message(header, msg),
        }
        let _ = self.socket.send_to(raw.raw_bytes(), peer);
    }

    fn send_heartbeat(&mut self) {
        let mut base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
        if self.armed {
            base |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
        }
        self.send(&MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: px4_custom(self.mode),
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
            base_mode: base,
            system_status: if self.armed {
                MavState::MAV_STATE_ACTIVE
            } else {
                MavState::MAV_STATE_STANDBY
            },
            mavlink_version: 3,
        }));
    }

    fn send_state(&mut self) {
        let ms = (self.t() * 1e3) as u32;
        let p = enu_ned(self.quad.p);
        let v = enu_ned(self.quad.v);
        self.send(&MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            time_boot_ms: ms,
            x: p[0],
            y: p[1],
            z: p[2],
            vx: v[0],
            vy: v[1],
            vz: v[2],
        }));
        // ENU/FLU quaternion to NED/FRD Euler angles: roll, −pitch, π/2 − yaw.
        let [w, x, y, z] = self.quad.attitude();
        let roll = (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y));
        let pitch = (2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin();
        let yaw = (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z));
        self.send(&MavMessage::ATTITUDE(ATTITUDE_DATA {
            time_boot_ms: ms,
            roll: roll as f32,
            pitch: -pitch as f32,
            yaw: (std::f64::consts::FRAC_PI_2 - yaw) as f32,
            ..ATTITUDE_DATA::default()
        }));
        let f = enu_ned(self.quad.f_est);
        let mut name = [0u8; 10];
        name[..4].copy_from_slice(b"FEXT");
        self.send(&MavMessage::DEBUG_VECT(DEBUG_VECT_DATA {
            time_usec: (self.t() * 1e6) as u64,
            x: f[0],
            y: f[1],
            z: f[2],
            name: name.into(),
        }));
    }

    fn send_extended(&mut self) {
        let landed = if self.quad.on_ground() {
            MavLandedState::MAV_LANDED_STATE_ON_GROUND
        } else if self.mode == MavMode::Land {
            MavLandedState::MAV_LANDED_STATE_LANDING
        } else {
            MavLandedState::MAV_LANDED_STATE_IN_AIR
        };
        self.send(&MavMessage::EXTENDED_SYS_STATE(EXTENDED_SYS_STATE_DATA {
            vtol_state: MavVtolState::MAV_VTOL_STATE_UNDEFINED,
            landed_state: landed,
        }));
    }
}
