//! The EPM pulse-driver board: `hal::epm::EpmDriver` over the board's protocol
//! (`firmware/epm/PROTOCOL.md`), on any `epm_firmware::ByteLink`.
//!
//! On the robot the link is the board's UART through a serial port ([`serial::SerialPort`]);
//! in simulation it is `sim_hal::epm::SimEpmLink`, the simulated board's line, so this same code
//! runs in both. Everything happens inside the control cycle without blocking or allocating:
//!
//! - [`EpmLink::read_status`] reads what has arrived (non-blocking), matches replies to what
//!   was sent by sequence number, retries a command whose reply did not come within
//!   [`EpmLinkConfig::reply_timeout_ns`] (the same bytes: the board answers a retry from memory
//!   and never fires twice), asks for status every [`EpmLinkConfig::status_period_ns`], and
//!   returns the newest complete status, stale when older than [`EpmLinkConfig::max_age_ns`];
//! - [`EpmLink::request`] sends a pulse at once, or refuses `Busy` while an earlier command
//!   waits for its reply or the board reports a pulse on; the board's refusal (not charged, too
//!   soon, duty, a fault) comes back in [`hal::epm::EpmStatus::last_refusal`] and is logged.
//!
//! Lifecycle: `activate` enables the board's charger (unless configured not to) and starts the
//! status requests; `deactivate` disables the charger; `safe_state` keeps the magnet as it is
//! and sends nothing more (a pulse not yet sent is dropped) until the next `activate`.

pub mod serial;
pub mod telemetry;

use epm_firmware::frame::{FrameDecoder, FrameQueue, encode_frame};
use epm_firmware::{ByteLink, Command, LinkError, Param, Polarity, Reply};
use hal::epm::{EpmCommand, EpmDriver, EpmState, EpmStatus};
use hal::{ErrorKind, Nanos, Reading};

pub use serial::{SerialError, SerialPort};
pub use telemetry::BoardStatus;

const MS: Nanos = 1_000_000;

/// The driver's timing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EpmLinkConfig {
    /// How often to ask for status, ns. Default 50 ms (ours: 20 Hz, the grip check's rate; 54
    /// bytes a request at 115 200 baud, 5 % of the line).
    pub status_period_ns: Nanos,
    /// How long to wait for a reply before sending again, ns. Default 50 ms (ours: a reply
    /// takes under 6 ms at 115 200 baud, the board's pass included).
    pub reply_timeout_ns: Nanos,
    /// How many times a command is sent again before it counts as lost. Default 2.
    pub retries: u8,
    /// A status older than this is stale, ns. Default 250 ms (ours: five status periods).
    pub max_age_ns: Nanos,
    /// Whether `activate` enables the charger. Default true.
    pub charge_on_activate: bool,
}

impl Default for EpmLinkConfig {
    fn default() -> Self {
        Self {
            status_period_ns: 50 * MS,
            reply_timeout_ns: 50 * MS,
            retries: 2,
            max_age_ns: 250 * MS,
            charge_on_activate: true,
        }
    }
}

/// What the link has seen, for logs and telemetry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LinkStats {
    /// Frames that arrived damaged here (COBS, CRC, length) or replies that do not decode.
    pub bad_frames: u32,
    /// Commands sent again after a reply did not come.
    pub retries: u32,
    /// Commands and status requests given up on.
    pub timeouts: u32,
    /// Commands the board refused.
    pub refusals: u32,
    /// Replies that answer nothing outstanding (late, duplicated).
    pub unexpected: u32,
}

#[derive(Debug, Clone, Copy)]
struct Pending {
    cmd: Command,
    sent_at: Nanos,
    tries: u8,
}

/// Bytes of commands waiting for the link (ours: room for several 7-byte command frames and a
/// status request; the tty's own buffer takes them at once unless the port is stuck).
const TX_QUEUE: usize = 64;

/// The EPM board over a byte link.
#[derive(Debug)]
pub struct EpmLink<L> {
    link: L,
    config: EpmLinkConfig,
    decoder: FrameDecoder,
    tx: FrameQueue<TX_QUEUE>,
    seq: u8,
    pending: Option<Pending>,
    status_request: Option<(telemetry::Snapshot, Nanos)>,
    next_status_at: Nanos,
    latest: Option<(BoardStatus, Nanos)>,
    last_reply: Option<Reply>,
    link_error: Option<ErrorKind>,
    held: bool,
    stats: LinkStats,
}

fn kind(e: LinkError) -> ErrorKind {
    match e {
        LinkError::Disconnected => ErrorKind::Disconnected,
        LinkError::Overrun => ErrorKind::InvalidData,
        LinkError::Other => ErrorKind::Other,
    }
}

impl<L: ByteLink> EpmLink<L> {
    /// The driver over `link` (already open). It sends nothing before `activate`.
    pub fn new(link: L, config: EpmLinkConfig) -> Self {
        Self {
            link,
            config,
            decoder: FrameDecoder::new(),
            tx: FrameQueue::new(),
            seq: 0,
            pending: None,
            status_request: None,
            next_status_at: 0,
            latest: None,
            last_reply: None,
            link_error: None,
            held: true,
            stats: LinkStats::default(),
        }
    }

    /// Enables or disables the board's charger.
    pub fn set_charging(&mut self, on: bool, now: Nanos) -> Result<(), ErrorKind> {
        self.command(|seq| Command::SetCharging { seq, on }, now)
    }

    /// Asks the board to clear its latched faults (it refuses while a cause is present).
    pub fn clear_faults(&mut self, now: Nanos) -> Result<(), ErrorKind> {
        self.command(|seq| Command::ClearFaults { seq }, now)
    }

    /// Sets a board parameter; the board validates it (see `epm_firmware::Config`).
    pub fn set_param(&mut self, param: Param, value: u32, now: Nanos) -> Result<(), ErrorKind> {
        self.command(
            |seq| Command::SetParam {
                seq,
                param: param as u8,
                value,
            },
            now,
        )
    }

    /// Asks for a board parameter; the answer arrives as [`EpmLink::last_reply`].
    pub fn get_param(&mut self, param: Param, now: Nanos) -> Result<(), ErrorKind> {
        self.command(
            |seq| Command::GetParam {
                seq,
                param: param as u8,
            },
            now,
        )
    }

    /// The newest complete status with the board's details, and when it arrived.
    pub fn board(&self) -> Option<(&BoardStatus, Nanos)> {
        self.latest.as_ref().map(|(b, t)| (b, *t))
    }

    /// The last answer to a command (ack, refusal or parameter value).
    pub fn last_reply(&self) -> Option<Reply> {
        self.last_reply
    }

    /// True while a command waits for its reply.
    pub fn is_waiting(&self) -> bool {
        self.pending.is_some()
    }

    /// What the link has seen.
    pub fn stats(&self) -> LinkStats {
        self.stats
    }

    /// The link.
    pub fn link_mut(&mut self) -> &mut L {
        &mut self.link
    }

    fn next_seq(&mut self) -> u8 {
        self.seq = self.seq.wrapping_add(1);
        self.seq
    }

    /// Sends a command that waits for its ack; one at a time.
    fn command(&mut self, make: impl FnOnce(u8) -> Command, now: Nanos) -> Result<(), ErrorKind> {
        if self.held {
            return Err(ErrorKind::NotSupported);
        }
        if self.pending.is_some() {
            return Err(ErrorKind::Busy);
        }
        let cmd = make(self.next_seq());
        self.send(&cmd)?;
        self.pending = Some(Pending {
            cmd,
            sent_at: now,
            tries: 1,
        });
        Ok(())
    }

    fn send(&mut self, cmd: &Command) -> Result<(), ErrorKind> {
        if !self.tx.push(&encode_frame(&cmd.encode())) {
            return Err(ErrorKind::Busy);
        }
        self.tx.flush(&mut self.link).map_err(kind)
    }

    /// The link's work of one cycle: flush, read, match replies, retry, ask for status.
    fn poll(&mut self, now: Nanos) {
        if let Err(e) = self.tx.flush(&mut self.link) {
            self.link_failed(kind(e));
        }
        let mut buf = [0u8; 64];
        // Bounded: a cycle reads at most four buffers (a status answer is 48 bytes).
        for _ in 0..4 {
            let mut replies = heapless::Vec::<Reply, 16>::new();
            let mut bad = 0;
            let read = self.decoder.read_from(&mut self.link, &mut buf, |r| {
                match r.ok().and_then(|m| Reply::decode(&m).ok()) {
                    Some(reply) => {
                        let _ = replies.push(reply);
                    }
                    None => bad += 1,
                }
            });
            self.stats.bad_frames += bad;
            for r in replies {
                self.on_reply(r, now);
            }
            match read {
                Ok(0) => break,
                Ok(_) => self.link_error = None,
                Err(LinkError::Overrun) => self.stats.bad_frames += 1,
                Err(e) => {
                    self.link_failed(kind(e));
                    break;
                }
            }
        }
        if self.held {
            return;
        }
        self.retry_or_give_up(now);
        if let Some((_, sent)) = self.status_request
            && now.saturating_sub(sent) > self.config.reply_timeout_ns
        {
            self.stats.timeouts += 1;
            self.status_request = None;
        }
        if self.status_request.is_none() && now >= self.next_status_at {
            let seq = self.next_seq();
            if self.send(&Command::Status { seq }).is_ok() {
                self.status_request = Some((telemetry::Snapshot::start(seq), now));
            }
            self.next_status_at = now + self.config.status_period_ns;
        }
    }

    fn retry_or_give_up(&mut self, now: Nanos) {
        let Some(p) = self.pending else { return };
        if now.saturating_sub(p.sent_at) <= self.config.reply_timeout_ns {
            return;
        }
        if p.tries > self.config.retries {
            log::warn!(
                "epm: no reply to {:?} after {} tries; given up",
                p.cmd,
                p.tries
            );
            self.stats.timeouts += 1;
            self.pending = None;
            return;
        }
        self.stats.retries += 1;
        // The same bytes (same sequence number): the board answers a retry from memory.
        let _ = self.send(&p.cmd);
        self.pending = Some(Pending {
            sent_at: now,
            tries: p.tries + 1,
            ..p
        });
    }

    fn on_reply(&mut self, r: Reply, now: Nanos) {
        if let Some((snapshot, _)) = self.status_request.as_mut() {
            match snapshot.take(r) {
                Ok(Some(b)) => {
                    if b.status.state == EpmState::Pulsing {
                        // A pulse lasts milliseconds: ask again next cycle for its outcome.
                        self.next_status_at = now;
                    }
                    self.latest = Some((b, now));
                    self.status_request = None;
                    return;
                }
                Ok(None) => return,
                Err(_) => {}
            }
        }
        let answers = matches!(
            r,
            Reply::Ack { .. } | Reply::Nack { .. } | Reply::ParamValue { .. }
        );
        match self.pending {
            Some(p) if answers && p.cmd.seq() == r.seq() => {
                self.pending = None;
                self.last_reply = Some(r);
                match r {
                    Reply::Nack { reason, detail, .. } => {
                        self.stats.refusals += 1;
                        log::warn!("epm: {:?} refused: {reason:?} (detail {detail})", p.cmd);
                    }
                    Reply::Ack { .. } if matches!(p.cmd, Command::Pulse { .. }) => {
                        // Ask at once, not a status period later, so the new magnet state
                        // shows within a cycle or two.
                        self.next_status_at = now;
                    }
                    _ => {}
                }
            }
            _ => self.stats.unexpected += 1,
        }
    }

    fn link_failed(&mut self, e: ErrorKind) {
        if self.link_error != Some(e) {
            log::warn!("epm: link failed ({e}); readings fail until it answers again");
        }
        self.link_error = Some(e);
    }
}

impl<L: ByteLink> hal::Device for EpmLink<L> {
    type Error = ErrorKind;

    /// Starts the status requests and, unless configured not to, enables the charger.
    fn activate(&mut self, now: Nanos) -> Result<(), ErrorKind> {
        self.held = false;
        self.next_status_at = now;
        if self.config.charge_on_activate {
            self.set_charging(true, now)?;
        }
        Ok(())
    }

    /// Disables the charger (without waiting for the ack); then sends nothing more.
    fn deactivate(&mut self, now: Nanos) -> Result<(), ErrorKind> {
        self.pending = None;
        let r = if self.held {
            Ok(())
        } else {
            self.set_charging(false, now)
        };
        self.held = true;
        r
    }

    /// Keeps the magnet as it is: drops what has not been sent and sends nothing more.
    fn safe_state(&mut self, _now: Nanos) -> Result<(), ErrorKind> {
        self.tx.clear();
        self.pending = None;
        self.status_request = None;
        self.held = true;
        Ok(())
    }
}

impl<L: ByteLink> EpmDriver for EpmLink<L> {
    fn request(&mut self, cmd: EpmCommand, now: Nanos) -> Result<(), ErrorKind> {
        let pulsing = self.latest.as_ref().is_some_and(|(b, t)| {
            b.status.state == EpmState::Pulsing && now.saturating_sub(*t) <= self.config.max_age_ns
        });
        if pulsing {
            return Err(ErrorKind::Busy);
        }
        let polarity = match cmd {
            EpmCommand::Magnetize => Polarity::Magnetize,
            EpmCommand::Demagnetize => Polarity::Demagnetize,
        };
        self.command(|seq| Command::Pulse { seq, polarity }, now)
    }

    fn read_status(&mut self, now: Nanos) -> Reading<EpmStatus> {
        self.poll(now);
        let last = self.latest.as_ref().map(|(b, t)| (b.status, *t));
        match (self.link_error, last) {
            (Some(e), last) => {
                Reading::failed(last.map_or_else(EpmStatus::default, |l| l.0), e, now)
            }
            (None, None) => Reading::failed(EpmStatus::default(), ErrorKind::Timeout, now),
            (None, Some((s, t))) => Reading::fresh(s, t).aged(now, self.config.max_age_ns),
        }
    }
}
