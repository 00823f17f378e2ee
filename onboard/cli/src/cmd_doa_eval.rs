//! `onboard sim` of a mission with the `doa_evaluation` task set: the DoA evaluation of annex C
//! §3.4 (table 1) with the real controller in the loop.
//!
//! The mission (a UGV driven through a sequence of goals past an AP by the ordinary navigation
//! tasks and the A* planner) runs three times on the same world, paths and seed: with our
//! estimator (world fit), with the reference (finite differences, annex C eqs. 2-3), and with
//! ours while the front-left adapter has failed from the start. The controller's radio task
//! publishes its `DoaReport`s over iceoryx2; an operator-station subscriber counts what arrives,
//! and the reports of the loop outputs are scored against the radio world's ground truth with
//! the metrics of `sim_radio::eval` at every RSS sample: the DoA against the direction of the
//! true local-mean gradient at the robot centre, and sign(<g, v>) against the sign of the change
//! of the filtered centre adapter over the last second (as table 1 did) and against the true
//! local-mean change.

use std::path::Path;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use controller::events::log_event;
use controller::ports::{ControllerPorts, RADIO_BUFFER};
use controller::ugv::{TASK_NAMES, UgvTaskConfig};
use controller::ugv_loop::UgvLoop;
use doa::EstimatorKind;
use doa::ewma::Ewma;
use hal::clock::{nanos_to_secs, secs_to_nanos};
use hal::wifi::AdapterPlacement;
use ipc::{DoaReport, MapUpdate, services};
use serde::Serialize;
use settings::mission::{MissionConfig, TaskName};
use settings::radio::AdapterFailure;
use settings::{ConfigError, RobotConfig};
use sim_hal::{LockstepWorld, UgvWorld};
use sim_radio::SimWifi;
use sim_radio::eval::metrics::{Figures, Tally};

use crate::child::start_planner;
use crate::error::CliError;
use crate::report::{
    FinalTruth, MissionReport, RunFacts, SafeStateLog, create_record, finish_record,
};
use crate::svg::{MissionTrace, write_mission_svg};
use crate::{paths, signals};

/// Speed below which a sample is not scored for sign(<g, v>), m/s (as `sim_radio::eval`).
const MIN_SPEED_MPS: f64 = 0.05;
/// Span of the filtered centre adapter's change, s (as `sim_radio::eval`: 1 s).
const OBSERVED_SPAN_S: f64 = 1.0;
/// The adapter failed in the degraded run (as `sim_radio::eval`).
const FAILED_PLACEMENT: AdapterPlacement = AdapterPlacement::FrontLeft;

/// Targets of the issue, reported (never used to change anything).
const TARGET_ERROR_REDUCTION: f64 = 0.20;
const TARGET_TRUE: [f64; 4] = [0.74, 0.83, 0.82, 0.78];
const TARGET_FAILED_RATIO: f64 = 1.5;

/// The simulated WiFi adapters of a mission (none without `[radio]`); a bad radio section is a
/// configuration error naming the mission file.
pub fn mission_wifi(
    mission_path: &Path,
    mission: &MissionConfig,
    robot: &RobotConfig,
) -> Result<Option<SimWifi>, CliError> {
    SimWifi::from_mission(mission, robot).map_err(|e| {
        CliError::Config(ConfigError::Invalid {
            path: mission_path.to_path_buf(),
            key: e.key,
            reason: e.reason,
        })
    })
}

/// Whether the mission at `mission_path` is a DoA evaluation.
pub fn is_doa_eval(mission_path: &Path) -> Result<bool, CliError> {
    let (mission, _) = settings::load_mission(mission_path)?;
    Ok(mission.tasks.contains(&TaskName::DoaEvaluation))
}

/// One estimator's figures in the mission.
#[derive(Debug, Clone, Serialize)]
pub struct DoaFigures {
    /// `world_fit` or `finite_difference`.
    pub estimator: &'static str,
    /// Adapters failed from the start (placement names).
    pub failed_adapters: Vec<&'static str>,
    /// The figures of annex C §3.4 (see `sim_radio::eval::metrics::Figures`).
    #[serde(flatten)]
    pub figures: Figures,
    /// DoA reports the controller gave out.
    pub reports_published: u64,
    /// DoA reports an operator-station subscriber received over iceoryx2.
    pub reports_received_ipc: u64,
    /// Radio samples the controller gave out.
    pub radio_samples: u64,
    /// Share of scored samples in line of sight of the AP (ground truth).
    pub line_of_sight_fraction: f64,
    /// Mean distance from the AP over the scored samples, m (ground truth).
    pub mean_distance_m: f64,
    /// The run reached every goal without collision.
    pub success: bool,
    /// Most allocations in one cycle of this run.
    pub alloc_per_cycle_max: u64,
    /// Compute time of the radio task, µs (p50, p99, max).
    pub radio_task_us: [f64; 3],
}

/// The targets and whether this run met them.
#[derive(Debug, Clone, Serialize)]
pub struct Targets {
    /// 1 - ours / reference of the mean DoA error.
    pub error_reduction_vs_reference: f64,
    /// At least this.
    pub error_reduction_target: f64,
    /// Met.
    pub error_reduction_met: bool,
    /// Ours: sensitivity, specificity, precision, accuracy against the truth.
    pub ours_true: [f64; 4],
    /// At least these.
    pub ours_true_target: [f64; 4],
    /// Met.
    pub ours_true_met: bool,
    /// Mean error with the failed adapter over ours with all adapters.
    pub failed_error_ratio: f64,
    /// At most this.
    pub failed_error_ratio_target: f64,
    /// Met.
    pub failed_error_ratio_met: bool,
}

#[derive(Serialize)]
struct DoaEvalReport {
    #[serde(flatten)]
    mission: MissionReport,
    doa: DoaFigures,
    doa_reference: DoaFigures,
    doa_one_adapter_failed: DoaFigures,
    targets: Targets,
}

struct Variant {
    estimator: EstimatorKind,
    fail: bool,
}

/// Runs the three variants and prints the report; exit 0 when every run succeeded.
pub fn run(
    mission_path: &Path,
    json: bool,
    record: Option<&Path>,
    svg: Option<&Path>,
) -> Result<ExitCode, CliError> {
    signals::install();
    let (mission, robot) = settings::load_mission(mission_path)?;
    let variants = [
        Variant {
            estimator: EstimatorKind::WorldFit,
            fail: false,
        },
        Variant {
            estimator: EstimatorKind::FiniteDifference,
            fail: false,
        },
        Variant {
            estimator: EstimatorKind::WorldFit,
            fail: true,
        },
    ];
    let mut results = Vec::with_capacity(3);
    let mut trace = MissionTrace::default();
    for (i, v) in variants.iter().enumerate() {
        let (m, r) = variant_configs(mission_path, &mission, &robot, v)?;
        log::info!(
            "doa evaluation run {}: {:?}{}",
            i + 1,
            v.estimator,
            if v.fail {
                ", front-left adapter failed"
            } else {
                ""
            }
        );
        let mut t = MissionTrace::default();
        let rec = if i == 0 { record } else { None };
        let out = run_once(mission_path, &m, &r, rec, &mut t, v)?;
        if i == 0 {
            trace = t;
        }
        results.push(out);
        if signals::stop_requested() {
            return Err(CliError::Runtime("stopped".into()));
        }
    }
    if let Some(p) = svg {
        write_mission_svg(p, &mission, robot.geometry.radius_m, &trace).map_err(|e| {
            CliError::Runtime(format!("{}: cannot write picture: {e}", p.display()))
        })?;
        eprintln!("picture written to {}", p.display());
    }
    let mut it = results.into_iter();
    let (Some((mut report, ours)), Some((_, reference)), Some((_, failed))) =
        (it.next(), it.next(), it.next())
    else {
        return Err(CliError::Runtime("a run is missing".into()));
    };
    report.success = ours.success && reference.success && failed.success;
    report.alloc_per_cycle_max = ours
        .alloc_per_cycle_max
        .max(reference.alloc_per_cycle_max)
        .max(failed.alloc_per_cycle_max);
    let targets = targets(&ours.figures, &reference.figures, &failed.figures);
    eprintln!(
        "doa: mean error ours {:.3} rad, reference {:.3} rad ({:+.1} %), FL failed {:.3} rad (x{:.2}); \
         ours sign vs truth sens {:.3} spec {:.3} prec {:.3} acc {:.3}",
        ours.figures.mean_abs_doa_error_rad,
        reference.figures.mean_abs_doa_error_rad,
        -100.0 * targets.error_reduction_vs_reference,
        failed.figures.mean_abs_doa_error_rad,
        targets.failed_error_ratio,
        targets.ours_true[0],
        targets.ours_true[1],
        targets.ours_true[2],
        targets.ours_true[3],
    );
    let success = report.success;
    report.print(false);
    if json {
        let full = DoaEvalReport {
            mission: report,
            doa: ours,
            doa_reference: reference,
            doa_one_adapter_failed: failed,
            targets,
        };
        match serde_json::to_string(&full) {
            Ok(s) => println!("{s}"),
            Err(e) => return Err(CliError::Runtime(format!("report not serialisable: {e}"))),
        }
    }
    Ok(if success {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

fn variant_configs(
    mission_path: &Path,
    mission: &MissionConfig,
    robot: &RobotConfig,
    v: &Variant,
) -> Result<(MissionConfig, RobotConfig), CliError> {
    let mut r = robot.clone();
    let mut radio = robot.radio_or_default();
    radio.doa.estimator = v.estimator;
    let failed_index = radio.adapter_at(FAILED_PLACEMENT);
    r.radio = Some(radio);
    let mut m = mission.clone();
    if v.fail {
        let (Some(index), Some(mr)) = (failed_index, m.radio.as_mut()) else {
            return Err(CliError::Config(ConfigError::Invalid {
                path: mission_path.to_path_buf(),
                key: "radio".into(),
                reason: "the DoA evaluation needs a front-left adapter and a [radio] section"
                    .into(),
            }));
        };
        mr.wifi.failures.push(AdapterFailure {
            adapter: index,
            at_s: 0.0,
        });
    }
    Ok((m, r))
}

fn targets(ours: &Figures, reference: &Figures, failed: &Figures) -> Targets {
    let reduction = 1.0 - ours.mean_abs_doa_error_rad / reference.mean_abs_doa_error_rad;
    let ours_true = [
        ours.sensitivity_true,
        ours.specificity_true,
        ours.precision_true,
        ours.accuracy_true,
    ];
    let ratio = failed.mean_abs_doa_error_rad / ours.mean_abs_doa_error_rad;
    Targets {
        error_reduction_vs_reference: reduction,
        error_reduction_target: TARGET_ERROR_REDUCTION,
        error_reduction_met: reduction >= TARGET_ERROR_REDUCTION,
        ours_true,
        ours_true_target: TARGET_TRUE,
        ours_true_met: ours_true.iter().zip(TARGET_TRUE).all(|(v, t)| *v >= t),
        failed_error_ratio: ratio,
        failed_error_ratio_target: TARGET_FAILED_RATIO,
        failed_error_ratio_met: ratio <= TARGET_FAILED_RATIO,
    }
}

/// The scoring of one run, fed once per RSS sample (outside the cycle).
struct Scorer {
    tally: Tally,
    los: u64,
    distance_sum: f64,
    centre: Ewma,
    history: Vec<Option<f64>>,
    span: usize,
    link: usize,
}

impl Scorer {
    fn new(robot: &RobotConfig, sample_rate_hz: f64) -> Self {
        let radio = robot.radio_or_default();
        Self {
            tally: Tally::default(),
            los: 0,
            distance_sum: 0.0,
            centre: Ewma::new(radio.doa.ewma_alpha),
            history: Vec::new(),
            span: ((OBSERVED_SPAN_S * sample_rate_hz).round() as usize).max(1),
            link: radio.link_adapter().unwrap_or(0),
        }
    }

    /// One RSS sample at the true pose `[x, y, yaw]` moving forward at `speed`, with the DoA
    /// report of the same cycle, if one came out.
    fn sample(
        &mut self,
        wifi: &SimWifi,
        sample: &ipc::RadioSample,
        report: Option<&DoaReport>,
        pose: [f64; 3],
        speed: f64,
    ) {
        // The operator station's filtered centre adapter (annex C eq. 1).
        let rss = sample
            .rss_dbm
            .get(self.link)
            .copied()
            .map_or(f64::NAN, f64::from);
        self.centre.update(rss);
        let now = sample.stamp_ns;
        let Some(ap) = wifi.reported_ap() else {
            return;
        };
        let w = wifi.world();
        let [x, y, yaw] = pose;
        let Some(g) = w.local_mean_gradient(ap, [x, y], now) else {
            return;
        };
        let truth = g[1].atan2(g[0]);
        self.los += u64::from(w.line_of_sight(ap, [x, y], now));
        if let Some(p) = w.ap_position(ap, now) {
            self.distance_sum += (x - p[0]).hypot(y - p[1]);
        }
        self.history.push(self.centre.value());
        let observed = match (
            self.history.last().copied().flatten(),
            self.history.len().checked_sub(self.span + 1),
        ) {
            (Some(now_v), Some(i)) => {
                self.history[i].and_then(|then| (now_v != then).then_some(now_v > then))
            }
            _ => None,
        };
        let valid = report.filter(|r| r.status == 0);
        self.tally.epoch(valid.map(|r| {
            (
                doa::angle::angle_between(r.doa_robot_rad + yaw, truth),
                r.confidence,
            )
        }));
        if let Some(r) = valid
            && speed.abs() > MIN_SPEED_MPS
        {
            let predicted = r.gradient_robot.x * speed > 0.0;
            let true_rise = speed * (g[0] * yaw.cos() + g[1] * yaw.sin()) > 0.0;
            self.tally.sign(predicted, observed, true_rise);
        }
    }
}

fn placement_name(p: AdapterPlacement) -> &'static str {
    match p {
        AdapterPlacement::FrontRight => "front_right",
        AdapterPlacement::FrontLeft => "front_left",
        AdapterPlacement::BackRight => "back_right",
        AdapterPlacement::BackLeft => "back_left",
        AdapterPlacement::Centre => "centre",
    }
}

fn run_once(
    mission_path: &Path,
    mission: &MissionConfig,
    robot: &RobotConfig,
    record: Option<&Path>,
    trace: &mut MissionTrace,
    variant: &Variant,
) -> Result<(MissionReport, DoaFigures), CliError> {
    let ns = paths::run_namespace();
    let iox_cfg = paths::iceoryx2_config(mission_path);
    let node = ipc::open_node(
        &format!("controller-{}", std::process::id()),
        iox_cfg.as_deref(),
    )?;
    let mut ports = ControllerPorts::open(&node, iox_cfg.as_deref(), &ns, &robot.name)?;
    // The operator station's end of the DoA service.
    let operator =
        ipc::node::subscriber::<DoaReport>(&node, &ns, &robot.name, services::DOA, RADIO_BUFFER)?;
    let map_pub =
        ipc::node::publisher::<MapUpdate>(&node, &ns, &robot.name, services::MAP_UPDATE, 8)?;
    let mut planner = start_planner(mission_path, &ns, &mut ports)?;

    let config = UgvTaskConfig::new(robot, &mission.goals);
    let mut sink = create_record(record, mission, &config)?;
    let world = LockstepWorld::new(UgvWorld::new(mission, robot));
    let sim = mission_wifi(mission_path, mission, robot)?;
    let sample_rate = mission
        .radio
        .as_ref()
        .map_or(5.0, |r| r.wifi.sample_rate_hz);
    let failed_adapters = mission.radio.as_ref().map_or(Vec::new(), |r| {
        let adapters = robot.radio_or_default().adapters;
        r.wifi
            .failures
            .iter()
            .filter(|f| f.at_s <= 0.0)
            .filter_map(|f| adapters.get(f.adapter).map(|a| placement_name(a.placement)))
            .collect()
    });
    let mut lp = UgvLoop::new(
        world.clock(),
        world.base(),
        world.wifi(sim),
        &config,
        sink.is_some(),
        false,
    );
    let mut scorer = Scorer::new(robot, sample_rate);
    let reply_wait = Duration::from_millis(mission.sim.planner_reply_wait_ms);
    let duration_ns = secs_to_nanos(mission.duration_s);
    let period_s = nanos_to_secs(config.period_ns);
    let mut safe = SafeStateLog::default();
    let mut planner_responsive = true;
    let mut map_epoch = 0u64;
    let mut plans_received = 0u64;
    let mut time_to_goal = None;
    let (mut published, mut received, mut samples) = (0u64, 0u64, 0u64);
    let mut last_pose: Option<[f64; 3]> = None;
    let wall = Instant::now();

    loop {
        let now = world.with(0, |w| w.now());
        let mut expect_epoch = None;
        for event in world.with(Vec::new(), |w| w.take_fired_events()) {
            map_epoch += 1;
            trace.added.extend(event.circles.iter().copied());
            if map_pub
                .send_copy(sim_hal::hil::map_update(map_epoch, &event.circles))
                .is_err()
            {
                log::warn!("map update {map_epoch} not delivered");
            }
            expect_epoch = Some(map_epoch);
        }
        if let Some(ep) = expect_epoch
            && planner_responsive
        {
            let e = controller::ports::Expectation {
                map_epoch: Some(ep),
                ..Default::default()
            };
            planner_responsive = ports.wait_for(&e, reply_wait);
        }

        lp.cycle(&mut ports);

        // Ground truth at the cycle's read (the world has not moved since).
        let t = world.with(sim_hal::Truth::default(), |w| w.truth());
        let pose = [t.x_m, t.y_m, t.yaw_rad];
        let speed = last_pose.map_or(0.0, |p| {
            ((pose[0] - p[0]) * p[2].cos() + (pose[1] - p[1]) * p[2].sin()) / period_s
        });
        last_pose = Some(pose);
        let out = *lp.outputs();
        if out.doa.is_some() {
            published += 1;
        }
        if let (Some(s), Some(wifi)) = (out.radio_sample.as_ref(), lp.wifi().sim()) {
            samples += 1;
            scorer.sample(wifi, s, out.doa.as_ref(), pose, speed);
        }
        while let Ok(Some(_)) = operator.receive() {
            received += 1;
        }
        if let Some(plan) = &lp.inputs().plan {
            plans_received += 1;
            if !plan.path().is_empty() {
                trace
                    .plans
                    .push(plan.path().iter().map(|p| (p.x, p.y)).collect());
            }
        }
        if now.is_multiple_of(100_000_000) {
            trace.driven.push((t.x_m, t.y_m));
        }
        if lp.inputs().pong.is_some() {
            planner_responsive = true;
        }
        if let (Some(s), Some(f)) = (sink.as_mut(), lp.frame()) {
            s.wait_for_room();
            s.push(f);
        }
        for e in lp.events().as_slice() {
            log_event(e, &TASK_NAMES);
        }
        lp.clear_events();
        safe.observe(out.state.safe_state, period_s);
        if out.state.mission_complete != 0 {
            time_to_goal = Some(nanos_to_secs(now));
            break;
        }
        if now >= duration_ns || signals::stop_requested() {
            break;
        }
        let expect = lp.expectation();
        if planner_responsive && !expect.is_empty() && !ports.wait_for(&expect, reply_wait) {
            log::warn!(
                "planner did not answer within {reply_wait:?}: the world goes on without it"
            );
            planner_responsive = false;
        }
        lp.sleep();
    }
    lp.stop_base();
    planner.stop();
    // The operator station drains what is still in flight.
    let until = Instant::now() + Duration::from_millis(300);
    while Instant::now() < until && received < published {
        while let Ok(Some(_)) = operator.receive() {
            received += 1;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let record_info = finish_record(sink, record)?;
    let t = world.with(sim_hal::Truth::default(), |w| w.truth());
    let facts = RunFacts {
        mode: "sim",
        sim_time_s: nanos_to_secs(t.now_ns),
        wall_time_s: wall.elapsed().as_secs_f64(),
        reached_goal: lp.tasks().mission_complete(),
        goals_reached: lp.outputs().state.goal_index,
        time_to_goal_s: time_to_goal,
        safe_state: safe,
        plans_received,
        planner_restarts: planner.restarts(),
    };
    let truth = FinalTruth {
        x_m: t.x_m,
        y_m: t.y_m,
        collisions: t.collisions,
        min_clearance_m: t.min_clearance_m,
        path_length_m: t.path_length_m,
    };
    let stats = lp.stats().summary(&TASK_NAMES, &config.budgets_ns);
    let radio_task_us = stats
        .tasks
        .iter()
        .find(|t| t.name == "radio")
        .map_or([f64::NAN; 3], |t| {
            [t.compute_us.p50, t.compute_us.p99, t.compute_us.max]
        });
    let report = MissionReport::new(mission, facts, truth, stats, record_info);
    let figures = DoaFigures {
        estimator: match variant.estimator {
            EstimatorKind::WorldFit => "world_fit",
            EstimatorKind::FiniteDifference => "finite_difference",
        },
        failed_adapters,
        figures: scorer.tally.figures(),
        reports_published: published,
        reports_received_ipc: received,
        radio_samples: samples,
        line_of_sight_fraction: scorer.los as f64 / scorer.history.len().max(1) as f64,
        mean_distance_m: scorer.distance_sum / scorer.history.len().max(1) as f64,
        success: report.success,
        alloc_per_cycle_max: report.alloc_per_cycle_max,
        radio_task_us,
    };
    Ok((report, figures))
}
