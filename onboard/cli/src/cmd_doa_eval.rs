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

use controller::ports::RADIO_BUFFER;
use doa::EstimatorKind;
use doa::ewma::Ewma;
use hal::clock::nanos_to_secs;
use hal::wifi::AdapterPlacement;
use iceoryx2::port::subscriber::Subscriber;
use ipc::{DoaReport, IpcNode, Transport, services};
use pictures::{MissionTrace, mission_picture};
use serde::Serialize;
use settings::mission::{MissionConfig, TaskName};
use settings::radio::AdapterFailure;
use settings::{ConfigError, RobotConfig};
use sim_radio::SimWifi;
use sim_radio::eval::metrics::{Figures, Tally};

use crate::cmd_sim::{CycleObserver, SimLoop, run_lockstep};
use crate::error::CliError;
use crate::report::MissionReport;
use crate::signals;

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
        pictures::write(
            p,
            &mission_picture(&mission, robot.geometry.radius_m, &trace),
        )
        .map_err(|e| CliError::Runtime(format!("cannot write picture: {e}")))?;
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
    Ok(crate::error::outcome(success))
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

/// The operator station and the scoring beside the lock-step loop.
struct DoaObserver {
    operator: Option<Subscriber<Transport, DoaReport, ()>>,
    scorer: Scorer,
    period_s: f64,
    last_pose: Option<[f64; 3]>,
    published: u64,
    received: u64,
    samples: u64,
}

impl DoaObserver {
    fn drain(&mut self) {
        if let Some(op) = &self.operator {
            while let Ok(Some(_)) = op.receive() {
                self.received += 1;
            }
        }
    }
}

impl CycleObserver for DoaObserver {
    fn open(&mut self, node: &IpcNode, namespace: &str, robot: &str) -> Result<(), CliError> {
        // The operator station's end of the DoA service.
        self.operator = Some(ipc::node::subscriber::<DoaReport>(
            node,
            namespace,
            robot,
            services::DOA,
            RADIO_BUFFER,
        )?);
        Ok(())
    }

    fn after_cycle(&mut self, lp: &SimLoop, t: &sim_hal::Truth) {
        let pose = [t.x_m, t.y_m, t.yaw_rad];
        let speed = self.last_pose.map_or(0.0, |p| {
            ((pose[0] - p[0]) * p[2].cos() + (pose[1] - p[1]) * p[2].sin()) / self.period_s
        });
        self.last_pose = Some(pose);
        let out = lp.outputs();
        if out.doa.is_some() {
            self.published += 1;
        }
        if let (Some(s), Some(wifi)) = (out.radio_sample.as_ref(), lp.wifi().sim()) {
            self.samples += 1;
            self.scorer.sample(wifi, s, out.doa.as_ref(), pose, speed);
        }
        self.drain();
    }

    fn after_run(&mut self) {
        // The operator station drains what is still in flight.
        let until = Instant::now() + Duration::from_millis(300);
        while Instant::now() < until && self.received < self.published {
            self.drain();
            std::thread::sleep(Duration::from_millis(5));
        }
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
    let mut obs = DoaObserver {
        operator: None,
        scorer: Scorer::new(robot, sample_rate),
        period_s: nanos_to_secs(robot.period_ns()),
        last_pose: None,
        published: 0,
        received: 0,
        samples: 0,
    };
    let report = run_lockstep(mission_path, mission, robot, record, trace, &mut obs)?;
    let scored = obs.scorer.history.len().max(1) as f64;
    let figures = DoaFigures {
        estimator: match variant.estimator {
            EstimatorKind::WorldFit => "world_fit",
            EstimatorKind::FiniteDifference => "finite_difference",
        },
        failed_adapters,
        figures: obs.scorer.tally.figures(),
        reports_published: obs.published,
        reports_received_ipc: obs.received,
        radio_samples: obs.samples,
        line_of_sight_fraction: obs.scorer.los as f64 / scored,
        mean_distance_m: obs.scorer.distance_sum / scored,
        success: report.success,
        alloc_per_cycle_max: report.alloc_per_cycle_max,
        radio_task_us: report
            .stats
            .tasks
            .iter()
            .find(|t| t.name == "radio")
            .map_or([f64::NAN; 3], |t| {
                [t.compute_us.p50, t.compute_us.p99, t.compute_us.max]
            }),
    };
    Ok((report, figures))
}
