//! The serve skeleton every planner process runs: poll the service, sleep when it was idle, stop
//! when asked.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Idle poll period while work came lately: short enough that a lock-step run waiting on a
/// planner loses little wall time.
pub const IDLE_SLEEP: Duration = Duration::from_micros(50);

/// Idle poll period once nothing came for [`BACK_OFF_AFTER`] polls. Polling every 50 µs for
/// good costs 20 000 wake-ups a second, and on the robot computer (or a VM) each one is a timer
/// interrupt that can delay the control loop's wake-up: measured beside `cyclictest`, it raised
/// cyclictest's own p99.9 from about 40 µs to 1 ms. A real-time loop asks at most every
/// period, so a 1 ms poll while idle costs it at most one period of planning latency.
pub const IDLE_SLEEP_LONG: Duration = Duration::from_millis(1);

/// Idle polls (about 1 ms of idleness at [`IDLE_SLEEP`]) before the poll slows down.
pub const BACK_OFF_AFTER: u32 = 20;

/// A planner service: its open endpoints and the state it answers from.
pub trait Service {
    /// Takes in and answers everything that has arrived (inputs, requests, pings), in the order
    /// the service's protocol needs; true when there was anything (busy), false when idle.
    fn poll(&mut self) -> bool;
}

/// Polls `service` until `stop` is set, sleeping after every idle poll: [`IDLE_SLEEP`] while
/// work came lately, [`IDLE_SLEEP_LONG`] once it has been idle for a while.
pub fn serve(service: &mut impl Service, stop: &AtomicBool) {
    let mut idle = 0u32;
    while !stop.load(Ordering::Relaxed) {
        if service.poll() {
            idle = 0;
        } else {
            idle = idle.saturating_add(1);
            std::thread::sleep(idle_sleep(idle));
        }
    }
}

/// The sleep after the `idle`-th idle poll in a row.
pub fn idle_sleep(idle: u32) -> Duration {
    if idle > BACK_OFF_AFTER {
        IDLE_SLEEP_LONG
    } else {
        IDLE_SLEEP
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Busy for its first `busy` polls, then idle; sets the stop flag at poll `stop_at`.
    struct Fake<'a> {
        busy: u32,
        stop_at: u32,
        polls: u32,
        stop: &'a AtomicBool,
    }

    impl<'a> Fake<'a> {
        fn new(busy: u32, stop_at: u32, stop: &'a AtomicBool) -> Self {
            Self {
                busy,
                stop_at,
                polls: 0,
                stop,
            }
        }
    }

    impl Service for Fake<'_> {
        fn poll(&mut self) -> bool {
            self.polls += 1;
            if self.polls == self.stop_at {
                self.stop.store(true, Ordering::Relaxed);
            }
            self.polls <= self.busy
        }
    }

    #[test]
    fn idle_polls_slow_down_after_a_while() {
        assert_eq!(idle_sleep(1), IDLE_SLEEP);
        assert_eq!(idle_sleep(BACK_OFF_AFTER), IDLE_SLEEP);
        assert_eq!(idle_sleep(BACK_OFF_AFTER + 1), IDLE_SLEEP_LONG);
    }

    #[test]
    fn polls_while_busy_sleeps_when_idle_and_stops_on_the_flag() {
        let stop = AtomicBool::new(false);
        let mut fake = Fake::new(3, 8, &stop);
        let started = std::time::Instant::now();
        serve(&mut fake, &stop);
        // Three busy polls back to back, then idle ones until the flag: the loop stops right
        // after the poll that set it.
        assert_eq!(fake.polls, 8);
        // Five idle polls, each followed by a sleep.
        assert!(started.elapsed() >= 5 * IDLE_SLEEP);
    }

    #[test]
    fn a_set_flag_stops_before_the_first_poll() {
        let stop = AtomicBool::new(true);
        let mut fake = Fake::new(1, 0, &stop);
        serve(&mut fake, &stop);
        assert_eq!(fake.polls, 0);
    }
}
