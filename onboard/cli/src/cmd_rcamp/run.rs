//! One run of an RCAMP mission with one radio planner: survey phase, then autonomous phase,
//! in lock-step against the simulated world and radio.

use std::path::Path;
use std::time::Duration;

use controller::events::log_event;
use controller::ports::{ControllerPorts, Expectation};
use controller::ugv::{TASK_NAMES, UgvTaskConfig};
use controller::ugv_loop::UgvLoop;
use hal::clock::{nanos_to_secs, secs_to_nanos};
use hal::wifi::LinkState;
use planners::radio_service::RadioPlannerKind;
use settings::mission::Goal;
use sim_hal::{LockstepWorld, UgvWorld};

use super::metrics::{CycleView, RunFigures, RunMetrics};
use super::pictures::Trace;
use crate::child::{ChildProcess, PLANNER_START_TIMEOUT};
use crate::error::CliError;
use crate::{paths, signals};

/// Where a run is in the mission.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Survey,
    Autonomous,
}

/// Lock-step waiting on the radio planner, between cycles (world frozen).
struct Waiter {
    reply_wait: Duration,
    /// Every sample the controller has published in this run (all phases): the radio planner
    /// acknowledges with the count it has taken in.
    samples_sent: u64,
    responsive: bool,
}

impl Waiter {
    /// Waits for the answers to this cycle's request and ping and for the planner to have
    /// taken this cycle's radio sample in.
    fn after_cycle(
        &mut self,
        ports: &mut ControllerPorts,
        expect: &Expectation,
        sample: Option<ipc::RadioSample>,
    ) {
        let mut e = *expect;
        if sample.is_some() {
            self.samples_sent += 1;
            e.map_epoch = Some(self.samples_sent);
        }
        if self.responsive && !e.is_empty() && !ports.wait_for(&e, self.reply_wait) {
            log::warn!(
                "radio planner did not answer within {:?}: the world goes on",
                self.reply_wait
            );
            self.responsive = false;
        }
    }
}

/// Runs the mission once with the radio planner of `kind`; its RSS log and map go under `out`.
pub fn run_once(
    mission_path: &Path,
    kind: RadioPlannerKind,
    out: &Path,
) -> Result<(RunFigures, Trace), CliError> {
    let (mission, robot) = settings::load_mission(mission_path)?;
    let rc = mission
        .rcamp
        .clone()
        .ok_or_else(|| CliError::Runtime("the rcamp task set needs an [rcamp] section".into()))?;
    let (tag, kind_arg) = match kind {
        RadioPlannerKind::Rcamp => ("rcamp", "rcamp"),
        RadioPlannerKind::ShortestPath => ("baseline", "shortest"),
    };
    let ns = format!("{}{tag}", paths::run_namespace());
    let iox_cfg = paths::iceoryx2_config(mission_path);
    let node = ipc::open_node(
        &format!("controller-{}-{tag}", std::process::id()),
        iox_cfg.as_deref(),
    )?;
    let mut ports = ControllerPorts::open(&node, iox_cfg.as_deref(), &ns, &robot.name)?;
    let dump = out.join(tag);
    let extra = [
        "--kind".to_string(),
        kind_arg.to_string(),
        "--dump".to_string(),
        dump.display().to_string(),
    ];
    let mut planner = ChildProcess::spawn_with("radio-planner", mission_path, &ns, &extra)?;
    if !ports.handshake(PLANNER_START_TIMEOUT) {
        return Err(CliError::Runtime(format!(
            "the radio planner did not answer within {PLANNER_START_TIMEOUT:?}"
        )));
    }

    let world = LockstepWorld::new(UgvWorld::new(&mission, &robot));
    let sim_wifi = sim_radio::SimWifi::from_mission(&mission, &robot)
        .map_err(|e| CliError::Runtime(format!("{}: {e}", mission_path.display())))?
        .ok_or_else(|| CliError::Runtime("the rcamp task set needs a [radio] section".into()))?;
    let mut wifi_slot = Some(world.wifi(Some(sim_wifi)));
    let duration_ns = secs_to_nanos(mission.duration_s);
    let mut waiter = Waiter {
        reply_wait: Duration::from_millis(mission.sim.planner_reply_wait_ms),
        samples_sent: 0,
        responsive: true,
    };
    let mut trace = Trace::default();
    let mut m = RunMetrics::default();
    let mut phase = if rc.survey.is_empty() {
        Phase::Autonomous
    } else {
        Phase::Survey
    };

    'phases: loop {
        let goals: &[Goal] = match phase {
            Phase::Survey => &rc.survey,
            Phase::Autonomous => &mission.goals,
        };
        let config = UgvTaskConfig::new(&robot, goals);
        let Some(wifi) = wifi_slot.take() else {
            return Err(CliError::Runtime(
                "internal: the WiFi adapters were lost".into(),
            ));
        };
        // A new task set per phase on the same world, adapters and planner (a mode switch).
        let mut lp = UgvLoop::new(world.clock(), world.base(), wifi, &config, false, false);
        waiter.responsive = true;
        loop {
            let now = world.with(0, |w| w.now());
            lp.cycle(&mut ports);
            let t = world.with(sim_hal::Truth::default(), |w| w.truth());
            let sim = lp.wifi().sim();
            let sample = lp.outputs().radio_sample;
            let c = CycleView {
                t_s: nanos_to_secs(now),
                path_m: t.path_length_m,
                connected: sim.is_some_and(|w| w.link_state() == LinkState::Connected),
                link_rss_dbm: sample.and_then(|s| s.link_rss_dbm()).map(f64::from),
            };
            let ap = sim.and_then(|w| w.connected_ap());
            if m.link_ap(c.t_s, ap) {
                let to = ap.map_or("lost".to_string(), |i| format!("to AP {}", i + 1));
                log::info!(
                    "{tag}: t={:.1}s at ({:.1}, {:.1}): link {to}",
                    c.t_s,
                    t.x_m,
                    t.y_m
                );
            }
            if lp.inputs().plan.is_some() {
                m.plan_received();
            }
            if lp.inputs().pong.is_some() {
                waiter.responsive = true;
            }
            for e in lp.events().as_slice() {
                log_event(e, &TASK_NAMES);
            }
            lp.clear_events();
            if now.is_multiple_of(100_000_000) {
                trace.driven.push([t.x_m, t.y_m]);
            }
            if let Some(s) = sample {
                trace.rss.push((
                    c.t_s,
                    c.link_rss_dbm.filter(|_| s.connected()).unwrap_or(-100.0),
                ));
            }
            let complete = lp.outputs().state.mission_complete != 0;
            let out_of_time = now >= duration_ns || signals::stop_requested();
            match phase {
                Phase::Survey => {
                    let lost = m.survey_cycle(c, lp.outputs().state.goal_index);
                    let by_loss = lost && rc.survey_ends_on_link_loss;
                    if complete || by_loss {
                        m.end_survey(c, by_loss);
                        log::info!(
                            "{tag}: survey ends at {:.1} s{}",
                            c.t_s,
                            if by_loss { " (link lost)" } else { "" }
                        );
                        lp.stop_base();
                        m.end_loop(lp.stats());
                        waiter.after_cycle(&mut ports, &lp.expectation(), sample);
                        lp.sleep();
                        wifi_slot = Some(lp.into_wifi());
                        phase = Phase::Autonomous;
                        continue 'phases;
                    }
                }
                Phase::Autonomous => {
                    m.autonomous_cycle(c, complete);
                    if complete || out_of_time {
                        m.end_autonomous(c.t_s);
                    }
                }
            }
            if complete || out_of_time {
                lp.stop_base();
                m.end_loop(lp.stats());
                break 'phases;
            }
            waiter.after_cycle(&mut ports, &lp.expectation(), sample);
            lp.sleep();
        }
    }
    planner.stop();
    let t = world.with(sim_hal::Truth::default(), |w| w.truth());
    let rss_log = dump.join("rss_log.csv").display().to_string();
    Ok((m.finish(&t, rss_log), trace))
}
