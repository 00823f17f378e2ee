//! `onboard sim` for the `rcamp` task set: a communication-aware mission (annex B), run twice on
//! the same world and seed — once with the radio planner (WMG + RCAMP, replanning and
//! self-repair) and once with the shortest-path baseline — in lock-step.
//!
//! A run has two phases. The survey (the operator's "brief exploration step" of annex B §V,
//! `rcamp.survey`) drives teleoperation-style shortest paths through waypoints, identical for
//! both planners; with `rcamp.survey_ends_on_link_loss` teleoperation ends when the link is lost. Then the autonomous phase
//! takes the mission's goals. The figures compared (`connected_fraction`, `min_rss_dbm`,
//! `path_length_m`, reconnection) are those of the autonomous phase, which is the planners'
//! doing; the survey's are reported beside them.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use controller::events::log_event;
use controller::ports::{ControllerPorts, Expectation};
use controller::ugv::{TASK_NAMES, UgvTaskConfig};
use controller::ugv_loop::UgvLoop;
use hal::clock::{nanos_to_secs, secs_to_nanos};
use hal::wifi::LinkState;
use planner::radio_service::RadioPlannerKind;
use radio::plot::{MapOverlay, Rgb, Series, write_radio_map_png, write_rss_plot_png};
use radio::wmg::RadioMap;
use serde::Serialize;
use settings::mission::Goal;
use sim_hal::{LockstepWorld, UgvWorld};

use crate::child::{ChildProcess, PLANNER_START_TIMEOUT};
use crate::error::CliError;
use crate::{paths, signals};

/// Colours of the two runs in the pictures.
const RCAMP_COLOUR: Rgb = [40, 200, 60];
const BASELINE_COLOUR: Rgb = [60, 120, 255];

/// Figures of one run's autonomous phase.
#[derive(Debug, Clone, Serialize)]
pub struct RunFigures {
    /// Share of the autonomous phase's time with the link up (ground truth link state).
    pub connected_fraction: f64,
    /// Lowest RSS the link adapter read in the autonomous phase, dBm (NaN-free; null if none).
    pub min_rss_dbm: Option<f64>,
    /// Distance driven in the autonomous phase, m (ground truth).
    pub path_length_m: f64,
    /// Every goal reached.
    pub reached_goal: bool,
    /// Mission time of the autonomous phase until the goal (or the time limit), s.
    pub time_s: f64,
    /// From the first loss of the link to its return: distance driven, m.
    pub reconnect_distance_m: Option<f64>,
    /// From the first loss of the link to its return: time, s.
    pub reconnect_time_s: Option<f64>,
    /// Times the link was lost in the autonomous phase.
    pub link_losses: u32,
    /// Every change of the link's AP over the whole run (ground truth): mission time, s, and the
    /// AP (1-based, as the mission lists them) or null when the link is lost.
    pub link_changes: Vec<(f64, Option<usize>)>,
    /// Collisions over the whole run (ground truth).
    pub collisions: u64,
    /// Smallest clearance over the whole run, m.
    pub min_clearance_m: f64,
    /// Plans received over the whole run.
    pub plans_received: u64,
    /// Most allocations in one control cycle over the whole run.
    pub alloc_per_cycle_max: u64,
    /// Control cycles over the whole run.
    pub cycles: u64,
    /// The survey phase.
    pub survey: SurveyFigures,
    /// The RSS log the radio planner trained on (`onboard wmg --log` format).
    pub rss_log: String,
}

/// Figures of the survey phase.
#[derive(Debug, Clone, Serialize)]
pub struct SurveyFigures {
    /// Mission time spent, s.
    pub time_s: f64,
    /// Share of it with the link up.
    pub connected_fraction: f64,
    /// Survey waypoints reached.
    pub waypoints_reached: u32,
    /// Whether teleoperation ended because the link was lost.
    pub ended_by_link_loss: bool,
}

/// The whole mission's report.
#[derive(Debug, Clone, Serialize)]
pub struct RcampReport {
    /// RCAMP reached the goal without collisions and without allocating in the loop.
    pub success: bool,
    /// Mission name.
    pub mission: String,
    /// Seed.
    pub seed: u64,
    /// The communication-aware run.
    pub rcamp: RunFigures,
    /// The shortest-path baseline.
    pub baseline: RunFigures,
    /// PNG pictures written.
    pub pictures: Vec<String>,
    /// Wall time of both runs, s.
    pub wall_time_s: f64,
}

/// A trace of one run for the pictures.
#[derive(Default)]
struct Trace {
    driven: Vec<[f64; 2]>,
    rss: Vec<(f64, f64)>,
}

/// Whether the mission at `path` is an RCAMP mission (its task sets include `rcamp`).
pub fn is_rcamp(path: &Path) -> Result<bool, CliError> {
    let (mission, _) = settings::load_mission(path)?;
    Ok(mission.tasks.contains(&settings::mission::TaskName::Rcamp))
}

/// Runs the mission (both planners); exit 0 when RCAMP succeeded.
pub fn run(mission_path: &Path, json: bool, out_dir: Option<&Path>) -> Result<ExitCode, CliError> {
    signals::install();
    let (mission, _) = settings::load_mission(mission_path)?;
    let out = out_dir
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("runs").join(&mission.name));
    std::fs::create_dir_all(&out)
        .map_err(|e| CliError::Runtime(format!("{}: cannot create: {e}", out.display())))?;
    let wall = Instant::now();
    let (rcamp, rcamp_trace) = run_once(mission_path, RadioPlannerKind::Rcamp, &out)?;
    let (baseline, base_trace) = run_once(mission_path, RadioPlannerKind::ShortestPath, &out)?;
    let pictures = draw(&mission, &out, &rcamp_trace, &base_trace)?;
    let report = RcampReport {
        success: rcamp.reached_goal && rcamp.collisions == 0 && rcamp.alloc_per_cycle_max == 0,
        mission: mission.name.clone(),
        seed: mission.seed,
        rcamp,
        baseline,
        pictures,
        wall_time_s: wall.elapsed().as_secs_f64(),
    };
    print(&report, json);
    Ok(if report.success {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

fn print(r: &RcampReport, json: bool) {
    for (name, f) in [("rcamp", &r.rcamp), ("baseline", &r.baseline)] {
        eprintln!(
            "{name:>8}: goal {}, connected {:.1} %, min RSS {}, path {:.1} m, {:.1} s{}",
            if f.reached_goal {
                "reached"
            } else {
                "NOT reached"
            },
            100.0 * f.connected_fraction,
            f.min_rss_dbm.map_or("-".into(), |v| format!("{v:.0} dBm")),
            f.path_length_m,
            f.time_s,
            match (f.reconnect_time_s, f.reconnect_distance_m) {
                (Some(t), Some(d)) => format!(", reconnected after {t:.1} s and {d:.1} m"),
                _ if f.link_losses > 0 => ", never reconnected".into(),
                _ => String::new(),
            }
        );
    }
    for p in &r.pictures {
        eprintln!("picture written to {p}");
    }
    if json {
        match serde_json::to_string(r) {
            Ok(s) => println!("{s}"),
            Err(e) => eprintln!("error: cannot encode the report: {e}"),
        }
    }
}

/// Where a run is in the mission.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Survey,
    Autonomous,
}

fn run_once(
    mission_path: &Path,
    kind: RadioPlannerKind,
    out: &Path,
) -> Result<(RunFigures, Trace), CliError> {
    let (mission, robot) = settings::load_mission(mission_path)?;
    let rc = mission
        .rcamp
        .clone()
        .ok_or_else(|| CliError::Runtime("the rcamp task set needs an [rcamp] section".into()))?;
    let tag = match kind {
        RadioPlannerKind::Rcamp => "rcamp",
        RadioPlannerKind::ShortestPath => "baseline",
    };
    let ns = format!("{}{tag}", paths::run_namespace());
    let iox_cfg = paths::iceoryx2_config(mission_path);
    let node = ipc::open_node(
        &format!("controller-{}-{tag}", std::process::id()),
        iox_cfg.as_deref(),
    )?;
    let mut ports = ControllerPorts::open(&node, iox_cfg.as_deref(), &ns, &robot.name)?;
    let dump = out.join(tag);
    let mut planner = ChildProcess::spawn_with(
        "radio-planner",
        mission_path,
        &ns,
        &[
            "--kind".into(),
            if kind == RadioPlannerKind::Rcamp {
                "rcamp".into()
            } else {
                "shortest".into()
            },
            "--dump".into(),
            dump.display().to_string(),
        ],
    )?;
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
    let reply_wait = Duration::from_millis(mission.sim.planner_reply_wait_ms);
    let duration_ns = secs_to_nanos(mission.duration_s);
    let mut trace = Trace::default();

    let mut phase = if rc.survey.is_empty() {
        Phase::Autonomous
    } else {
        Phase::Survey
    };
    let goals_of = |p: Phase| -> Vec<Goal> {
        match p {
            Phase::Survey => rc.survey.clone(),
            Phase::Autonomous => mission.goals.clone(),
        }
    };
    let mut survey = SurveyFigures {
        time_s: 0.0,
        connected_fraction: 0.0,
        waypoints_reached: 0,
        ended_by_link_loss: false,
    };
    let (mut survey_cycles, mut survey_connected) = (0u64, 0u64);
    let (mut auto_cycles, mut auto_connected) = (0u64, 0u64);
    let mut auto_start: Option<(f64, f64)> = None; // (mission time s, path length m)
    let mut min_rss: Option<f64> = None;
    let mut losses = 0u32;
    let mut lost_at: Option<(f64, f64)> = None;
    let mut reconnect: Option<(f64, f64)> = None;
    let mut was_connected = false;
    let mut plans_received = 0u64;
    let mut alloc_max = 0u64;
    let mut cycles = 0u64;
    let mut reached_goal = false;
    let mut auto_end_s = None;
    let mut samples_sent = 0u64;
    let mut last_ap: Option<usize> = None;
    let mut link_changes = Vec::new();

    'phases: loop {
        let config = UgvTaskConfig::new(&robot, &goals_of(phase));
        let Some(wifi) = wifi_slot.take() else {
            return Err(CliError::Runtime(
                "internal: the WiFi adapters were lost".into(),
            ));
        };
        let mut lp = UgvLoop::new(world.clock(), world.base(), wifi, &config, false, false);
        let mut planner_responsive = true;
        loop {
            let now = world.with(0, |w| w.now());
            lp.cycle(&mut ports);
            let t = world.with(sim_hal::Truth::default(), |w| w.truth());
            let t_s = nanos_to_secs(now);
            let connected = lp
                .wifi()
                .sim()
                .is_some_and(|w| w.link_state() == LinkState::Connected);
            let ap = lp.wifi().sim().and_then(|w| w.connected_ap());
            if ap != last_ap {
                log::info!(
                    "{tag}: t={t_s:.1}s at ({:.1}, {:.1}): link {}",
                    t.x_m,
                    t.y_m,
                    ap.map_or("lost".to_string(), |i| format!("to AP {}", i + 1))
                );
                last_ap = ap;
                link_changes.push((t_s, ap.map(|i| i + 1)));
            }
            if lp.inputs().plan.is_some() {
                plans_received += 1;
            }
            if lp.inputs().pong.is_some() {
                planner_responsive = true;
            }
            for e in lp.events().as_slice() {
                log_event(e, &TASK_NAMES);
            }
            lp.clear_events();
            let sample = lp.outputs().radio_sample;
            if now.is_multiple_of(100_000_000) {
                trace.driven.push([t.x_m, t.y_m]);
            }
            match phase {
                Phase::Survey => {
                    survey_cycles += 1;
                    survey_connected += u64::from(connected);
                    survey.waypoints_reached = lp.outputs().state.goal_index;
                    let link_lost = rc.survey_ends_on_link_loss && was_connected && !connected;
                    if lp.outputs().state.mission_complete != 0 || link_lost {
                        survey.ended_by_link_loss = link_lost;
                        survey.time_s = t_s;
                        log::info!(
                            "{tag}: survey ends at {t_s:.1} s{}",
                            if link_lost { " (link lost)" } else { "" }
                        );
                        if link_lost {
                            losses += 1;
                            lost_at = Some((t_s, t.path_length_m));
                        }
                        was_connected = connected;
                        phase = Phase::Autonomous;
                        lp.stop_base();
                        alloc_max = alloc_max.max(lp.stats().alloc_per_cycle_max);
                        cycles += lp.stats().cycles;
                        // The survey's request and ping answers are in; wait for the sample ack.
                        wait(
                            &mut ports,
                            &lp.expectation(),
                            sample,
                            &mut samples_sent,
                            reply_wait,
                            &mut planner_responsive,
                        );
                        lp.sleep();
                        wifi_slot = Some(lp.into_wifi());
                        continue 'phases;
                    }
                }
                Phase::Autonomous => {
                    let (s0, _) = *auto_start.get_or_insert((t_s, t.path_length_m));
                    auto_cycles += 1;
                    auto_connected += u64::from(connected);
                    if let Some(r) = sample.and_then(|s| s.link_rss_dbm()) {
                        let r = f64::from(r);
                        min_rss = Some(min_rss.map_or(r, |m: f64| m.min(r)));
                    }
                    if was_connected && !connected {
                        losses += 1;
                        if lost_at.is_none() {
                            lost_at = Some((t_s, t.path_length_m));
                        }
                    }
                    if !was_connected
                        && connected
                        && reconnect.is_none()
                        && let Some((t0, d0)) = lost_at
                    {
                        reconnect = Some((t_s - t0, t.path_length_m - d0));
                    }
                    if lp.outputs().state.mission_complete != 0 {
                        reached_goal = true;
                    }
                    if reached_goal || now >= duration_ns || signals::stop_requested() {
                        auto_end_s = Some(t_s - s0);
                        lp.stop_base();
                        alloc_max = alloc_max.max(lp.stats().alloc_per_cycle_max);
                        cycles += lp.stats().cycles;
                        break 'phases;
                    }
                }
            }
            if let Some(s) = sample
                && let Some(r) = s.link_rss_dbm()
            {
                trace.rss.push((t_s, f64::from(r)));
            } else if let Some(s) = sample
                && !s.connected()
            {
                trace.rss.push((t_s, -100.0));
            }
            was_connected = connected;
            if phase == Phase::Survey && now >= duration_ns {
                alloc_max = alloc_max.max(lp.stats().alloc_per_cycle_max);
                cycles += lp.stats().cycles;
                break 'phases;
            }
            wait(
                &mut ports,
                &lp.expectation(),
                sample,
                &mut samples_sent,
                reply_wait,
                &mut planner_responsive,
            );
            lp.sleep();
        }
    }
    planner.stop();
    let t = world.with(sim_hal::Truth::default(), |w| w.truth());
    if survey_cycles > 0 {
        survey.connected_fraction = survey_connected as f64 / survey_cycles as f64;
    }
    let figures = RunFigures {
        connected_fraction: if auto_cycles > 0 {
            auto_connected as f64 / auto_cycles as f64
        } else {
            0.0
        },
        min_rss_dbm: min_rss,
        path_length_m: t.path_length_m - auto_start.map_or(0.0, |a| a.1),
        reached_goal,
        time_s: auto_end_s.unwrap_or(0.0),
        reconnect_distance_m: reconnect.map(|r| r.1),
        reconnect_time_s: reconnect.map(|r| r.0),
        link_losses: losses,
        link_changes,
        collisions: t.collisions,
        min_clearance_m: t.min_clearance_m,
        plans_received,
        alloc_per_cycle_max: alloc_max,
        cycles,
        survey,
        rss_log: dump.join("rss_log.csv").display().to_string(),
    };
    Ok((figures, trace))
}

/// Waits (world frozen) for the answers to this cycle's request and ping and for the planner
/// to have taken this cycle's radio sample in.
/// `samples_sent` counts every sample the controller has published in this run (all phases):
/// the radio planner acknowledges with the count it has taken in.
fn wait(
    ports: &mut ControllerPorts,
    expect: &Expectation,
    sample: Option<ipc::RadioSample>,
    samples_sent: &mut u64,
    reply_wait: Duration,
    responsive: &mut bool,
) {
    let mut e = *expect;
    if sample.is_some() {
        *samples_sent += 1;
        e.map_epoch = Some(*samples_sent);
    }
    if *responsive && !e.is_empty() && !ports.wait_for(&e, reply_wait) {
        log::warn!("radio planner did not answer within {reply_wait:?}: the world goes on");
        *responsive = false;
    }
}

/// The radio map of the RCAMP run with both driven paths and the APs, and RSS over time.
fn draw(
    mission: &settings::MissionConfig,
    out: &Path,
    rcamp: &Trace,
    baseline: &Trace,
) -> Result<Vec<String>, CliError> {
    let mut pictures = Vec::new();
    let map_csv = out.join("rcamp").join("radio_map.csv");
    let map = read_map(&map_csv)?;
    let mut overlay = MapOverlay {
        paths: vec![
            (baseline.driven.clone(), BASELINE_COLOUR),
            (rcamp.driven.clone(), RCAMP_COLOUR),
        ],
        ..MapOverlay::default()
    };
    if let Some(r) = &mission.radio {
        overlay.aps = r.aps.iter().map(|a| [a.x_m, a.y_m]).collect();
    }
    for o in mission.world.initial_obstacles() {
        if let settings::world::Obstacle::Polygon(p) = o {
            let xs = p.points.iter().map(|q| q[0]);
            let ys = p.points.iter().map(|q| q[1]);
            overlay.obstacles.push([
                [
                    xs.clone().fold(f64::MAX, f64::min),
                    ys.clone().fold(f64::MAX, f64::min),
                ],
                [xs.fold(f64::MIN, f64::max), ys.fold(f64::MIN, f64::max)],
            ]);
        }
    }
    let map_png = out.join("radio_map.png");
    write_radio_map_png(&map_png, &map, &overlay)
        .map_err(|e| CliError::Runtime(format!("{}: {e}", map_png.display())))?;
    pictures.push(map_png.display().to_string());
    let rss_png = out.join("rss.png");
    let threshold = mission.radio.as_ref().map(|r| r.wifi.link.threshold_dbm);
    write_rss_plot_png(
        &rss_png,
        &[
            Series {
                label: "baseline".into(),
                colour: BASELINE_COLOUR,
                points: baseline.rss.clone(),
            },
            Series {
                label: "rcamp".into(),
                colour: RCAMP_COLOUR,
                points: rcamp.rss.clone(),
            },
        ],
        threshold,
        800,
        300,
    )
    .map_err(|e| CliError::Runtime(format!("{}: {e}", rss_png.display())))?;
    pictures.push(rss_png.display().to_string());
    Ok(pictures)
}

/// Reads the radio planner's dumped map (x,y,mean,var on a regular grid).
fn read_map(path: &Path) -> Result<RadioMap, CliError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::Runtime(format!("{}: cannot read: {e}", path.display())))?;
    let mut rows = Vec::new();
    for line in text.lines().skip(1) {
        let v: Vec<f64> = line.split(',').filter_map(|x| x.parse().ok()).collect();
        if v.len() == 4 {
            rows.push([v[0], v[1], v[2], v[3]]);
        }
    }
    let bad = || CliError::Runtime(format!("{}: not a regular radio map", path.display()));
    let mut xs: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    let mut ys: Vec<f64> = rows.iter().map(|r| r[1]).collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    ys.sort_by(f64::total_cmp);
    ys.dedup();
    if xs.len() < 2 || ys.len() < 2 || xs.len() * ys.len() != rows.len() {
        return Err(bad());
    }
    let grid = radio::GridSpec::covering(
        [xs[0], ys[0]],
        [xs[xs.len() - 1], ys[ys.len() - 1]],
        xs.len(),
        ys.len(),
    );
    let mut mean = vec![f64::NAN; grid.len()];
    let mut var = vec![f64::NAN; grid.len()];
    for r in &rows {
        let (i, j) = grid.cell_of([r[0], r[1]]).ok_or_else(bad)?;
        let k = grid.index(i, j);
        mean[k] = r[2];
        var[k] = r[3];
    }
    let prior = var
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    RadioMap::from_parts(grid, mean, var, prior.max(1e-9)).ok_or_else(bad)
}
