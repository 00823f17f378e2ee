//! One run of an RCAMP mission with one radio planner: the survey phase, then the autonomous
//! phase, in lock-step against the simulated world and radio. Each phase is a graph of its own
//! (the goals differ: a mode switch) on the same world, adapters and planner.

use std::path::Path;
use std::time::Duration;

use hal::clock::{Nanos, nanos_to_secs, secs_to_nanos};
use hal::wifi::LinkState;
use ipc::{Plan, Pong, RadioSample, RobotState};
use runtime::SlotRef;
use settings::mission::Goal;
use sim_hal::{LockstepClock, LockstepWorld, Truth};

use super::Planner;
use super::metrics::{CycleView, RunFigures, RunMetrics};
use super::pictures::Trace;
use crate::children::{ChildProcess, start_planner};
use crate::driver::{Flow, Hooks, Loop, Pacing, Waiter, drive, end_phase};
use crate::error::MissionError;
use crate::kinds::ugv::{MissionFiles, lockstep_loop, need_slot, ugv_world};
use crate::recording::Recording;
use crate::sim::SharedWifi;

/// Where a run is in the mission.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Survey,
    Autonomous,
}

impl Phase {
    fn name(self) -> &'static str {
        match self {
            Self::Survey => "survey",
            Self::Autonomous => "autonomous",
        }
    }
}

/// The slots an RCAMP run reads between cycles.
#[derive(Clone, Copy)]
struct Slots {
    plan: SlotRef<Option<Plan>>,
    pong: SlotRef<Option<Pong>>,
    state: SlotRef<Option<RobotState>>,
    sample: SlotRef<Option<RadioSample>>,
}

/// One phase's view of the cycles: the link from ground truth, the metrics, the pictures' trace.
struct RcampHooks<'a> {
    tag: &'static str,
    phase: Phase,
    slots: Slots,
    world: LockstepWorld,
    wifi: SharedWifi,
    m: &'a mut RunMetrics,
    trace: &'a mut Trace,
    /// Every sample the controller has published in this run (all phases): the radio planner
    /// acknowledges with the count it has taken in.
    samples_sent: &'a mut u64,
    ends_on_link_loss: bool,
    duration_ns: Nanos,
    last_sample: Option<RadioSample>,
    survey_ended: bool,
    finished: bool,
    planner: &'a mut ChildProcess,
}

impl Hooks<LockstepClock> for RcampHooks<'_> {
    fn before_cycle(
        &mut self,
        _: &mut Loop<LockstepClock>,
        _: &mut Waiter,
    ) -> Result<(), MissionError> {
        // A radio planner that stopped ends the run with its own error.
        match self.planner.failure() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    fn after_cycle(&mut self, lp: &mut Loop<LockstepClock>, waiter: &mut Waiter) -> Flow {
        let t = self.world.with(Truth::default(), |w| w.truth());
        let now = t.now_ns;
        let sample = lp.read(self.slots.sample).and_then(|s| *s);
        self.last_sample = sample;
        let (connected, ap) = self.wifi.get().map_or((false, None), |w| {
            w.sim().map_or((false, None), |s| {
                (s.link_state() == LinkState::Connected, s.connected_ap())
            })
        });
        let c = CycleView {
            t_s: nanos_to_secs(now),
            path_m: t.path_length_m,
            connected,
            link_rss_dbm: sample.and_then(|s| s.link_rss_dbm()).map(f64::from),
        };
        if self.m.link_ap(c.t_s, ap) {
            let to = ap.map_or("lost".to_string(), |i| format!("to AP {}", i + 1));
            log::info!(
                "{}: t={:.1}s at ({:.1}, {:.1}): link {to}",
                self.tag,
                c.t_s,
                t.x_m,
                t.y_m
            );
        }
        if let Some(p) = lp.read(self.slots.plan).and_then(|p| *p) {
            self.m.plan_received(c.t_s, &p);
        }
        if lp.read(self.slots.pong).is_some_and(|p| p.is_some()) {
            waiter.set_responsive(true);
        }
        if now.is_multiple_of(100_000_000) {
            self.trace.driven.push([t.x_m, t.y_m]);
        }
        if let Some(s) = sample {
            self.trace.rss.push((
                c.t_s,
                c.link_rss_dbm.filter(|_| s.connected()).unwrap_or(-100.0),
            ));
        }
        let state = lp
            .read(self.slots.state)
            .and_then(|s| *s)
            .unwrap_or_default();
        let complete = state.mission_complete != 0;
        let out_of_time = now >= self.duration_ns || crate::signals::stop_requested();
        match self.phase {
            Phase::Survey => {
                let lost = self.m.survey_cycle(c, state.goal_index);
                let by_loss = lost && self.ends_on_link_loss;
                if complete || by_loss {
                    self.m.end_survey(c, [t.x_m, t.y_m], by_loss);
                    log::info!(
                        "{}: survey ends at {:.1} s{}",
                        self.tag,
                        c.t_s,
                        if by_loss { " (link lost)" } else { "" }
                    );
                    self.survey_ended = true;
                    return Flow::Stop;
                }
            }
            Phase::Autonomous => {
                self.m.autonomous_cycle(c, complete);
                if complete || out_of_time {
                    self.m.end_autonomous(c.t_s);
                }
            }
        }
        if complete || out_of_time {
            self.finished = true;
            return Flow::Stop;
        }
        Flow::Continue
    }

    fn after_replies(&mut self, lp: &mut Loop<LockstepClock>, waiter: &mut Waiter) {
        // The radio planner has taken this cycle's sample in before the world goes on.
        if self.last_sample.is_some() {
            *self.samples_sent += 1;
            waiter.acknowledged(lp, ipc::catalogue::PLANNER_PONG.name, *self.samples_sent);
        }
    }
}

/// What a run gives back.
pub struct RunOutput {
    /// Its figures.
    pub figures: RunFigures,
    /// The pictures' trace.
    pub trace: Trace,
    /// A stop was asked for before the run was over.
    pub interrupted: bool,
}

/// Runs the mission once with `planner`; its RSS log and map go under `out`.
pub fn run_once(
    files: &MissionFiles,
    planner_kind: Planner,
    out: &Path,
    mut record: Option<&mut Recording>,
) -> Result<RunOutput, MissionError> {
    let (mission, robot) = (&files.mission, &files.robot);
    let rc = mission.rcamp.clone().ok_or_else(|| {
        MissionError::Usage(format!(
            "{}: key `rcamp`: an rcamp mission needs an [rcamp] section",
            files.mission_path.display()
        ))
    })?;
    if mission.radio.is_none() {
        return Err(MissionError::Usage(format!(
            "{}: key `radio`: an rcamp mission needs a [radio] section",
            files.mission_path.display()
        )));
    }
    let (tag, kind_arg) = match planner_kind {
        Planner::Rcamp => ("rcamp", "rcamp"),
        Planner::Shortest => ("baseline", "shortest"),
        Planner::Oracle => ("oracle", "rcamp"),
    };
    let setup = files.ipc(format!("{}{tag}", crate::paths::run_namespace()));
    let dump = out.join(tag);
    let mut devices = ugv_world(files, mission, robot)?;
    let mut extra = vec![
        "--kind".to_string(),
        kind_arg.to_string(),
        "--dump".to_string(),
        dump.display().to_string(),
    ];
    if planner_kind == Planner::Oracle {
        let map = super::oracle::write_true_map(mission, &devices.wifi, &dump)?;
        extra.extend(["--oracle-map".to_string(), map.display().to_string()]);
    }
    let mut planner = start_planner(
        "radio-planner",
        &files.mission_path,
        &setup,
        &extra,
        &ipc::catalogue::PLANNER_PING,
        &ipc::catalogue::PLANNER_PONG,
    )?;
    let duration_ns = secs_to_nanos(mission.duration_s);
    let mut waiter = Waiter::new(Pacing::Lockstep {
        reply_wait: Duration::from_millis(mission.sim.planner_reply_wait_ms),
    });
    let mut samples_sent = 0u64;
    let mut trace = Trace::default();
    let mut m = RunMetrics::default();
    let mut phase = if rc.survey.is_empty() {
        Phase::Autonomous
    } else {
        Phase::Survey
    };
    let mut interrupted = false;
    loop {
        let goals: &[Goal] = match phase {
            Phase::Survey => &rc.survey,
            Phase::Autonomous => &mission.goals,
        };
        // A new graph per phase on the same world, adapters and planner (a mode switch).
        let mut lp = lockstep_loop(files, mission, robot, goals, &mut devices, &setup)?;
        if let Some(r) = record.as_deref_mut() {
            r.attach(&mut lp, &format!("{tag}/{}", phase.name()), &robot.name)?;
        }
        let slots = Slots {
            plan: need_slot(&lp, files, "ipc.plan", "the plan service")?,
            pong: need_slot(&lp, files, "ipc.planner_pong", "the planner's pongs")?,
            state: need_slot(&lp, files, "robot_state.state", "a ugv_state task")?,
            sample: need_slot(&lp, files, "radio.sample", "a radio task")?,
        };
        let mut hooks = RcampHooks {
            tag,
            phase,
            slots,
            world: devices.world.clone(),
            wifi: devices.wifi.clone(),
            m: &mut m,
            trace: &mut trace,
            samples_sent: &mut samples_sent,
            ends_on_link_loss: rc.survey_ends_on_link_loss,
            duration_ns,
            last_sample: None,
            survey_ended: false,
            finished: false,
            planner: &mut planner,
        };
        waiter.set_responsive(true);
        let outcome = drive(
            &mut lp,
            &mut hooks,
            &mut waiter,
            0,
            duration_ns,
            crate::signals::stop_flag(),
        )?;
        interrupted |= outcome.interrupted;
        let survey_ended = hooks.survey_ended;
        if survey_ended && !interrupted {
            end_phase(&mut lp, &mut hooks, &mut waiter);
        }
        m.end_loop(lp.stats());
        let sink = lp.shut_down();
        if let Some(r) = record.as_deref_mut() {
            r.detach(sink);
        }
        if survey_ended && !interrupted {
            phase = Phase::Autonomous;
            continue;
        }
        break;
    }
    planner.stop();
    let t = devices.world.with(Truth::default(), |w| w.truth());
    let rss_log = dump.join("rss_log.csv").display().to_string();
    Ok(RunOutput {
        figures: m.finish(&t, rss_log),
        trace,
        interrupted,
    })
}
