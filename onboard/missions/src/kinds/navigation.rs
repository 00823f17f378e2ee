//! The `ugv_navigation` mission in lock-step: the UGV crosses its world to every goal in turn,
//! with the A* planner process in the loop (and the mission's faults: a killed planner, failing
//! odometry, debris that falls across the path).

use std::path::Path;

use hal::clock::{nanos_to_secs, secs_to_nanos};
use pictures::MissionTrace;
use sim_hal::Truth;

use super::ugv::{CycleObserver, MissionFiles, NavHooks, lockstep_loop, start_astar, ugv_world};
use sim_hal::can::SimCanPort;

use crate::can_report::CanReport;
use crate::driver::{Pacing, Waiter, drive};
use crate::error::MissionError;
use crate::recording::Recording;
use crate::report::{FinalTruth, MissionReport};
use crate::signals;
use crate::sim::UgvDevices;
use crate::tracks_endpoint::TrackedBaseEndpoint;

/// What a lock-step navigation run gives back besides its report.
pub struct NavigationRun {
    /// The figures.
    pub report: MissionReport,
    /// The picture's trace.
    pub trace: MissionTrace,
}

/// Runs `files`' mission (perhaps changed by the caller: `mission`, `robot`) once in
/// lock-step with `observer` beside the loop; section `run` of `record`, when recording.
pub fn run_lockstep(
    files: &MissionFiles,
    mission: &settings::MissionConfig,
    robot: &settings::RobotConfig,
    run: &str,
    record: Option<&mut Recording>,
    observer: &mut dyn CycleObserver,
) -> Result<NavigationRun, MissionError> {
    let setup = files.ipc(format!("{}{run}", crate::paths::run_namespace()));
    let mut devices = ugv_world(files, mission, robot)?;
    let mut lp = lockstep_loop(files, mission, robot, &mission.goals, &mut devices, &setup)?;
    let planner = start_astar(files, &setup)?;
    let mut rec = record;
    if let Some(r) = rec.as_deref_mut() {
        r.attach(&mut lp, run, &robot.name)?;
    }
    observer.start(&lp, files, &setup)?;
    let mut hooks = NavHooks::new(files, &lp, &devices, setup, planner, observer)?;
    let mut waiter = Waiter::new(Pacing::Lockstep {
        reply_wait: std::time::Duration::from_millis(mission.sim.planner_reply_wait_ms),
    });
    let outcome = drive(
        &mut lp,
        &mut hooks,
        &mut waiter,
        0,
        secs_to_nanos(mission.duration_s),
        signals::stop_flag(),
    )?;
    let stats = lp.summary();
    let can = can_figures(&mut lp, &devices, robot);
    let sink = lp.shut_down();
    if let Some(r) = rec {
        r.detach(sink);
    }
    hooks.stop_planner();
    let t: Truth = hooks.truth();
    let facts = hooks.progress.facts(
        "sim",
        nanos_to_secs(t.now_ns),
        &outcome,
        hooks.planner_restarts(),
    );
    let truth = FinalTruth {
        x_m: t.x_m,
        y_m: t.y_m,
        collisions: t.collisions,
        min_clearance_m: t.min_clearance_m,
        path_length_m: t.path_length_m,
    };
    let mut report = MissionReport::new(mission, facts, Some(truth), stats, None);
    report.can = can;
    Ok(NavigationRun {
        report,
        trace: std::mem::take(&mut hooks.trace),
    })
}

/// The CANopen base's figures, for a robot with one: the world's bus and the driver's counters.
pub fn can_figures<C: hal::Clock>(
    lp: &mut crate::driver::Loop<C>,
    devices: &UgvDevices,
    robot: &settings::RobotConfig,
) -> Option<CanReport> {
    devices.tracks?;
    let bus = devices.world.with(None, |w| {
        let now = w.now();
        w.tracks_mut().map(|t| t.figures(now))
    })?;
    let name = &robot
        .graph
        .devices
        .iter()
        .find(|d| d.kind == runtime::hardware::DRIVE_BASE)?
        .name;
    let base = lp
        .endpoint::<TrackedBaseEndpoint<SimCanPort>>(name)?
        .device_mut()
        .report();
    Some(CanReport::new(bus, base))
}

/// Runs the mission at `mission_path` once; the record, when asked for, goes to `record`.
pub fn run(files: &MissionFiles, record: Option<&Path>) -> Result<NavigationRun, MissionError> {
    let mut rec = crate::recording::create(record, &files.mission)?;
    let mut run = run_lockstep(
        files,
        &files.mission,
        &files.robot,
        "navigation",
        rec.as_mut(),
        &mut (),
    )?;
    if let Some(r) = rec {
        run.report.record = Some(r.finish()?);
    }
    Ok(run)
}
