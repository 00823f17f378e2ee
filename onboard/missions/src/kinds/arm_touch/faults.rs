//! The scripted faults of an `arm_touch` run, injected into the simulated arm between cycles,
//! and what became of each: when the guard named it, how many cycles later the touch task was
//! in its safe state, and when the arm pushed again.

use hal::clock::{nanos_to_secs, secs_to_nanos};
use ipc::{SafeReason, SafeReasons};
use serde::Serialize;
use settings::arm_touch::{FaultWindow, TouchFaults};
use sim_hal::arm::ArmLockstep;
use tasks::arm::TouchPhase;

/// The faults, in a fixed order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    JointSilent,
    SensorSilent,
    Corrupt,
}

impl Kind {
    const fn name(self) -> &'static str {
        match self {
            Self::JointSilent => "joint heartbeat loss",
            Self::SensorSilent => "force sensor silent",
            Self::Corrupt => "corrupted frames on the arm bus",
        }
    }

    const fn reason(self) -> SafeReason {
        match self {
            Self::JointSilent => SafeReason::ArmJointLost,
            Self::SensorSilent => SafeReason::ForceSensorLost,
            Self::Corrupt => SafeReason::ArmBusErrors,
        }
    }
}

fn windows(f: &TouchFaults) -> Vec<(Kind, FaultWindow)> {
    [
        (Kind::JointSilent, f.joint_silent),
        (Kind::SensorSilent, f.sensor_silent),
        (Kind::Corrupt, f.corrupt),
    ]
    .into_iter()
    .filter_map(|(k, w)| w.map(|w| (k, w)))
    .collect()
}

/// Applies the windows to the world.
pub struct FaultScript {
    windows: Vec<(Kind, FaultWindow, bool)>,
    joint: usize,
    probability: f64,
}

impl FaultScript {
    /// The script of `f`.
    pub fn new(f: &TouchFaults) -> Self {
        Self {
            windows: windows(f).into_iter().map(|(k, w)| (k, w, false)).collect(),
            joint: f.silent_joint,
            probability: f.corrupt_probability,
        }
    }

    /// Starts and ends the faults whose window begins or ends by `now`.
    pub fn apply(&mut self, world: &ArmLockstep, now: u64, tracker: &mut FaultTracker, cycle: u64) {
        for (kind, w, on) in &mut self.windows {
            let active = now >= secs_to_nanos(w.from_s) && now < secs_to_nanos(w.until_s);
            if active == *on {
                continue;
            }
            *on = active;
            let (joint, p) = (self.joint, self.probability);
            world.with((), |wd| match kind {
                Kind::JointSilent => wd.set_joint_frozen(joint, active),
                Kind::SensorSilent => wd.set_sensor_silent(active),
                Kind::Corrupt => wd.set_corrupt_probability(if active { p } else { 0.0 }),
            });
            if active {
                tracker.injected(*kind, cycle, now);
            }
        }
    }
}

/// What became of one fault.
#[derive(Debug, Clone, Serialize)]
pub struct FaultFigure {
    /// The fault.
    pub fault: &'static str,
    /// The safe-state reason that names it.
    pub reason: &'static str,
    /// Injected at, s.
    pub injected_at_s: f64,
    /// The guard named it at, s (`None`: never detected).
    pub detected_at_s: Option<f64>,
    /// Cycles from injection to detection.
    pub detection_cycles: Option<u64>,
    /// Cycles from detection to the touch task's safe state (0: the same cycle).
    pub cycles_to_safe: Option<u64>,
    /// The arm pushed again (in contact, holding the force) at, s.
    pub recovered_at_s: Option<f64>,
    /// Cycles the reason held.
    pub cycles_flagged: u64,
}

struct Tracked {
    kind: Kind,
    injected_cycle: u64,
    injected_ns: u64,
    detected: Option<(u64, u64)>,
    safe_cycle: Option<u64>,
    recovered_ns: Option<u64>,
    flagged: u64,
}

/// Watches the guard and the touch task after each injection.
pub struct FaultTracker {
    tracked: Vec<Tracked>,
}

impl FaultTracker {
    /// A tracker for the faults of `f`.
    pub fn new(_f: &TouchFaults) -> Self {
        Self {
            tracked: Vec::new(),
        }
    }

    fn injected(&mut self, kind: Kind, cycle: u64, now: u64) {
        self.tracked.push(Tracked {
            kind,
            injected_cycle: cycle,
            injected_ns: now,
            detected: None,
            safe_cycle: None,
            recovered_ns: None,
            flagged: 0,
        });
    }

    /// One cycle's guard reasons and touch phase.
    pub fn observe(&mut self, cycle: u64, now: u64, reasons: SafeReasons, phase: TouchPhase) {
        for t in &mut self.tracked {
            let flagged = reasons.contains(t.kind.reason());
            if flagged {
                t.flagged += 1;
                t.detected.get_or_insert((cycle, now));
            }
            if t.detected.is_some() && t.safe_cycle.is_none() && phase == TouchPhase::Hold {
                t.safe_cycle = Some(cycle);
            }
            if t.safe_cycle.is_some() && t.recovered_ns.is_none() && phase == TouchPhase::Force {
                t.recovered_ns = Some(now);
            }
        }
    }

    /// The figures.
    pub fn finish(self) -> Vec<FaultFigure> {
        self.tracked
            .into_iter()
            .map(|t| FaultFigure {
                fault: t.kind.name(),
                reason: t.kind.reason().name(),
                injected_at_s: nanos_to_secs(t.injected_ns),
                detected_at_s: t.detected.map(|(_, ns)| nanos_to_secs(ns)),
                detection_cycles: t.detected.map(|(c, _)| c - t.injected_cycle),
                cycles_to_safe: t
                    .detected
                    .zip(t.safe_cycle)
                    .map(|((d, _), s)| s.saturating_sub(d)),
                recovered_at_s: t.recovered_ns.map(nanos_to_secs),
                cycles_flagged: t.flagged,
            })
            .collect()
    }
}
