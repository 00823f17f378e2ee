//! `onboard timing`: the real-time loop at a given rate with the UGV task set against sim_hal
//! (world in process, paced by the real clock; planner in its own process), and its statistics.

use std::path::Path;
use std::process::ExitCode;

use controller::events::log_event;
use controller::ports::ControllerPorts;
use controller::ugv::{TASK_NAMES, UgvTaskConfig};
use controller::ugv_loop::UgvLoop;
use serde::Serialize;
use sim_hal::paced::PacedClock;
use sim_hal::{LockstepWorld, UgvWorld};

use crate::child::start_planner;
use crate::error::CliError;
use crate::{paths, signals};

#[derive(Serialize)]
struct TimingReport {
    rate_hz: f64,
    seconds: f64,
    cycles: u64,
    deadline_misses: u64,
    jitter_us: controller::runtime::stats::Percentiles,
    compute_us: controller::runtime::stats::Percentiles,
    alloc_per_cycle_max: u64,
    tasks: Vec<controller::runtime::stats::TaskSummary>,
    realtime_applied: Vec<String>,
    realtime_refused: Vec<String>,
}

/// Runs the loop for `seconds` at `rate` Hz.
pub fn run(rate: f64, seconds: f64, mission_path: &Path, json: bool) -> Result<ExitCode, CliError> {
    if !(rate.is_finite() && (1.0..=20_000.0).contains(&rate)) {
        return Err(CliError::Usage(format!(
            "--rate {rate}: must be between 1 and 20000 Hz"
        )));
    }
    if !(seconds.is_finite() && seconds > 0.0) {
        return Err(CliError::Usage(format!("--seconds {seconds}: must be > 0")));
    }
    signals::install();
    let (mission, robot) = settings::load_mission(mission_path)?;
    let ns = paths::run_namespace();
    let iox_cfg = paths::iceoryx2_config(mission_path);
    let node = ipc::open_node(
        &format!("timing-{}", std::process::id()),
        iox_cfg.as_deref(),
    )?;
    let mut ports = ControllerPorts::open(&node, iox_cfg.as_deref(), &ns, &robot.name)?;
    let mut planner = start_planner(mission_path, &ns, &mut ports)?;
    let mut config = UgvTaskConfig::new(&robot, &mission.goals);
    config.period_ns = (1e9 / rate).round() as u64;
    let rt = controller::rt::apply(&robot.realtime);
    let world = LockstepWorld::new(UgvWorld::new(&mission, &robot));
    let wifi = world.wifi(crate::cmd_doa_eval::mission_wifi(
        mission_path,
        &mission,
        &robot,
    )?);
    let mut lp = UgvLoop::new(
        PacedClock::new(world.clone()),
        world.base(),
        wifi,
        &config,
        false,
        true,
    );
    let cycles = (seconds * rate).round() as u64;
    for _ in 0..cycles {
        if signals::stop_requested() {
            break;
        }
        lp.cycle(&mut ports);
        // Events are rare here; logging them allocates, so it is kept off the measured window.
        for e in lp.events().as_slice() {
            log_event(e, &TASK_NAMES);
        }
        lp.clear_events();
        lp.sleep();
    }
    lp.stop_base();
    planner.stop();
    let s = lp.stats().summary(&TASK_NAMES, &config.budgets_ns);
    let report = TimingReport {
        rate_hz: rate,
        seconds,
        cycles: s.cycles,
        deadline_misses: s.deadline_misses,
        jitter_us: s.jitter_us,
        compute_us: s.compute_us,
        alloc_per_cycle_max: s.alloc_per_cycle_max,
        tasks: s.tasks,
        realtime_applied: rt.applied,
        realtime_refused: rt.refused,
    };
    eprintln!(
        "timing {rate} Hz, {} cycles: jitter p50 {:.1} / p99 {:.1} / p99.9 {:.1} / max {:.1} us; compute p50 {:.1} / p99 {:.1} / max {:.1} us; \
         {} deadline misses; {} allocations/cycle max",
        report.cycles,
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
    if json {
        println!(
            "{}",
            serde_json::to_string(&report).map_err(|e| CliError::Runtime(e.to_string()))?
        );
    }
    Ok(ExitCode::SUCCESS)
}
