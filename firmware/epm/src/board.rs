//! The main loop's step: bytes from the link, commands to the pulse driver, replies back.
//!
//! [`Firmware::step`] is the whole main loop body of every build (the Cortex-M board, the
//! simulated board in `sim_hal`, host tests): poll the driver, decode what arrived, answer each
//! command, and flush what fits into the link. It never waits: at most [`RX_PER_STEP`] bytes are
//! taken per step and replies wait in a fixed queue for the link to take them.
//!
//! Retries are safe: the board remembers the last command other than `Status` and its reply for
//! [`DEDUPE_WINDOW_US`]; the same bytes again (the host retrying after a lost reply) get the
//! remembered reply, so a lost `Ack` never fires a second pulse.

use crate::Micros;
use crate::driver::{PulseDriver, Refused};
use crate::frame::{FrameDecoder, FrameQueue, encode_frame};
use crate::io::{ByteLink, PowerStage};
use crate::message::{Command, MessageBytes, Reply, flags};

/// Bytes taken from the link per step, at most (ours: four frames' worth, more than 115 200
/// baud brings in the 1 ms a slow step may take).
pub const RX_PER_STEP: usize = 48;

/// Bytes of replies waiting for the link (ours: two status answers of four 12-byte frames, plus
/// room; a frame that does not fit is dropped whole and counted).
pub const TX_QUEUE: usize = 128;

/// How long a command is remembered for retries, µs (ours: longer than the host's three 50 ms
/// tries; shorter than the host takes to wrap its sequence number at its 20 Hz status rate).
pub const DEDUPE_WINDOW_US: Micros = 1_000_000;

/// The firmware: the pulse driver, its link, and the framing between them.
#[derive(Debug)]
pub struct Firmware<P, L> {
    driver: PulseDriver<P>,
    link: L,
    decoder: FrameDecoder,
    tx: FrameQueue<TX_QUEUE>,
    bad_frames: u16,
    remembered: Option<(MessageBytes, Reply, Micros)>,
}

impl<P: PowerStage, L: ByteLink> Firmware<P, L> {
    /// The firmware of `driver` speaking over `link`.
    pub fn new(driver: PulseDriver<P>, link: L) -> Self {
        Self {
            driver,
            link,
            decoder: FrameDecoder::new(),
            tx: FrameQueue::new(),
            bad_frames: 0,
            remembered: None,
        }
    }

    /// One pass of the main loop at `now`.
    pub fn step(&mut self, now: Micros) {
        self.driver.poll(now);
        let mut buf = [0u8; RX_PER_STEP];
        let mut messages = heapless::Vec::<_, { RX_PER_STEP / 4 }>::new();
        let mut bad = 0u16;
        let read = self
            .decoder
            .read_from(&mut self.link, &mut buf, |r| match r {
                // At most one message per four bytes arrives in one read: there is room.
                Ok(m) => {
                    let _ = messages.push(m);
                }
                Err(_) => bad += 1,
            });
        // An overrun loses bytes mid-frame; the CRC drops that frame. Count the overrun once.
        bad += u16::from(read.is_err());
        self.bad_frames = self.bad_frames.saturating_add(bad);
        for m in &messages {
            self.on_message(m, now);
        }
        // A link that fails to write loses replies; the host's retries and status requests
        // recover from that, so there is nothing more to do here.
        let _ = self.tx.flush(&mut self.link);
    }

    fn on_message(&mut self, m: &MessageBytes, now: Micros) {
        let cmd = match Command::decode(m) {
            Ok(c) => c,
            Err(_) => {
                let r = Reply::Nack {
                    seq: m.get(1).copied().unwrap_or(0),
                    command: m.first().copied().unwrap_or(0),
                    reason: crate::Refusal::BadCommand,
                    detail: m.len() as u8,
                };
                self.queue(&r);
                return;
            }
        };
        if let Command::Status { seq } = cmd {
            for r in self.telemetry(seq) {
                self.queue(&r);
            }
            return;
        }
        if let Some((bytes, reply, at)) = &self.remembered
            && bytes == m
            && now.saturating_sub(*at) <= DEDUPE_WINDOW_US
        {
            let reply = *reply;
            self.queue(&reply);
            return;
        }
        let reply = self.execute(cmd, now);
        self.remembered = Some((m.clone(), reply, now));
        self.queue(&reply);
    }

    fn execute(&mut self, cmd: Command, now: Micros) -> Reply {
        let (seq, command) = (cmd.seq(), cmd.kind());
        let d = &mut self.driver;
        let result: Result<Option<Reply>, Refused> = match cmd {
            Command::Status { .. } => Ok(None),
            Command::SetCharging { on, .. } => d.set_charging(on, now).map(|_| None),
            Command::Pulse { polarity, .. } => d.pulse(polarity, now).map(|_| None),
            Command::ClearFaults { .. } => d.clear_faults(now).map(|_| None),
            Command::SetParam { param, value, .. } => d.set_param(param, value).map(|_| None),
            Command::GetParam { param, .. } => d
                .get_param(param)
                .map(|value| Some(Reply::ParamValue { seq, param, value })),
        };
        match result {
            Ok(Some(r)) => r,
            Ok(None) => Reply::Ack { seq, command },
            Err(e) => Reply::Nack {
                seq,
                command,
                reason: e.reason,
                detail: e.detail,
            },
        }
    }

    /// The four telemetry messages that answer a `Status` request.
    pub fn telemetry(&self, seq: u8) -> [Reply; 4] {
        let d = &self.driver;
        let sat16 = |v: u64| u16::try_from(v).unwrap_or(u16::MAX);
        let mut f = 0;
        for (on, bit) in [
            (d.is_pulsing(), flags::PULSING),
            (d.charge_requested(), flags::CHARGE_ENABLED),
            (d.is_ready(), flags::READY),
            (d.charger_on(), flags::CHARGER_ON),
        ] {
            if on {
                f |= bit;
            }
        }
        let last = d.last_pulse();
        [
            Reply::Status {
                seq,
                magnet: d.magnet(),
                flags: f,
                faults: d.faults(),
                capacitor_mv: sat16(u64::from(d.capacitor_mv())),
                last_refusal: d.last_refusal().map_or(0, |r| r as u8),
            },
            Reply::Energy {
                seq,
                total_mj: u32::try_from(d.energy_uj() / 1_000).unwrap_or(u32::MAX),
                last_mj: sat16(last.energy_uj / 1_000),
            },
            Reply::Counters {
                seq,
                pulses: d.pulse_count(),
                bad_frames: self.bad_frames,
            },
            Reply::LastPulse {
                seq,
                width_us: sat16(last.width_us),
                peak_10ma: sat16(u64::from(last.peak_ma / 10)),
                heat_permille: d.heat_permille(),
            },
        ]
    }

    fn queue(&mut self, reply: &Reply) {
        self.tx.push(&encode_frame(&reply.encode()));
    }

    /// The pulse driver.
    pub fn driver(&self) -> &PulseDriver<P> {
        &self.driver
    }

    /// The pulse driver, mutable (simulations reach the power stage through it).
    pub fn driver_mut(&mut self) -> &mut PulseDriver<P> {
        &mut self.driver
    }

    /// The link, mutable.
    pub fn link_mut(&mut self) -> &mut L {
        &mut self.link
    }

    /// Frames that arrived damaged since power-up (saturating).
    pub fn bad_frames(&self) -> u16 {
        self.bad_frames
    }

    /// Reply frames dropped because the link did not take them in time.
    pub fn tx_dropped(&self) -> u32 {
        self.tx.dropped()
    }
}
