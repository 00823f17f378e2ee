//! The report of a UGV mission: what `--json` prints, and the one-line human summary.

use runtime::stats::StatsSummary;
use serde::Serialize;

/// Safe-state bookkeeping over a run.
#[derive(Debug, Default, Clone, Serialize)]
pub struct SafeStateLog {
    /// Times the safe state was entered.
    pub entries: u64,
    /// Mission time spent in it, s.
    pub time_s: f64,
    /// Reasons seen (`ipc::SafeReason` bits, or-ed).
    pub reasons_seen: u32,
    /// The same by name.
    pub reasons: Vec<&'static str>,
    #[serde(skip)]
    last: u32,
}

impl SafeStateLog {
    /// Takes one cycle's safe-state bits (outside the cycle).
    pub fn observe(&mut self, reasons: u32, period_s: f64) {
        if reasons != 0 {
            if self.last == 0 {
                self.entries += 1;
            }
            self.time_s += period_s;
            if reasons & !self.reasons_seen != 0 {
                self.reasons_seen |= reasons;
                self.reasons = ipc::SafeReasons(self.reasons_seen)
                    .iter()
                    .map(ipc::SafeReason::name)
                    .collect();
            }
        }
        self.last = reasons;
    }
}

/// The figures of one mission run.
#[derive(Debug, Clone, Serialize)]
pub struct MissionReport {
    /// Every goal reached without collision within the time limit.
    pub success: bool,
    /// Mission name.
    pub mission: String,
    /// `sim` or `hil`.
    pub mode: &'static str,
    /// Seed.
    pub seed: u64,
    /// Cycles run.
    pub cycles: u64,
    /// Mission time, s.
    pub sim_time_s: f64,
    /// Wall time, s.
    pub wall_time_s: f64,
    /// Cycles that ended after their deadline.
    pub deadline_misses: u64,
    /// Most allocations in one cycle.
    pub alloc_per_cycle_max: u64,
    /// Every goal reached.
    pub reached_goal: bool,
    /// Goals reached.
    pub goals_reached: u32,
    /// Goals in the mission.
    pub goals_total: u32,
    /// Times the body touched an obstacle (ground truth; none: the world never reported).
    pub collisions: Option<u64>,
    /// Smallest distance from the body to an obstacle (ground truth), m; none when no obstacle
    /// was observed or the world never reported.
    pub min_clearance_m: Option<f64>,
    /// Distance driven (ground truth), m.
    pub path_length_m: Option<f64>,
    /// Mission time when the last goal was reached, s.
    pub time_to_goal_s: Option<f64>,
    /// Distance from the true position to the last goal at the end, m.
    pub final_goal_distance_m: Option<f64>,
    /// Safe-state entries and time.
    pub safe_state: SafeStateLog,
    /// Plans the controller received.
    pub plans_received: u64,
    /// Times the planner process was restarted (fault injection).
    pub planner_restarts: u32,
    /// A stop was asked for (SIGINT, SIGTERM) before the mission was over.
    pub interrupted: bool,
    /// The world process of a hardware-in-the-loop run was lost: when, and what was seen. The
    /// ground-truth figures are then its last report, or none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub world_lost: Option<WorldLoss>,
    /// Loop statistics.
    pub stats: StatsSummary,
    /// The record, when one was written.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub record: Option<RecordInfo>,
    /// The CANopen drive base's bus and faults, for a robot with one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub can: Option<crate::can_report::CanReport>,
}

/// What was recorded.
#[derive(Debug, Clone, Serialize)]
pub struct RecordInfo {
    /// File.
    pub path: String,
    /// Frames written.
    pub frames: u64,
    /// Frames dropped (a writer that fell behind; 0 in lock-step).
    pub dropped: u64,
    /// Sections (runs and phases) in the file.
    pub sections: u64,
}

impl MissionReport {
    /// Prints the report: a short summary on stderr, and the JSON line on stdout when asked.
    pub fn print(&self, json: bool) {
        let unknown = || "not observed".to_string();
        let world = self.world_lost.as_ref().map_or(String::new(), |w| {
            format!(
                " — WORLD LOST at {:.1} s ({}); ground truth {}",
                w.at_s,
                w.reason,
                w.last_truth_s
                    .map_or("never received".into(), |t| format!("as of {t:.1} s"))
            )
        });
        eprintln!(
            "{} {}: {}{} — goals {}/{}, collisions {}, min clearance {}, path {}, {:.1} s mission in {:.2} s wall, \
             {} cycles, {} deadline misses, {} allocations/cycle max, safe state {}x ({:.1} s: {}){world}",
            self.mode,
            self.mission,
            if self.success { "SUCCESS" } else { "FAILED" },
            if self.interrupted {
                " (interrupted)"
            } else {
                ""
            },
            self.goals_reached,
            self.goals_total,
            self.collisions.map_or_else(unknown, |c| c.to_string()),
            match (self.min_clearance_m, self.collisions) {
                (Some(c), _) => format!("{c:.2} m"),
                (None, Some(_)) => "none (no obstacle observed)".into(),
                (None, None) => unknown(),
            },
            self.path_length_m
                .map_or_else(unknown, |p| format!("{p:.1} m")),
            self.sim_time_s,
            self.wall_time_s,
            self.cycles,
            self.deadline_misses,
            self.alloc_per_cycle_max,
            self.safe_state.entries,
            self.safe_state.time_s,
            ipc::SafeReasons(self.safe_state.reasons_seen),
        );
        if let Some(c) = &self.can {
            eprintln!("{}", c.summary());
        }
        if json {
            match serde_json::to_string(self) {
                Ok(s) => println!("{s}"),
                Err(e) => eprintln!("error: report not serialisable: {e}"),
            }
        }
    }
}

/// Ground truth at the end of a run, from whichever world ran it.
#[derive(Debug, Clone, Copy)]
pub struct FinalTruth {
    /// True x, m.
    pub x_m: f64,
    /// True y, m.
    pub y_m: f64,
    /// Collisions.
    pub collisions: u64,
    /// Smallest clearance, m.
    pub min_clearance_m: f64,
    /// Distance driven, m.
    pub path_length_m: f64,
}

/// What a run observed besides the loop statistics and the truth.
#[derive(Debug, Clone)]
pub struct RunFacts {
    /// `sim` or `hil`.
    pub mode: &'static str,
    /// Mission time, s.
    pub sim_time_s: f64,
    /// Wall time, s.
    pub wall_time_s: f64,
    /// Every goal reached.
    pub reached_goal: bool,
    /// Goal index at the end.
    pub goals_reached: u32,
    /// When the last goal was reached, s.
    pub time_to_goal_s: Option<f64>,
    /// Safe-state log.
    pub safe_state: SafeStateLog,
    /// Plans received.
    pub plans_received: u64,
    /// Planner restarts.
    pub planner_restarts: u32,
    /// A stop was asked for before the mission was over.
    pub interrupted: bool,
    /// The world process was lost (hardware in the loop).
    pub world_lost: Option<WorldLoss>,
}

/// How the world process of a hardware-in-the-loop run was lost, in mission time.
#[derive(Debug, Clone, Serialize)]
pub struct WorldLoss {
    /// Mission time when the loss was seen, s.
    pub at_s: f64,
    /// What was seen: the process's exit, or its silence.
    pub reason: String,
    /// Mission time of the last ground truth received, s (none: never received).
    pub last_truth_s: Option<f64>,
}

impl MissionReport {
    /// Assembles the report of a finished run.
    pub fn new(
        mission: &settings::MissionConfig,
        facts: RunFacts,
        truth: Option<FinalTruth>,
        stats: StatsSummary,
        record: Option<RecordInfo>,
    ) -> Self {
        let goals_total = mission.goals.len() as u32;
        let final_goal_distance_m = truth.and_then(|t| {
            let g = mission.goals.last()?;
            Some((t.x_m - g.x).hypot(t.y_m - g.y))
        });
        Self {
            success: facts.reached_goal
                && truth.is_some_and(|t| t.collisions == 0)
                && !facts.interrupted
                && facts.world_lost.is_none(),
            mission: mission.name.clone(),
            mode: facts.mode,
            seed: mission.seed,
            cycles: stats.cycles,
            sim_time_s: facts.sim_time_s,
            wall_time_s: facts.wall_time_s,
            deadline_misses: stats.deadline_misses,
            alloc_per_cycle_max: stats.alloc_per_cycle_max,
            reached_goal: facts.reached_goal,
            goals_reached: facts.goals_reached.min(goals_total),
            goals_total,
            collisions: truth.map(|t| t.collisions),
            min_clearance_m: truth.map(|t| t.min_clearance_m).filter(|c| c.is_finite()),
            path_length_m: truth.map(|t| t.path_length_m),
            time_to_goal_s: facts.time_to_goal_s,
            final_goal_distance_m,
            safe_state: facts.safe_state,
            plans_received: facts.plans_received,
            planner_restarts: facts.planner_restarts,
            interrupted: facts.interrupted,
            world_lost: facts.world_lost,
            stats,
            record,
            can: None,
        }
    }
}

/// Prints `report` as one JSON line on stdout (the last line a `--json` run prints); a report
/// that cannot be written is said on stderr.
pub fn print_json_line(report: &impl Serialize) {
    match serde_json::to_string(report) {
        Ok(s) => println!("{s}"),
        Err(e) => eprintln!("the report could not be written: {e}"),
    }
}
