//! The drivers, written once for every mission kind: how time passes around the one control
//! loop, and what a mission sees between its cycles.
//!
//! - Lock-step: the clock is the simulated world's; the world advances only when the loop sleeps,
//!   and not past a question to a planner until it has answered (or a wall-time wait ran out:
//!   then the world goes on without it, and waits resume once it answers again). Deterministic.
//! - Real time (paced or hardware in the loop): the clock is real; nothing waits.
//!
//! A mission kind gives [`Hooks`]: what to do before each cycle (inject faults, publish map
//! updates, wait for a helper thread) and after it (metrics from ground truth, when to stop).

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use hal::Clock;
use hal::clock::{NANOS_PER_SEC, Nanos, nanos_to_secs};
use runtime::ControlLoop;
use runtime::ipc_ports::{IPC_PUBLISH, IpcInbound, IpcOutbound};
use tasks::AnyTask;

use crate::error::MissionError;

/// The loop every mission runs.
pub type Loop<C> = ControlLoop<C, AnyTask>;

/// The end of a lock-step phase that another phase follows on the same world (RCAMP's survey):
/// the robot stops, the answers to the last cycle are waited for, and the world advances to the
/// next deadline, as after any other cycle.
pub fn end_phase<C: Clock>(lp: &mut Loop<C>, hooks: &mut impl Hooks<C>, waiter: &mut Waiter) {
    lp.safe_state();
    waiter.replies(lp);
    hooks.after_replies(lp, waiter);
    lp.sleep();
}

/// Mission time between progress lines.
const PROGRESS_EVERY_NS: Nanos = 10 * NANOS_PER_SEC;

/// How time passes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pacing {
    /// Simulated time; between cycles the driver waits up to `reply_wait` of wall time for the
    /// answers to what a cycle asked.
    Lockstep {
        /// How long to wait for a planner's answer.
        reply_wait: Duration,
    },
    /// Real time: nothing waits.
    RealTime,
}

/// What a hook says after a cycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Go on.
    Continue,
    /// The run is over (the goal reached, or something the mission cannot go on without).
    Stop,
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOutcome {
    /// Cycles run.
    pub cycles: u64,
    /// A stop was asked for (SIGINT, SIGTERM) before the run was over.
    pub interrupted: bool,
    /// The mission's time limit ended it.
    pub timed_out: bool,
    /// The clock at the last cycle, ns.
    pub last_cycle_ns: Nanos,
    /// Wall time, s.
    pub wall_time_s: f64,
}

/// Waits between lock-step cycles for what the loop asked; does nothing in real time.
pub struct Waiter {
    reply_wait: Option<Duration>,
    responsive: bool,
}

impl Waiter {
    /// A waiter for `pacing`.
    pub fn new(pacing: Pacing) -> Self {
        Self {
            reply_wait: match pacing {
                Pacing::Lockstep { reply_wait } => Some(reply_wait),
                Pacing::RealTime => None,
            },
            responsive: true,
        }
    }

    /// Whether the planners answered the last waits (after a timeout the world goes on alone
    /// until one of them answers again).
    pub fn responsive(&self) -> bool {
        self.responsive
    }

    /// Waits again from now on (a planner was restarted and answered its handshake).
    pub fn set_responsive(&mut self, r: bool) {
        self.responsive = r;
    }

    /// Waits for the answers to the requests the last cycle published (a plan for a plan
    /// request, a pong for a ping).
    pub fn replies<C: Clock>(&mut self, lp: &mut Loop<C>) {
        let Some(timeout) = self.reply_wait.filter(|_| self.responsive) else {
            return;
        };
        let Some(sent) = lp
            .endpoint::<IpcOutbound>(IPC_PUBLISH)
            .map(|o| heapless_copy(o.sent_requests()))
        else {
            return;
        };
        if sent.is_empty() {
            return;
        }
        let ok = wait(lp, timeout, |inbound| {
            sent.iter().all(|r| {
                inbound
                    .seen(r.replied_by)
                    .is_some_and(|s| s.answered >= r.id)
            })
        });
        if !ok {
            log::warn!("a planner did not answer within {timeout:?}: the world goes on without it");
            self.responsive = false;
        }
    }

    /// Waits until service `service` has acknowledged at least `n` (a planner that has taken a
    /// map update or a radio sample in).
    pub fn acknowledged<C: Clock>(&mut self, lp: &mut Loop<C>, service: &str, n: u64) {
        let Some(timeout) = self.reply_wait.filter(|_| self.responsive) else {
            return;
        };
        let ok = wait(lp, timeout, |inbound| {
            inbound.seen(service).is_some_and(|s| s.acknowledged >= n)
        });
        if !ok {
            log::warn!("a planner did not acknowledge within {timeout:?}: the world goes on");
            self.responsive = false;
        }
    }
}

fn heapless_copy(s: &[runtime::ipc_ports::SentRequest]) -> Vec<runtime::ipc_ports::SentRequest> {
    s.to_vec()
}

/// Polls the loop's subscriptions until `done` holds or `timeout` of wall time passes.
fn wait<C: Clock>(lp: &mut Loop<C>, timeout: Duration, done: impl Fn(&IpcInbound) -> bool) -> bool {
    let start = Instant::now();
    loop {
        let Some(inbound) = lp.endpoint::<IpcInbound>(settings::graph::IPC_PRODUCER) else {
            return true;
        };
        inbound.poll();
        if done(inbound) {
            return true;
        }
        if start.elapsed() >= timeout {
            return false;
        }
        std::thread::sleep(Duration::from_micros(20));
    }
}

/// A mission kind's part in a run.
pub trait Hooks<C: Clock> {
    /// Before each cycle (in lock-step the world is frozen here): fault injection, map updates,
    /// waiting for a helper thread.
    fn before_cycle(
        &mut self,
        _lp: &mut Loop<C>,
        _waiter: &mut Waiter,
    ) -> Result<(), MissionError> {
        Ok(())
    }

    /// After each cycle, with the world where the cycle read it: metrics, and whether to stop.
    fn after_cycle(&mut self, lp: &mut Loop<C>, waiter: &mut Waiter) -> Flow;

    /// After the replies were waited for (lock-step): more to wait for (RCAMP's radio samples).
    fn after_replies(&mut self, _lp: &mut Loop<C>, _waiter: &mut Waiter) {}

    /// One progress line, every ten seconds of mission time.
    fn progress(&self, _lp: &Loop<C>) -> Option<String> {
        None
    }
}

/// Runs `lp` until the hooks stop it, a cycle starts at or after `until_ns` on the loop's clock
/// (the mission's time limit), or `stop` is set. `t0_ns` is the mission's start on that clock
/// (0 in lock-step), for progress lines.
pub fn drive<C: Clock>(
    lp: &mut Loop<C>,
    hooks: &mut impl Hooks<C>,
    waiter: &mut Waiter,
    t0_ns: Nanos,
    until_ns: Nanos,
    stop: &AtomicBool,
) -> Result<RunOutcome, MissionError> {
    let wall = Instant::now();
    lp.set_time_origin(t0_ns);
    let mut next_progress = t0_ns.saturating_add(PROGRESS_EVERY_NS);
    let mut outcome = RunOutcome {
        cycles: 0,
        interrupted: false,
        timed_out: false,
        last_cycle_ns: lp.clock().now(),
        wall_time_s: 0.0,
    };
    loop {
        if stop.load(Ordering::Relaxed) {
            outcome.interrupted = true;
            break;
        }
        hooks.before_cycle(lp, waiter)?;
        lp.wait_for_record_room();
        lp.between_cycles();
        let now = lp.clock().now();
        lp.cycle();
        outcome.cycles += 1;
        outcome.last_cycle_ns = now;
        let flow = hooks.after_cycle(lp, waiter);
        lp.log_events();
        if flow == Flow::Stop {
            break;
        }
        if now >= until_ns {
            outcome.timed_out = true;
            break;
        }
        if now >= next_progress {
            next_progress += PROGRESS_EVERY_NS;
            if let Some(line) = hooks.progress(lp) {
                log::info!("t={:.0}s {line}", nanos_to_secs(now.saturating_sub(t0_ns)));
            }
        }
        waiter.replies(lp);
        hooks.after_replies(lp, waiter);
        lp.sleep();
    }
    outcome.wall_time_s = wall.elapsed().as_secs_f64();
    Ok(outcome)
}
