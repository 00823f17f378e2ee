//! `onboard timing`: the real-time loop of a mission's robot at a given rate against `sim_hal`
//! (the world in this process, paced by the real clock; the planner in its own process), and its
//! statistics: wake-up jitter and compute time, per task and per cycle, deadline misses,
//! allocations per cycle.

use std::path::PathBuf;

use runtime::rt;
use runtime::stats::{Percentiles, TaskSummary};
use serde::Serialize;

use crate::error::MissionError;
use crate::kinds::ugv::{MissionFiles, paced_loop, start_astar};

/// What to time.
#[derive(Debug, Clone)]
pub struct TimingOptions {
    /// Loop rate, Hz.
    pub rate_hz: f64,
    /// How long, s.
    pub seconds: f64,
    /// The mission whose world and robot to use.
    pub mission: PathBuf,
    /// SCHED_FIFO, mlockall and the PM QoS latency request for the loop thread.
    pub realtime: bool,
    /// Pin the loop thread to this CPU.
    pub cpu: Option<usize>,
    /// Print one JSON object as the last line of stdout.
    pub json: bool,
}

/// What `--json` prints.
#[derive(Debug, Serialize)]
pub struct TimingReport {
    /// Loop rate, Hz.
    pub rate_hz: f64,
    /// Seconds asked for.
    pub seconds: f64,
    /// Cycles run.
    pub cycles: u64,
    /// Cycles that ended after their deadline.
    pub deadline_misses: u64,
    /// Wake-up lateness against the deadline, µs.
    pub jitter_us: Percentiles,
    /// Compute time of a cycle, µs.
    pub compute_us: Percentiles,
    /// Most allocations in one cycle.
    pub alloc_per_cycle_max: u64,
    /// Per task.
    pub tasks: Vec<TaskSummary>,
    /// Real-time options in effect.
    pub realtime_applied: Vec<String>,
    /// Real-time options the OS refused, with its reason.
    pub realtime_refused: Vec<String>,
    /// A stop was asked for before the time was up.
    pub interrupted: bool,
}

/// Runs the loop for the time asked; true unless a cycle allocated.
pub fn run(o: &TimingOptions) -> Result<bool, MissionError> {
    if !(o.rate_hz.is_finite() && (1.0..=20_000.0).contains(&o.rate_hz)) {
        return Err(MissionError::Usage(format!(
            "--rate {}: must be between 1 and 20000 Hz",
            o.rate_hz
        )));
    }
    if !(o.seconds.is_finite() && o.seconds > 0.0 && o.seconds <= 86_400.0) {
        return Err(MissionError::Usage(format!(
            "--seconds {}: must be more than 0 and at most a day",
            o.seconds
        )));
    }
    crate::signals::install();
    let mut files = MissionFiles::load(&o.mission)?;
    files.robot.control.rate_hz = o.rate_hz;
    // The graph's budgets must still fit the (shorter) period: checked again at this rate.
    files.robot.validate().map_err(|(key, reason)| {
        MissionError::Config(settings::ConfigError::Invalid {
            path: files.robot_path.clone(),
            key,
            reason: format!("{reason} (at --rate {} Hz)", o.rate_hz),
        })
    })?;
    let setup = files.ipc(crate::paths::run_namespace());
    let (_devices, mut lp) = paced_loop(&files, &setup)?;
    let mut planner = start_astar(&files, &setup)?;
    let mut opts = files.robot.realtime;
    if o.realtime {
        opts.sched_fifo = true;
        opts.mlockall = true;
        opts.pm_qos = true;
    }
    if o.cpu.is_some() {
        opts.cpu = o.cpu;
    }
    let rt_report = rt::apply(&opts);
    lp.activate()
        .map_err(|e| MissionError::Runtime(e.to_string()))?;
    let cycles = (o.seconds * o.rate_hz).round() as u64;
    let mut interrupted = false;
    lp.between_cycles();
    for _ in 0..cycles {
        if crate::signals::stop_requested() {
            interrupted = true;
            break;
        }
        lp.cycle();
        // Events are rare here; logging them allocates, so it stays out of the measured cycle.
        lp.log_events();
        lp.between_cycles();
        lp.sleep();
    }
    let s = lp.summary();
    lp.shut_down();
    planner.stop();
    drop(rt_report.guard);
    let report = TimingReport {
        rate_hz: o.rate_hz,
        seconds: o.seconds,
        cycles: s.cycles,
        deadline_misses: s.deadline_misses,
        jitter_us: s.jitter_us,
        compute_us: s.compute_us,
        alloc_per_cycle_max: s.alloc_per_cycle_max,
        tasks: s.tasks,
        realtime_applied: rt_report.applied,
        realtime_refused: rt_report.refused,
        interrupted,
    };
    eprintln!(
        "timing {} Hz, {} cycles{}: jitter p50 {:.1} / p99 {:.1} / p99.9 {:.1} / max {:.1} us; \
         compute p50 {:.1} / p99 {:.1} / max {:.1} us; {} deadline misses; {} allocations/cycle max",
        report.rate_hz,
        report.cycles,
        if interrupted { " (interrupted)" } else { "" },
        report.jitter_us.p50,
        report.jitter_us.p99,
        report.jitter_us.p999.unwrap_or(0.0),
        report.jitter_us.max,
        report.compute_us.p50,
        report.compute_us.p99,
        report.compute_us.max,
        report.deadline_misses,
        report.alloc_per_cycle_max
    );
    if o.json {
        println!(
            "{}",
            serde_json::to_string(&report).map_err(|e| MissionError::Runtime(e.to_string()))?
        );
    }
    Ok(report.alloc_per_cycle_max == 0 && !interrupted)
}
