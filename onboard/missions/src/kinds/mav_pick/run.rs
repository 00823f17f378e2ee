//! One `mav_pick` trial in lock-step: the MAV graph in the one control loop against the picking
//! world, run until the pick task reports done or failed or the trial's time is up, and scored
//! from the world's truth (the object in the drop zone), which the controller never sees.

use hal::clock::nanos_to_secs;
use hal::epm::EpmStatus;
use hal::{Nanos, Reading};
use runtime::SlotRef;
use runtime::stats::StatsSummary;
use settings::RobotConfig;
use settings::mav_pick::MavPickMission;
use sim_hal::mav::world::{MavClock, MavLockstep, Place};
use tasks::mav::{PickPhase, PickStatus, Sightings};

use super::report::TrialFigures;
use super::setup::{MavDevices, world};
use crate::driver::{Flow, Hooks, Loop, Waiter};
use crate::error::MissionError;
use crate::kinds::ugv::{MissionFiles, need_slot};
use crate::lockstep_run;
use crate::recording::Recording;

struct PickHooks {
    world: MavLockstep,
    status: SlotRef<PickStatus>,
    epm: SlotRef<Reading<EpmStatus>>,
    last: PickStatus,
    energy_j: f64,
    sightings: SlotRef<Sightings>,
    last_frame: u32,
    frames: u32,
    frames_seen: u32,
    wind_peak_mps: f64,
}

impl Hooks<MavClock> for PickHooks {
    fn after_cycle(&mut self, lp: &mut Loop<MavClock>, _: &mut Waiter) -> Flow {
        self.last = lp.read(self.status).map_or(self.last, |s| *s);
        if let Some(s) = lp.read(self.sightings)
            && s.frame != self.last_frame
        {
            self.last_frame = s.frame;
            self.frames += 1;
            self.frames_seen += u32::from(s.count > 0);
        }
        if let Some(e) = lp.read(self.epm) {
            self.energy_j = f64::from(e.value.energy_used_j);
        }
        let (delivered, wind) = self.world.with((false, 0.0), |w| {
            let v = w.autopilot().quad().wind;
            (
                w.objects().iter().any(|o| o.place == Place::Delivered),
                v[0].hypot(v[1]),
            )
        });
        self.wind_peak_mps = self.wind_peak_mps.max(wind);
        if matches!(self.last.phase, PickPhase::Done | PickPhase::Failed) || delivered {
            // Done: let the release's status come back first (a cycle or two); the world's
            // truth decides success either way.
            if self.last.phase != PickPhase::Release {
                return Flow::Stop;
            }
        }
        Flow::Continue
    }

    fn progress(&self, _: &Loop<MavClock>) -> Option<String> {
        Some(format!(
            "phase {:?}, attempts {}",
            self.last.phase, self.last.pick_attempts
        ))
    }
}

/// What one trial gives besides its figures.
pub struct TrialResult {
    /// The figures.
    pub figures: TrialFigures,
    /// Loop statistics.
    pub stats: StatsSummary,
}

/// The robot file with the pick task's tracking switched (the baseline without it).
pub fn with_tracking(robot: &RobotConfig, tracking: bool) -> RobotConfig {
    let mut r = robot.clone();
    for t in &mut r.graph.tasks {
        if t.kind == "mav_pick" {
            t.config
                .insert("tracking".into(), toml::Value::Boolean(tracking));
        }
    }
    r
}

/// Runs trial `seed` with `robot` (the mission's robot, tracking set).
pub fn run_trial(
    files: &MissionFiles,
    robot: &RobotConfig,
    m: &MavPickMission,
    seed: u64,
    mut record: Option<&mut Recording>,
    run_name: &str,
) -> Result<TrialResult, MissionError> {
    let mission = &files.mission;
    let bad = |key: &str| {
        MissionError::Usage(format!(
            "{}: key `{key}`: a mav_pick mission needs it in the robot file",
            files.robot_path.display()
        ))
    };
    let camera = robot.camera.clone().ok_or_else(|| bad("camera"))?;
    let mavlink = robot
        .devices
        .mavlink
        .clone()
        .ok_or_else(|| bad("devices.mavlink"))?;
    let goal = mission.goals.first().ok_or_else(|| {
        MissionError::Usage(format!(
            "{}: key `goals`: the first goal is the drop zone",
            files.mission_path.display()
        ))
    })?;
    let (w, draw) = world(m, goal, &camera, seed).map_err(MissionError::Runtime)?;
    let world = MavLockstep::new(w);
    let mut devices = MavDevices {
        world: world.clone(),
        mavlink,
        camera,
    };
    let mut lp = lockstep_run::start(
        files,
        robot,
        &mut devices,
        world.clock(),
        record.as_deref_mut(),
        run_name,
    )?;
    let mut hooks = PickHooks {
        world: world.clone(),
        status: need_slot(&lp, files, "pick.status", "a mav_pick task named pick")?,
        epm: need_slot(&lp, files, "gripper.status", "an epm device named gripper")?,
        last: PickStatus::default(),
        energy_j: 0.0,
        sightings: need_slot(
            &lp,
            files,
            "camera.sightings",
            "a down_camera device named camera",
        )?,
        last_frame: 0,
        frames: 0,
        frames_seen: 0,
        wind_peak_mps: 0.0,
    };
    let outcome = lockstep_run::run(files, &mut lp, &mut hooks, m.trial_timeout_s)?;
    let stats = lp.summary();
    let sink = lp.shut_down();
    if let Some(r) = record {
        r.detach(sink);
    }
    let figures = world.with(None, |w| {
        let delivered = w.objects().iter().any(|o| o.place == Place::Delivered);
        let ev = w.events();
        let report = w.autopilot().report();
        let delivered_s = ev.releases.iter().find(|r| r.2).map(|r| r.0);
        let grip_offsets_m = ev.grips.iter().filter_map(|g| g.1.map(|x| x.1)).collect();
        Some(TrialFigures {
            draw: draw.clone(),
            success: delivered,
            phase: hooks.last.phase,
            pick_attempts: hooks.last.pick_attempts,
            magnet_on: ev.grips.len() as u32,
            grips_on_object: ev.grips.iter().filter(|g| g.1.is_some()).count() as u32,
            grip_offsets_m,
            losses_in_flight: ev.losses.len() as u32,
            sight_losses: hooks.last.sight_losses,
            time_to_delivery_s: delivered_s,
            pulse_energy_j: hooks.energy_j,
            frames: hooks.frames,
            wind_peak_mps: hooks.wind_peak_mps,
            frames_with_object: hooks.frames_seen,
            setpoint_rate_hz: report.setpoint_rate_hz(2.0),
            bad_datagrams: report.bad_datagrams,
            duration_s: nanos_to_secs(w.now() as Nanos),
            alloc_per_cycle_max: stats.alloc_per_cycle_max,
            interrupted: outcome.interrupted,
        })
    });
    let figures = figures.ok_or_else(|| MissionError::Runtime("the world is busy".into()))?;
    Ok(TrialResult { figures, stats })
}
