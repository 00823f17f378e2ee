//! The MAV through its autopilot (PX4 or ArduPilot) over MAVLink 2: `hal::mav::Mav`, as a
//! companion computer talks to it.
//!
//! Everything runs inside the control cycle on a non-blocking socket or serial port, with
//! fixed buffers (no thread, no allocation, no blocking call): [`MavLink::read_state`] reads
//! what arrived (bounded), sends the 1 Hz HEARTBEAT, drives the mode/arm handshake and the
//! failsafes, and streams the newest setpoint; [`MavLink::send_setpoint`] stores the setpoint
//! and sends it when the stream is due. Frames and messages that do not decode are counted
//! ([`MavStats`]), never fatal.
//!
//! - Outgoing: HEARTBEAT (MAV_TYPE_ONBOARD_CONTROLLER) every second; COMMAND_LONG
//!   `DO_SET_MODE` (PX4 OFFBOARD, ArduPilot GUIDED) and `COMPONENT_ARM_DISARM`, each sent again
//!   until its COMMAND_ACK comes or the retries run out; SET_POSITION_TARGET_LOCAL_NED at
//!   `setpoint_rate_hz` (position, velocity feed-forward and yaw).
//! - Incoming: HEARTBEAT (mode, armed), LOCAL_POSITION_NED, ATTITUDE, EXTENDED_SYS_STATE
//!   (landed state), COMMAND_ACK, and DEBUG_VECT named `FEXT` (the autopilot's external-force
//!   estimate, N, NED: MAVLink has no standard message for it; the simulated autopilot sends it,
//!   a real one needs a module that does).
//! - Failsafes: the autopilot unheard for `heartbeat_timeout_s` (see
//!   [`MavLink::autopilot_alive`]: its last message, and a HEARTBEAT within three timeouts) → the
//!   setpoint stream stops and HOLD is commanded (sent until the autopilot reports it); unheard
//!   for `land_after_s` → LAND is commanded. The driver does not resume by itself when the link
//!   comes back. Left offboard while engaged (a pilot took over, the autopilot's own failsafe)
//!   → the stream stops, [`MavLink::event`] says so and it is logged; only a new
//!   [`MavLink::engage`] resumes.
//! - Frames: NED/FRD on the wire, ENU/FLU in `hal` ([`ned`]); the conversion happens here only.
//! - Signing: with a key every frame we send is signed and every frame we accept must be.

pub mod ned;
pub mod parser;
pub mod signing;

use std::net::{SocketAddr, UdpSocket};

use epm_firmware::ByteLink;
use hal::clock::secs_to_nanos;
use hal::mav::{Mav, MavMode, MavSetpoint, MavState};
use hal::{ErrorKind, Nanos, Reading};
use mavlink::dialects::common::{
    COMMAND_LONG_DATA, HEARTBEAT_DATA, MavAutopilot, MavCmd, MavFrame, MavLandedState, MavMessage,
    MavModeFlag, MavResult, MavState as MavSysState, MavType, PositionTargetTypemask,
    SET_POSITION_TARGET_LOCAL_NED_DATA,
};
use mavlink::{MAVLinkV2MessageRaw, MavHeader};
use settings::mavlink::{Autopilot, Connection, MavlinkSettings};

use crate::epm::SerialPort;
use parser::{FrameParser, NoSigning, RxStats};
use signing::Signer;

/// Why the driver could not be set up (start-up only).
#[derive(Debug, thiserror::Error)]
#[error("devices.mavlink.{key}: {reason}")]
pub struct MavConfigError {
    /// The robot file key.
    pub key: &'static str,
    /// What is wrong.
    pub reason: String,
}

/// The driver's settings, parsed.
#[derive(Debug, Clone)]
pub struct MavLinkConfig {
    /// Where the autopilot is.
    pub connection: Connection,
    /// Our system and component ids.
    pub system_id: u8,
    /// Our component id.
    pub component_id: u8,
    /// The autopilot's system id.
    pub target_system: u8,
    /// The autopilot's component id.
    pub target_component: u8,
    /// PX4 or ArduPilot (mode numbers).
    pub autopilot: Autopilot,
    /// Setpoint stream period, ns.
    pub setpoint_period_ns: Nanos,
    /// Heartbeat lost after, ns.
    pub heartbeat_timeout_ns: Nanos,
    /// Land after the heartbeat has been lost this long, ns.
    pub land_after_ns: Nanos,
    /// COMMAND_ACK wait before sending again, ns.
    pub ack_timeout_ns: Nanos,
    /// Times a command is sent again.
    pub retries: u8,
    /// The signing key and link id.
    pub signing: Option<([u8; 32], u8)>,
    /// Position and attitude older than this are stale, ns. Ours: 0.2 s (PX4 sends
    /// LOCAL_POSITION_NED at 30-50 Hz to a companion).
    pub max_age_ns: Nanos,
}

impl MavLinkConfig {
    /// From the robot file's section, each error naming its key.
    pub fn from_settings(s: &MavlinkSettings) -> Result<Self, MavConfigError> {
        let connection = s.connection().map_err(|reason| MavConfigError {
            key: "connection",
            reason,
        })?;
        let key = s.key().map_err(|reason| MavConfigError {
            key: "signing_key",
            reason,
        })?;
        if !(20.0..=500.0).contains(&s.setpoint_rate_hz) {
            return Err(MavConfigError {
                key: "setpoint_rate_hz",
                reason: format!("must be 20 to 500 Hz, got {}", s.setpoint_rate_hz),
            });
        }
        Ok(Self {
            connection,
            system_id: s.system_id,
            component_id: s.component_id,
            target_system: s.target_system,
            target_component: s.target_component,
            autopilot: s.autopilot,
            setpoint_period_ns: secs_to_nanos(1.0 / s.setpoint_rate_hz),
            heartbeat_timeout_ns: secs_to_nanos(s.heartbeat_timeout_s),
            land_after_ns: secs_to_nanos(s.land_after_s),
            ack_timeout_ns: secs_to_nanos(s.ack_timeout_s),
            retries: s.retries,
            signing: key.map(|k| (k, s.signing_link_id)),
            max_age_ns: 200_000_000,
        })
    }
}

/// The link's byte transport.
enum Transport {
    /// A non-blocking UDP socket and the peer we send to (learnt from the first datagram for
    /// `udpin`).
    Udp {
        socket: UdpSocket,
        peer: Option<SocketAddr>,
        learn_peer: bool,
    },
    /// A raw non-blocking serial port.
    Serial(SerialPort),
}

impl Transport {
    fn open(c: &Connection) -> Result<Self, MavConfigError> {
        let err = |reason: String| MavConfigError {
            key: "connection",
            reason,
        };
        let t = match c {
            Connection::UdpIn { addr } => Self::Udp {
                socket: UdpSocket::bind(addr).map_err(|e| err(format!("bind {addr}: {e}")))?,
                peer: None,
                learn_peer: true,
            },
            Connection::UdpOut { addr } => {
                let local: SocketAddr = if addr.is_ipv4() {
                    ([0, 0, 0, 0], 0).into()
                } else {
                    (std::net::Ipv6Addr::UNSPECIFIED, 0).into()
                };
                Self::Udp {
                    socket: UdpSocket::bind(local).map_err(|e| err(format!("bind: {e}")))?,
                    peer: Some(*addr),
                    learn_peer: false,
                }
            }
            Connection::Serial { device, baud } => {
                Self::Serial(SerialPort::open(device, *baud).map_err(|e| err(e.to_string()))?)
            }
        };
        if let Self::Udp { socket, .. } = &t {
            socket
                .set_nonblocking(true)
                .map_err(|e| err(format!("non-blocking: {e}")))?;
        }
        Ok(t)
    }
}

/// What the link has seen and done, for logs, telemetry and tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct MavStats {
    /// The parser's counts (frames, garbage, CRC, signature, unknown ids).
    pub rx: RxStats,
    /// Messages that decoded but this driver does not use (other ids, other senders).
    pub ignored: u32,
    /// HEARTBEATs sent.
    pub heartbeats_sent: u32,
    /// The autopilot's HEARTBEATs received.
    pub heartbeats_received: u32,
    /// SET_POSITION_TARGET_LOCAL_NED sent.
    pub setpoints_sent: u32,
    /// COMMAND_LONG sent (retries included).
    pub commands_sent: u32,
    /// Commands sent again after no ACK came.
    pub command_retries: u32,
    /// Commands the autopilot refused or that got no ACK after every retry.
    pub commands_failed: u32,
    /// Sends the socket or port refused (full, unreachable).
    pub send_errors: u32,
    /// Times the autopilot's heartbeat was lost.
    pub heartbeat_losses: u32,
    /// Times the MAV left offboard while engaged.
    pub left_offboard: u32,
}

/// The latest noteworthy event, latched until the next [`MavLink::engage`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MavEvent {
    /// Nothing.
    None,
    /// Offboard and armed: following setpoints.
    Engaged,
    /// A handshake command was refused or not acknowledged.
    EngageFailed(MavCmd),
    /// The MAV left offboard while engaged, into this mode; the stream stopped.
    LeftOffboard(MavMode),
    /// The heartbeat was lost; hold commanded.
    HeartbeatLostHold,
    /// The heartbeat stayed lost; land commanded.
    HeartbeatLostLand,
}

/// Where the driver stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    /// Sending heartbeats only (before activate, after safe state, after a failure).
    Idle,
    /// Streaming setpoints and switching to offboard, then arming.
    Engaging(Step),
    /// Following our setpoints.
    Engaged,
    /// Heartbeat lost: hold sent until acknowledged.
    LostHold,
    /// Heartbeat lost for long: land sent until acknowledged.
    LostLand,
    /// Commanded hold or land by us (safe state, [`MavLink::land`]); until acknowledged.
    Commanding(Target),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Step {
    Offboard,
    Arm,
}

/// A mode we command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Target {
    Hold,
    Land,
}

#[derive(Debug, Clone, Copy)]
struct Pending {
    command: MavCmd,
    params: [f32; 7],
    sent_at: Nanos,
    tries: u8,
    /// Resent forever (a failsafe command while the link is down) rather than given up.
    persistent: bool,
    acked: Option<MavResult>,
}

/// PX4's main modes in `custom_mode` bits 16-23 and AUTO's sub modes in 24-31.
mod px4 {
    pub const MANUAL: u8 = 1;
    pub const ALTCTL: u8 = 2;
    pub const POSCTL: u8 = 3;
    pub const AUTO: u8 = 4;
    pub const ACRO: u8 = 5;
    pub const OFFBOARD: u8 = 6;
    pub const STABILIZED: u8 = 7;
    pub const AUTO_LOITER: u8 = 3;
    pub const AUTO_LAND: u8 = 6;
}

/// ArduPilot Copter's mode numbers.
mod apm {
    pub const STABILIZE: u32 = 0;
    pub const ACRO: u32 = 1;
    pub const ALT_HOLD: u32 = 2;
    pub const GUIDED: u32 = 4;
    pub const LOITER: u32 = 5;
    pub const LAND: u32 = 9;
    pub const POSHOLD: u32 = 16;
    pub const BRAKE: u32 = 17;
}

/// The mode a HEARTBEAT's custom mode names, for `autopilot`. Modes `hal` has no name for
/// (missions, return to launch, take-off) are `Unknown`.
pub fn decode_mode(autopilot: Autopilot, base_mode: MavModeFlag, custom_mode: u32) -> MavMode {
    if !base_mode.contains(MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED) {
        return MavMode::Unknown;
    }
    match autopilot {
        Autopilot::Px4 => {
            let main = (custom_mode >> 16) as u8;
            let sub = (custom_mode >> 24) as u8;
            match main {
                px4::OFFBOARD => MavMode::Offboard,
                px4::MANUAL | px4::ALTCTL | px4::POSCTL | px4::ACRO | px4::STABILIZED => {
                    MavMode::Manual
                }
                px4::AUTO if sub == px4::AUTO_LOITER => MavMode::Hold,
                px4::AUTO if sub == px4::AUTO_LAND => MavMode::Land,
                _ => MavMode::Unknown,
            }
        }
        Autopilot::Ardupilot => match custom_mode {
            apm::GUIDED => MavMode::Offboard,
            apm::LOITER | apm::POSHOLD | apm::BRAKE => MavMode::Hold,
            apm::LAND => MavMode::Land,
            apm::STABILIZE | apm::ACRO | apm::ALT_HOLD => MavMode::Manual,
            _ => MavMode::Unknown,
        },
    }
}

/// The custom mode that commands `target` for `autopilot`, as `custom_mode` bits.
pub fn encode_mode(autopilot: Autopilot, target: MavMode) -> Option<u32> {
    let px4 = |main: u8, sub: u8| (u32::from(main) << 16) | (u32::from(sub) << 24);
    Some(match (autopilot, target) {
        (Autopilot::Px4, MavMode::Offboard) => px4(px4::OFFBOARD, 0),
        (Autopilot::Px4, MavMode::Hold) => px4(px4::AUTO, px4::AUTO_LOITER),
        (Autopilot::Px4, MavMode::Land) => px4(px4::AUTO, px4::AUTO_LAND),
        (Autopilot::Px4, MavMode::Manual) => px4(px4::POSCTL, 0),
        (Autopilot::Ardupilot, MavMode::Offboard) => apm::GUIDED,
        (Autopilot::Ardupilot, MavMode::Hold) => apm::LOITER,
        (Autopilot::Ardupilot, MavMode::Land) => apm::LAND,
        (Autopilot::Ardupilot, MavMode::Manual) => apm::STABILIZE,
        (_, MavMode::Unknown) => return None,
    })
}

/// DO_SET_MODE's parameters for `target`: param1 the base mode (custom mode enabled), then
/// PX4's main and sub mode, or ArduPilot's mode number.
fn set_mode_params(autopilot: Autopilot, target: MavMode) -> [f32; 7] {
    let custom = encode_mode(autopilot, target).unwrap_or(0);
    let base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED.bits() as f32;
    match autopilot {
        Autopilot::Px4 => [
            base,
            ((custom >> 16) & 0xff) as f32,
            ((custom >> 24) & 0xff) as f32,
            0.0,
            0.0,
            0.0,
            0.0,
        ],
        Autopilot::Ardupilot => [base, custom as f32, 0.0, 0.0, 0.0, 0.0, 0.0],
    }
}

/// Datagrams (or serial reads) taken per cycle: the bound on a cycle's reading work. Ours: an
/// autopilot sends about 6 messages per 20 ms cycle; 32 leaves room for bursts.
const READS_PER_CYCLE: usize = 32;

/// The MAV over MAVLink 2.
pub struct MavLink {
    config: MavLinkConfig,
    io: Transport,
    parser: FrameParser,
    signer: Option<Signer>,
    rx_buf: [u8; 2048],
    tx: MAVLinkV2MessageRaw,
    seq: u8,
    phase: Phase,
    pending: Option<Pending>,
    event: MavEvent,
    state: MavState,
    pose_at: Option<Nanos>,
    heartbeat_at: Option<Nanos>,
    heard_at: Option<Nanos>,
    engaged_at: Nanos,
    seen_offboard: bool,
    /// A heartbeat after engaging showed neither offboard nor armed.
    left: bool,
    landed: MavLandedState,
    next_heartbeat: Nanos,
    setpoint: Option<MavSetpoint>,
    setpoint_sent_at: Option<Nanos>,
    link_error: Option<ErrorKind>,
    stats: MavStats,
    boot_ns: Option<Nanos>,
}

impl core::fmt::Debug for MavLink {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("MavLink")
            .field("phase", &self.phase)
            .field("event", &self.event)
            .field("stats", &self.stats)
            .finish()
    }
}

/// Copies a message out of the parser's callback without allocating: the ones we use.
#[derive(Clone)]
enum Rx {
    Heartbeat(HEARTBEAT_DATA),
    Position(mavlink::dialects::common::LOCAL_POSITION_NED_DATA),
    Attitude(mavlink::dialects::common::ATTITUDE_DATA),
    Extended(mavlink::dialects::common::EXTENDED_SYS_STATE_DATA),
    Ack(mavlink::dialects::common::COMMAND_ACK_DATA),
    Force([f32; 3]),
}

impl MavLink {
    /// Opens the connection (start-up: binds the socket or opens the port).
    pub fn open(config: MavLinkConfig) -> Result<Self, MavConfigError> {
        let io = Transport::open(&config.connection)?;
        Ok(Self::with_transport(config, io))
    }

    /// From the robot file's section.
    pub fn from_settings(s: &MavlinkSettings) -> Result<Self, MavConfigError> {
        Self::open(MavLinkConfig::from_settings(s)?)
    }

    fn with_transport(config: MavLinkConfig, io: Transport) -> Self {
        let signer = config.signing.map(|(k, link)| Signer::new(k, link));
        Self {
            config,
            io,
            parser: FrameParser::new(),
            signer,
            rx_buf: [0; 2048],
            tx: MAVLinkV2MessageRaw::new(),
            seq: 0,
            phase: Phase::Idle,
            pending: None,
            event: MavEvent::None,
            state: MavState::default(),
            pose_at: None,
            heartbeat_at: None,
            heard_at: None,
            engaged_at: 0,
            seen_offboard: false,
            left: false,
            landed: MavLandedState::MAV_LANDED_STATE_UNDEFINED,
            next_heartbeat: 0,
            setpoint: None,
            setpoint_sent_at: None,
            link_error: None,
            stats: MavStats::default(),
            boot_ns: None,
        }
    }

    /// The local address of a UDP link (for tests and logs).
    pub fn local_addr(&self) -> Option<SocketAddr> {
        match &self.io {
            Transport::Udp { socket, .. } => socket.local_addr().ok(),
            Transport::Serial(_) => None,
        }
    }

    /// What the link has seen and done.
    pub fn stats(&self) -> MavStats {
        let mut s = self.stats;
        s.rx = self.parser.stats();
        s
    }

    /// The latest event (latched).
    pub fn event(&self) -> MavEvent {
        self.event
    }

    /// True while following our setpoints (offboard, armed, acknowledged).
    pub fn is_engaged(&self) -> bool {
        self.phase == Phase::Engaged
    }

    /// The autopilot's landed state (EXTENDED_SYS_STATE).
    pub fn landed_state(&self) -> MavLandedState {
        self.landed
    }

    /// True while the autopilot is heard: a message within `heartbeat_timeout_s` and a
    /// HEARTBEAT within three of them.
    ///
    /// A 1 s timeout on PX4's 1 Hz HEARTBEAT alone would fire on the jitter of every other beat,
    /// so the timeout counts from the autopilot's last message of any kind (it streams position
    /// at 30-50 Hz); the heartbeat itself must not go missing for long either.
    pub fn autopilot_alive(&self, now: Nanos) -> bool {
        self.lost_for(now)
            .is_some_and(|l| l <= self.config.heartbeat_timeout_ns)
    }

    /// How long the autopilot has not been heard (see [`MavLink::autopilot_alive`]); `None`
    /// before its first heartbeat.
    fn lost_for(&self, now: Nanos) -> Option<Nanos> {
        let hb = now.saturating_sub(self.heartbeat_at?);
        let heard = self.heard_at.map_or(hb, |t| now.saturating_sub(t));
        let hb_limit = 3 * self.config.heartbeat_timeout_ns;
        // A missing heartbeat counts as lost from the timeout on.
        Some(if hb > hb_limit {
            heard.max(hb - hb_limit + self.config.heartbeat_timeout_ns)
        } else {
            heard
        })
    }

    /// Starts the handshake: stream setpoints (the newest given, else hold where the MAV is),
    /// switch to offboard (PX4) or guided (ArduPilot), then arm; each command is sent again
    /// until acknowledged. Refused while the autopilot's heartbeat is lost.
    pub fn engage(&mut self, now: Nanos) -> Result<(), ErrorKind> {
        if !self.autopilot_alive(now) {
            return Err(ErrorKind::Disconnected);
        }
        self.event = MavEvent::None;
        self.seen_offboard = false;
        self.left = false;
        self.phase = Phase::Engaging(Step::Offboard);
        // PX4 refuses offboard unless setpoints already stream: this cycle's goes out first.
        self.stream(now, true);
        self.command_mode(MavMode::Offboard, false, now);
        Ok(())
    }

    /// Commands a landing (sent until acknowledged) and stops the setpoint stream.
    pub fn land(&mut self, now: Nanos) {
        self.phase = Phase::Commanding(Target::Land);
        self.command_mode(MavMode::Land, true, now);
    }

    /// Commands disarming (the autopilot refuses in the air).
    pub fn disarm(&mut self, now: Nanos) {
        self.phase = Phase::Idle;
        self.command(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, [0.0; 7], false, now);
    }

    fn next_seq(&mut self) -> u8 {
        let s = self.seq;
        self.seq = self.seq.wrapping_add(1);
        s
    }

    fn send(&mut self, msg: &MavMessage, now: Nanos) -> bool {
        let header = MavHeader {
            system_id: u32::from(self.config.system_id),
            component_id: self.config.component_id,
            sequence: self.next_seq(),
        };
        let n = match self.signer.as_mut() {
            Some(s) => s.encode(header, msg, &mut self.tx, now),
            None => parser::encode(header, msg, &mut self.tx),
        };
        let bytes = &self.tx.raw_bytes()[..n];
        let ok = match &mut self.io {
            Transport::Udp { socket, peer, .. } => match peer {
                Some(p) => socket.send_to(bytes, *p).is_ok_and(|m| m == n),
                // udpin before the autopilot spoke: nobody to send to yet.
                None => return false,
            },
            Transport::Serial(port) => port.write(bytes).is_ok_and(|m| m == n),
        };
        if !ok {
            self.stats.send_errors += 1;
        }
        ok
    }

    fn time_boot_ms(&mut self, now: Nanos) -> u32 {
        let boot = *self.boot_ns.get_or_insert(now);
        (now.saturating_sub(boot) / 1_000_000) as u32
    }

    fn command(&mut self, command: MavCmd, params: [f32; 7], persistent: bool, now: Nanos) {
        self.pending = Some(Pending {
            command,
            params,
            sent_at: now,
            tries: 1,
            persistent,
            acked: None,
        });
        self.send_command(0, now);
    }

    fn command_mode(&mut self, mode: MavMode, persistent: bool, now: Nanos) {
        let params = set_mode_params(self.config.autopilot, mode);
        self.command(MavCmd::MAV_CMD_DO_SET_MODE, params, persistent, now);
    }

    fn send_command(&mut self, confirmation: u8, now: Nanos) {
        let Some(p) = self.pending else { return };
        let [param1, param2, param3, param4, param5, param6, param7] = p.params;
        let msg = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
            param1,
            param2,
            param3,
            param4,
            param5,
            param6,
            param7,
            command: p.command,
            target_system: self.config.target_system,
            target_component: self.config.target_component,
            confirmation,
        });
        self.stats.commands_sent += 1;
        self.send(&msg, now);
    }

    /// Sends the newest setpoint (or a hold where the MAV is) when the stream is due, or at once
    /// when `force`.
    fn stream(&mut self, now: Nanos, force: bool) {
        if !matches!(self.phase, Phase::Engaging(_) | Phase::Engaged) {
            return;
        }
        // Half a millisecond early is on time: the loop's period and ours are the same clock.
        let due = self
            .setpoint_sent_at
            .is_none_or(|t| now.saturating_sub(t) + 500_000 >= self.config.setpoint_period_ns);
        if !(due || force) {
            return;
        }
        let sp = self.setpoint.unwrap_or(MavSetpoint {
            position_m: self.state.position_m,
            velocity_mps: [0.0; 3],
            yaw_rad: ned::quat_to_euler(self.state.attitude)[2],
        });
        let p = ned::enu_to_ned(sp.position_m);
        let v = ned::enu_to_ned(sp.velocity_mps);
        let type_mask = PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AX_IGNORE
            | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AY_IGNORE
            | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AZ_IGNORE
            | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE;
        let msg = MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
            time_boot_ms: self.time_boot_ms(now),
            x: p[0] as f32,
            y: p[1] as f32,
            z: p[2] as f32,
            vx: v[0] as f32,
            vy: v[1] as f32,
            vz: v[2] as f32,
            afx: 0.0,
            afy: 0.0,
            afz: 0.0,
            yaw: ned::yaw_enu_to_ned(sp.yaw_rad) as f32,
            yaw_rate: 0.0,
            target_system: self.config.target_system,
            target_component: self.config.target_component,
            coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
            type_mask,
        });
        if self.send(&msg, now) {
            self.stats.setpoints_sent += 1;
        }
        self.setpoint_sent_at = Some(now);
    }

    fn heartbeat(&mut self, now: Nanos) {
        if now < self.next_heartbeat {
            return;
        }
        self.next_heartbeat = now + 1_000_000_000;
        let msg = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_ONBOARD_CONTROLLER,
            autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
            base_mode: MavModeFlag::empty(),
            system_status: MavSysState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        });
        if self.send(&msg, now) {
            self.stats.heartbeats_sent += 1;
        }
    }

    /// Reads what arrived: at most [`READS_PER_CYCLE`] datagrams or port reads.
    fn receive(&mut self, now: Nanos) {
        let mut got: heapless::Vec<Rx, 64> = heapless::Vec::new();
        let mut ignored = 0;
        let mut heard = false;
        for _ in 0..READS_PER_CYCLE {
            let n = match &mut self.io {
                Transport::Udp {
                    socket,
                    peer,
                    learn_peer,
                } => match socket.recv_from(&mut self.rx_buf) {
                    Ok((n, from)) => {
                        if *learn_peer && peer.is_none() {
                            *peer = Some(from);
                        }
                        n
                    }
                    Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => break,
                    // ICMP port unreachable from an earlier send: the autopilot is not there (yet).
                    Err(e) if e.kind() == std::io::ErrorKind::ConnectionRefused => continue,
                    Err(_) => {
                        self.link_error = Some(ErrorKind::Other);
                        break;
                    }
                },
                Transport::Serial(port) => match port.read(&mut self.rx_buf) {
                    Ok(0) => break,
                    Ok(n) => n,
                    Err(_) => {
                        self.link_error = Some(ErrorKind::Disconnected);
                        break;
                    }
                },
            };
            self.link_error = None;
            let (ts, tc) = (
                u32::from(self.config.target_system),
                self.config.target_component,
            );
            let mut take = |h: MavHeader, m: MavMessage| {
                let from_autopilot = h.system_id == ts && h.component_id == tc;
                heard |= from_autopilot;
                let rx = match m {
                    MavMessage::HEARTBEAT(d) if from_autopilot => Some(Rx::Heartbeat(d)),
                    MavMessage::LOCAL_POSITION_NED(d) if from_autopilot => Some(Rx::Position(d)),
                    MavMessage::ATTITUDE(d) if from_autopilot => Some(Rx::Attitude(d)),
                    MavMessage::EXTENDED_SYS_STATE(d) if from_autopilot => Some(Rx::Extended(d)),
                    MavMessage::COMMAND_ACK(d) if from_autopilot => Some(Rx::Ack(d)),
                    MavMessage::DEBUG_VECT(d) if from_autopilot && d.name.starts_with(b"FEXT") => {
                        Some(Rx::Force([d.x, d.y, d.z]))
                    }
                    _ => None,
                };
                let kept = match rx {
                    Some(rx) => got.push(rx).is_ok(),
                    None => false,
                };
                if !kept {
                    ignored += 1;
                }
            };
            let bytes = &self.rx_buf[..n];
            match self.signer.as_mut() {
                Some(s) => self.parser.push(bytes, s, &mut take),
                None => self.parser.push(bytes, &mut NoSigning, &mut take),
            }
            if matches!(self.io, Transport::Udp { .. }) {
                // A datagram holds whole frames: what is left is garbage.
                self.parser.reset();
            }
            for rx in core::mem::take(&mut got) {
                self.on_message(rx, now);
            }
        }
        self.stats.ignored += ignored;
        if heard && self.heartbeat_at.is_some() {
            self.heard_at = Some(now);
        }
    }

    fn on_message(&mut self, rx: Rx, now: Nanos) {
        match rx {
            Rx::Heartbeat(d) => {
                if d.mavtype == MavType::MAV_TYPE_GCS
                    || d.mavtype == MavType::MAV_TYPE_ONBOARD_CONTROLLER
                {
                    self.stats.ignored += 1;
                    return;
                }
                self.stats.heartbeats_received += 1;
                self.heartbeat_at = Some(now);
                self.heard_at = Some(now);
                self.state.mode = decode_mode(self.config.autopilot, d.base_mode, d.custom_mode);
                self.state.armed = d
                    .base_mode
                    .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED);
                if self.phase == Phase::Engaged {
                    // Only heartbeats that arrive after the arm ACK count: one sent before it
                    // may still show the old mode or disarmed. A link that reorders gets a
                    // heartbeat period and a half of grace until offboard has been seen.
                    let following = self.state.mode == MavMode::Offboard && self.state.armed;
                    if following {
                        self.seen_offboard = true;
                    } else if self.seen_offboard
                        || now.saturating_sub(self.engaged_at) > 1_500_000_000
                    {
                        self.left = true;
                    }
                }
            }
            Rx::Position(d) => {
                self.state.position_m = ned::ned_to_enu([d.x, d.y, d.z].map(f64::from));
                self.state.velocity_mps = ned::ned_to_enu([d.vx, d.vy, d.vz].map(f64::from));
                self.pose_at = Some(now);
            }
            Rx::Attitude(d) => {
                self.state.attitude = ned::attitude_ned_to_enu_quat(
                    f64::from(d.roll),
                    f64::from(d.pitch),
                    f64::from(d.yaw),
                );
            }
            Rx::Extended(d) => self.landed = d.landed_state,
            Rx::Force(f) => self.state.external_force_n = ned::ned_to_enu(f.map(f64::from)),
            Rx::Ack(d) => {
                if let Some(p) = self.pending.as_mut()
                    && p.command == d.command
                    && p.acked.is_none()
                {
                    p.acked = Some(d.result);
                }
            }
        }
    }

    /// Retries, acks and the handshake's next step.
    fn commands(&mut self, now: Nanos) {
        let Some(p) = self.pending else { return };
        match p.acked {
            Some(MavResult::MAV_RESULT_ACCEPTED) => {
                self.pending = None;
                self.on_accepted(p.command, now);
            }
            Some(MavResult::MAV_RESULT_IN_PROGRESS) => {
                // Wait for the final ack without resending.
                if let Some(q) = self.pending.as_mut() {
                    q.acked = None;
                    q.sent_at = now;
                }
            }
            Some(result) if !p.persistent => {
                log::warn!("mavlink: {:?} refused: {result:?}", p.command);
                self.pending = None;
                self.on_failed(p.command);
            }
            _ => {
                if now.saturating_sub(p.sent_at) <= self.config.ack_timeout_ns {
                    return;
                }
                if p.tries > self.config.retries && !p.persistent {
                    log::warn!(
                        "mavlink: no COMMAND_ACK for {:?} after {} tries",
                        p.command,
                        p.tries
                    );
                    self.pending = None;
                    self.on_failed(p.command);
                    return;
                }
                self.stats.command_retries += 1;
                if let Some(q) = self.pending.as_mut() {
                    q.tries = q.tries.saturating_add(1);
                    q.sent_at = now;
                    q.acked = None;
                }
                // MAVLink's confirmation counts the resends.
                self.send_command(p.tries, now);
            }
        }
    }

    fn on_accepted(&mut self, command: MavCmd, now: Nanos) {
        match (self.phase, command) {
            (Phase::Engaging(Step::Offboard), MavCmd::MAV_CMD_DO_SET_MODE) => {
                self.phase = Phase::Engaging(Step::Arm);
                self.command(
                    MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
                    arm_params(),
                    false,
                    now,
                );
            }
            (Phase::Engaging(Step::Arm), MavCmd::MAV_CMD_COMPONENT_ARM_DISARM) => {
                self.phase = Phase::Engaged;
                self.engaged_at = now;
                self.event = MavEvent::Engaged;
                log::info!("mavlink: offboard and armed");
            }
            (Phase::LostHold | Phase::LostLand, _) | (Phase::Commanding(_), _) => {}
            _ => {}
        }
    }

    fn on_failed(&mut self, command: MavCmd) {
        self.stats.commands_failed += 1;
        if matches!(self.phase, Phase::Engaging(_)) {
            self.phase = Phase::Idle;
            self.event = MavEvent::EngageFailed(command);
        }
    }

    /// The heartbeat and offboard failsafes.
    fn failsafes(&mut self, now: Nanos) {
        let lost_for = self.lost_for(now);
        let active = matches!(
            self.phase,
            Phase::Engaging(_) | Phase::Engaged | Phase::LostHold | Phase::Commanding(Target::Hold)
        );
        if let Some(lost) = lost_for {
            if active && self.phase != Phase::LostHold && lost > self.config.heartbeat_timeout_ns {
                log::warn!(
                    "mavlink: autopilot heartbeat lost for {} ms: hold",
                    lost / 1_000_000
                );
                self.stats.heartbeat_losses += 1;
                self.phase = Phase::LostHold;
                self.event = MavEvent::HeartbeatLostHold;
                self.command_mode(MavMode::Hold, true, now);
            }
            if self.phase == Phase::LostHold && lost > self.config.land_after_ns {
                log::warn!(
                    "mavlink: autopilot heartbeat lost for {} ms: land",
                    lost / 1_000_000
                );
                self.phase = Phase::LostLand;
                self.event = MavEvent::HeartbeatLostLand;
                self.command_mode(MavMode::Land, true, now);
            }
        }
        if self.phase == Phase::Engaged && core::mem::take(&mut self.left) {
            log::warn!(
                "mavlink: left offboard ({:?}, armed {}): setpoint stream stopped",
                self.state.mode,
                self.state.armed
            );
            self.stats.left_offboard += 1;
            self.event = MavEvent::LeftOffboard(self.state.mode);
            self.phase = Phase::Idle;
        }
        // A persistent command is done once the autopilot reports the mode it asked for.
        if let (Some(p), Phase::LostHold | Phase::LostLand | Phase::Commanding(_)) =
            (self.pending, self.phase)
            && p.persistent
        {
            let wanted = match self.phase {
                Phase::LostHold | Phase::Commanding(Target::Hold) => MavMode::Hold,
                _ => MavMode::Land,
            };
            if self.state.mode == wanted && self.autopilot_alive(now) {
                self.pending = None;
            }
        }
    }

    /// The cycle's link work.
    fn poll(&mut self, now: Nanos) {
        self.receive(now);
        self.heartbeat(now);
        self.commands(now);
        self.failsafes(now);
        self.stream(now, false);
    }
}

fn arm_params() -> [f32; 7] {
    [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
}

impl hal::Device for MavLink {
    type Error = ErrorKind;

    /// Starts the heartbeat; the handshake waits for [`MavLink::engage`].
    fn activate(&mut self, now: Nanos) -> Result<(), ErrorKind> {
        self.next_heartbeat = now;
        self.heartbeat(now);
        Ok(())
    }

    /// Stops the stream; the MAV is left as the autopilot has it.
    fn deactivate(&mut self, _now: Nanos) -> Result<(), ErrorKind> {
        self.phase = Phase::Idle;
        self.pending = None;
        Ok(())
    }

    /// Holds position: the stream stops and hold is commanded until the autopilot shows it.
    fn safe_state(&mut self, now: Nanos) -> Result<(), ErrorKind> {
        if matches!(
            self.phase,
            Phase::LostLand | Phase::Commanding(Target::Land)
        ) {
            return Ok(());
        }
        self.phase = Phase::Commanding(Target::Hold);
        self.command_mode(MavMode::Hold, true, now);
        Ok(())
    }
}

impl Mav for MavLink {
    /// The cycle's link work, then the state: fresh while position and heartbeat are current;
    /// `Timeout` when the heartbeat is lost, stale when position is old.
    fn read_state(&mut self, now: Nanos) -> Reading<MavState> {
        self.poll(now);
        if let Some(e) = self.link_error {
            return Reading::failed(self.state, e, now);
        }
        match self.pose_at {
            None => Reading::failed(self.state, ErrorKind::Timeout, now),
            Some(_) if !self.autopilot_alive(now) => {
                Reading::failed(self.state, ErrorKind::Timeout, now)
            }
            Some(t) => Reading::fresh(self.state, t).aged(now, self.config.max_age_ns),
        }
    }

    /// Stores the setpoint (ENU) and sends it when the stream is due. `NotSupported` unless
    /// engaging or engaged (after a failsafe, only [`MavLink::engage`] resumes).
    fn send_setpoint(&mut self, sp: &MavSetpoint, now: Nanos) -> Result<(), ErrorKind> {
        if !(sp
            .position_m
            .iter()
            .chain(&sp.velocity_mps)
            .all(|v| v.is_finite())
            && sp.yaw_rad.is_finite())
        {
            return Err(ErrorKind::InvalidData);
        }
        self.setpoint = Some(*sp);
        if !matches!(self.phase, Phase::Engaging(_) | Phase::Engaged) {
            return Err(ErrorKind::NotSupported);
        }
        self.stream(now, false);
        Ok(())
    }

    fn engage(&mut self, now: Nanos) -> Result<(), ErrorKind> {
        MavLink::engage(self, now)
    }

    fn land(&mut self, now: Nanos) -> Result<(), ErrorKind> {
        MavLink::land(self, now);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn modes_round_trip_for_both_autopilots() {
        let base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
        for ap in [Autopilot::Px4, Autopilot::Ardupilot] {
            for m in [
                MavMode::Offboard,
                MavMode::Hold,
                MavMode::Land,
                MavMode::Manual,
            ] {
                let c = encode_mode(ap, m).expect("mode");
                assert_eq!(decode_mode(ap, base, c), m, "{ap:?} {m:?}");
            }
        }
        // PX4 OFFBOARD is main mode 6 in bits 16-23.
        assert_eq!(
            encode_mode(Autopilot::Px4, MavMode::Offboard),
            Some(6 << 16)
        );
        assert_eq!(
            decode_mode(Autopilot::Px4, MavModeFlag::empty(), 6 << 16),
            MavMode::Unknown
        );
        let p = set_mode_params(Autopilot::Px4, MavMode::Land);
        assert_eq!((p[1], p[2]), (4.0, 6.0));
    }

    #[test]
    fn bad_connections_and_keys_name_their_key() {
        let mut s = MavlinkSettings::with_connection("tcp:1.2.3.4:5");
        let e = MavLinkConfig::from_settings(&s).expect_err("tcp");
        assert!(
            e.to_string().starts_with("devices.mavlink.connection"),
            "{e}"
        );
        s.connection = "udpout:127.0.0.1:14580".into();
        s.signing_key = Some("12".into());
        let e = MavLinkConfig::from_settings(&s).expect_err("key");
        assert!(
            e.to_string().starts_with("devices.mavlink.signing_key"),
            "{e}"
        );
    }
}
