//! The page's commands into `ipc::OperatorCommand`s: refused when malformed, dropped while the
//! link is lost or over the command rate, clamped to [-1, 1], numbered from 1.

use std::time::Instant;

use ipc::teleop_messages::{OperatorCommand, control_mode};
use serde::Deserialize;

/// Burst of the rate limit, commands. Our choice: the page sends at the station's rate from a
/// browser timer whose ticks jitter by milliseconds; a bucket of two absorbs that (and the zero
/// command sent on release) while the long-run rate stays at most the configured one.
pub const RATE_BURST: f64 = 2.0;

/// A command as the page sends it (`{"type":"command","mode":"tank"|"flc",...}`).
#[derive(Debug, Clone, Deserialize)]
pub struct PageCommand {
    /// `"tank"` or `"flc"`.
    pub mode: String,
    /// Forward demand.
    pub forward: f64,
    /// Base yaw-rate demand.
    pub turn: f64,
    /// Camera pan-rate demand.
    pub pan: f64,
}

/// What became of one page command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    /// Publish this.
    Accepted(OperatorCommand),
    /// Over the command rate.
    DroppedRate,
    /// The link is lost: the robot would not get it, and a command queued now would move the
    /// robot on stale intent when the link comes back.
    DroppedLink,
    /// Malformed: unknown mode or a value that is not finite.
    Refused,
}

/// The rate limit and the sequence numbers, shared by every page of one station.
#[derive(Debug)]
pub struct CommandGate {
    rate_hz: f64,
    tokens: f64,
    last_refill: Option<Instant>,
    seq: u64,
}

impl CommandGate {
    /// A gate admitting at most `rate_hz` commands per second (with a burst of [`RATE_BURST`]).
    pub fn new(rate_hz: f64) -> Self {
        Self {
            rate_hz,
            tokens: RATE_BURST,
            last_refill: None,
            seq: 0,
        }
    }

    /// Judges `cmd`, received at `now` (wall clock `unix_ns`) while the link is `link_up`.
    pub fn admit(
        &mut self,
        cmd: &PageCommand,
        link_up: bool,
        now: Instant,
        unix_ns: u64,
    ) -> Outcome {
        let mode = match cmd.mode.as_str() {
            "tank" => control_mode::TANK,
            "flc" => control_mode::FREE_LOOK,
            _ => return Outcome::Refused,
        };
        if ![cmd.forward, cmd.turn, cmd.pan]
            .iter()
            .all(|v| v.is_finite())
        {
            return Outcome::Refused;
        }
        if !link_up {
            return Outcome::DroppedLink;
        }
        if let Some(last) = self.last_refill {
            let dt = now.saturating_duration_since(last).as_secs_f64();
            self.tokens = (self.tokens + dt * self.rate_hz).min(RATE_BURST);
        }
        self.last_refill = Some(now);
        if self.tokens < 1.0 {
            return Outcome::DroppedRate;
        }
        self.tokens -= 1.0;
        self.seq += 1;
        Outcome::Accepted(OperatorCommand {
            seq: self.seq,
            sent_unix_ns: unix_ns,
            mode,
            reserved: 0,
            forward: cmd.forward.clamp(-1.0, 1.0),
            turn: cmd.turn.clamp(-1.0, 1.0),
            pan: cmd.pan.clamp(-1.0, 1.0),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    fn cmd(mode: &str, forward: f64, turn: f64, pan: f64) -> PageCommand {
        PageCommand {
            mode: mode.into(),
            forward,
            turn,
            pan,
        }
    }

    #[test]
    fn commands_are_clamped_numbered_and_moded() {
        let mut g = CommandGate::new(20.0);
        let t = Instant::now();
        let Outcome::Accepted(a) = g.admit(&cmd("tank", 3.0, -0.5, -7.0), true, t, 5) else {
            panic!("refused");
        };
        assert_eq!(
            (a.seq, a.mode, a.forward, a.turn, a.pan),
            (1, 0, 1.0, -0.5, -1.0)
        );
        assert_eq!(a.sent_unix_ns, 5);
        assert!(a.is_valid());
        let later = t + Duration::from_millis(50);
        let Outcome::Accepted(b) = g.admit(&cmd("flc", 0.0, 0.0, 0.25), true, later, 6) else {
            panic!("refused");
        };
        assert_eq!((b.seq, b.mode), (2, control_mode::FREE_LOOK));
    }

    #[test]
    fn malformed_commands_are_refused_and_consume_nothing() {
        let mut g = CommandGate::new(20.0);
        let t = Instant::now();
        assert_eq!(
            g.admit(&cmd("walk", 0.0, 0.0, 0.0), true, t, 0),
            Outcome::Refused
        );
        assert_eq!(
            g.admit(&cmd("tank", f64::NAN, 0.0, 0.0), true, t, 0),
            Outcome::Refused
        );
        assert_eq!(
            g.admit(&cmd("tank", 0.0, f64::INFINITY, 0.0), false, t, 0),
            Outcome::Refused
        );
        assert_eq!(
            g.admit(&cmd("tank", 0.0, 0.0, 0.0), false, t, 0),
            Outcome::DroppedLink
        );
        let Outcome::Accepted(a) = g.admit(&cmd("tank", 0.0, 0.0, 0.0), true, t, 0) else {
            panic!("dropped");
        };
        assert_eq!(a.seq, 1);
    }

    #[test]
    fn the_rate_limit_admits_the_burst_then_the_rate() {
        let mut g = CommandGate::new(20.0);
        let t0 = Instant::now();
        // 1 kHz for 2 s: the burst plus 20 per second.
        let mut accepted = 0;
        let mut dropped = 0;
        for i in 0..2000u64 {
            match g.admit(
                &cmd("tank", 1.0, 0.0, 0.0),
                true,
                t0 + Duration::from_millis(i),
                0,
            ) {
                Outcome::Accepted(_) => accepted += 1,
                Outcome::DroppedRate => dropped += 1,
                o => panic!("{o:?}"),
            }
        }
        assert!((40..=42).contains(&accepted), "{accepted}");
        assert_eq!(accepted + dropped, 2000);
        // A page at the rate itself, jittering by ±10 ms, loses nothing.
        let mut g = CommandGate::new(20.0);
        for i in 0..200u64 {
            let jitter = if i % 2 == 0 { 10 } else { 0 };
            let now = t0 + Duration::from_millis(i * 50 + jitter);
            assert!(matches!(
                g.admit(&cmd("tank", 1.0, 0.0, 0.0), true, now, 0),
                Outcome::Accepted(_)
            ));
        }
    }
}
