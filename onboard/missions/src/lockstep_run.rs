//! The set-up and run every lock-step mission kind with its own world shares: build the robot's
//! graph on the kind's devices, start the loop on the world's clock, attach the record section,
//! and drive it with the mission's reply wait until the kind's hooks stop it or time is up.

use hal::Clock;
use hal::clock::secs_to_nanos;
use runtime::assemble::{DeviceFactory, build_graph};
use runtime::{BuildContext, ControlLoop};
use settings::RobotConfig;

use crate::driver::{Hooks, Loop, Pacing, RunOutcome, Waiter, drive};
use crate::error::MissionError;
use crate::kinds::ugv::MissionFiles;
use crate::recording::Recording;

/// `robot`'s graph (the mission's robot, perhaps altered by the kind) on `devices`, its loop
/// activated on `clock`, and the record section `run_name` attached when recording.
pub fn start<C: Clock>(
    files: &MissionFiles,
    robot: &RobotConfig,
    devices: &mut impl DeviceFactory,
    clock: C,
    record: Option<&mut Recording>,
    run_name: &str,
) -> Result<Loop<C>, MissionError> {
    let mission = &files.mission;
    let ctx = BuildContext {
        robot,
        mission: Some(mission),
        goals: &mission.goals,
        period_ns: robot.period_ns(),
    };
    let setup = files.ipc(crate::paths::run_namespace());
    let graph = build_graph::<tasks::AnyTask>(&robot.graph, &ctx, devices, &setup)
        .map_err(|e| MissionError::graph(&files.robot_path, e))?;
    let mut lp =
        ControlLoop::new(clock, graph, false).map_err(|e| MissionError::Runtime(e.to_string()))?;
    lp.activate()
        .map_err(|e| MissionError::Runtime(e.to_string()))?;
    if let Some(r) = record {
        r.attach(&mut lp, run_name, &robot.name)?;
    }
    Ok(lp)
}

/// Drives `lp` in lock-step from 0 to `duration_s`, waiting for replies as the mission says.
pub fn run<C: Clock>(
    files: &MissionFiles,
    lp: &mut Loop<C>,
    hooks: &mut impl Hooks<C>,
    duration_s: f64,
) -> Result<RunOutcome, MissionError> {
    let mut waiter = Waiter::new(Pacing::Lockstep {
        reply_wait: std::time::Duration::from_millis(files.mission.sim.planner_reply_wait_ms),
    });
    drive(
        lp,
        hooks,
        &mut waiter,
        0,
        secs_to_nanos(duration_s),
        crate::signals::stop_flag(),
    )
}
