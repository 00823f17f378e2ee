//! Start-up of the tracked base: the CANopen network brought up and both drives to operation
//! enabled before the loop starts, on any clock (the Linux clock on the robot, the lock-step
//! clock in simulation). May block: start-up only.

use canopen::drive::{DrivePhase, DriveStatus};
use hal::base::{DriveBase, VelocityCommand};
use hal::can::{CanBus, CanController};
use hal::{Clock, Nanos};

use super::TrackedBase;

/// Why the base could not be brought up: the drive, by name, and what it was doing.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{track} track drive (node {node}): {reason}")]
pub struct BringUpError {
    /// "left" or "right".
    pub track: &'static str,
    /// Its node id.
    pub node: u8,
    /// What went wrong.
    pub reason: String,
}

impl<B: CanBus + CanController> TrackedBase<B> {
    /// Runs the base's cycle on `clock` (zero twist) until both drives are operation enabled or
    /// `timeout_ns` passes; the cycles taken. A drive whose bring-up fails is named.
    pub fn bring_up(
        &mut self,
        clock: &mut impl Clock,
        timeout_ns: Nanos,
    ) -> Result<u64, BringUpError> {
        let t0 = clock.now();
        let mut next = t0;
        let mut cycle = 0;
        loop {
            cycle += 1;
            let now = clock.now();
            self.read_odometry(now);
            let _ = self.command(VelocityCommand::STOP, now);
            if self.is_enabled() {
                // Faults of the bring-up are the bring-up's: the run starts clean.
                self.fault = None;
                self.report = Default::default();
                return Ok(cycle);
            }
            let failed = (0..2).find(|&k| self.status[k].phase == DrivePhase::Faulted);
            let late = now.saturating_sub(t0) > timeout_ns;
            if let Some(k) = failed.or(late.then(|| self.slowest())) {
                return Err(self.error(k, late && failed.is_none(), timeout_ns));
            }
            next += self.cfg.period_ns;
            clock.sleep_until(next);
        }
    }

    fn slowest(&self) -> usize {
        usize::from(self.status[0].is_enabled())
    }

    fn error(&self, k: usize, late: bool, timeout_ns: Nanos) -> BringUpError {
        let s: &DriveStatus = &self.status[k];
        let node = if k == 0 {
            self.cfg.left.node
        } else {
            self.cfg.right.node
        };
        let reason = match (late, s.fault) {
            (false, Some(f)) => format!("bring-up failed: {} ({f:?})", f.as_str()),
            _ => format!(
                "not operation enabled within {:.1} s (phase {:?}, state {:?})",
                timeout_ns as f64 * 1e-9,
                s.phase,
                s.state
            ),
        };
        BringUpError {
            track: if k == 0 { "left" } else { "right" },
            node: node.get(),
            reason,
        }
    }
}
