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

use std::time::{Duration, Instant};

use doa::EstimatorKind;
use doa::ewma::Ewma;
use hal::clock::nanos_to_secs;
use hal::wifi::AdapterPlacement;
use iceoryx2::port::subscriber::Subscriber;
use ipc::{DoaReport, RadioSample, Transport};
use runtime::SlotRef;
use serde::Serialize;
use settings::mission::MissionConfig;
use settings::radio::AdapterFailure;
use settings::{ConfigError, RobotConfig};
use sim_hal::{LockstepClock, Truth};
use sim_radio::SimWifi;
use sim_radio::eval::metrics::{Figures, Tally};

use super::navigation::{NavigationRun, run_lockstep};
use super::ugv::{CycleObserver, MissionFiles, need_slot};
use crate::driver::Loop;
use crate::error::MissionError;
use crate::report::MissionReport;
use crate::run_sim::{PictureTarget, SimOptions};
use crate::sim::SharedWifi;
use runtime::ipc_ports::IpcSetup;

/// Speed below which a sample is not scored for sign(<g, v>), m/s (as `sim_radio::eval`).
const MIN_SPEED_MPS: f64 = 0.05;
/// Span of the filtered centre adapter's change, s (as `sim_radio::eval`: 1 s).
const OBSERVED_SPAN_S: f64 = 1.0;
/// The adapter failed in the degraded run (as `sim_radio::eval`).
const FAILED_PLACEMENT: AdapterPlacement = AdapterPlacement::FrontLeft;

/// Targets of the issue, reported (never used to change anything): issue 10 part 5 asks for our
/// error at least 15 % below the reference's in every cell of the matrix.
pub(super) const TARGET_ERROR_REDUCTION: f64 = 0.15;
pub(super) const TARGET_TRUE: [f64; 4] = [0.74, 0.83, 0.82, 0.78];
pub(super) const TARGET_FAILED_RATIO: f64 = 1.5;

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
    /// The oracle's figures on the same samples: the DoA of the noise-free local-mean gradient
    /// (error 0 by definition), scored as table 1 against the filtered centre adapter.
    #[serde(skip)]
    pub oracle: Figures,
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
    doa_oracle: Figures,
    doa_reference: DoaFigures,
    doa_one_adapter_failed: DoaFigures,
    targets: Targets,
}

pub(super) struct Variant {
    pub(super) run: &'static str,
    pub(super) estimator: EstimatorKind,
    pub(super) fail: bool,
}

/// The three variants of every evaluation: ours, the reference, ours with one adapter failed.
pub(super) const VARIANTS: [Variant; 3] = [
    Variant {
        run: "doa",
        estimator: EstimatorKind::WorldFit,
        fail: false,
    },
    Variant {
        run: "doa_reference",
        estimator: EstimatorKind::FiniteDifference,
        fail: false,
    },
    Variant {
        run: "doa_one_adapter_failed",
        estimator: EstimatorKind::WorldFit,
        fail: true,
    },
];

/// Runs the three variants and prints the report; true when every run succeeded.
pub fn run(
    files: &MissionFiles,
    o: &SimOptions,
    picture: Option<&PictureTarget>,
) -> Result<bool, MissionError> {
    if let Some(matrix) = &files.mission.doa_matrix {
        if o.record.is_some() || picture.is_some() {
            return Err(MissionError::Usage(
                "a mission with [doa_matrix] is neither recorded nor drawn: drop --record and --svg"
                    .into(),
            ));
        }
        return super::doa_matrix::run(files, matrix, o.json);
    }
    let variants = &VARIANTS;
    let mut record = crate::recording::create(o.record.as_deref(), &files.mission)?;
    let mut results = Vec::with_capacity(3);
    for (i, v) in variants.iter().enumerate() {
        let (m, r) = variant_configs(files, &files.mission, v)?;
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
        let out = run_once(files, &m, &r, record.as_mut(), v, v.run)?;
        let interrupted = out.0.report.interrupted;
        results.push(out);
        if interrupted {
            break;
        }
    }
    let record_info = record.map(|r| r.finish()).transpose()?;
    if results.len() < 3 {
        // Interrupted: report what was observed, and nothing more.
        let (mut run, figures) = results.remove(0);
        run.report.record = record_info;
        run.report.success = false;
        run.report.print(o.json);
        eprintln!(
            "interrupted after {} of 3 runs (mean DoA error {:.3} rad in the first)",
            results.len() + 1,
            figures.figures.mean_abs_doa_error_rad
        );
        return Ok(false);
    }
    if let Some(p) = picture {
        p.write(&pictures::mission_picture(
            &files.mission,
            files.robot.geometry.radius_m,
            &results[0].0.trace,
        ))?;
    }
    let mut it = results.into_iter();
    let (Some((ours_run, ours)), Some((ref_run, reference)), Some((failed_run, failed))) =
        (it.next(), it.next(), it.next())
    else {
        return Err(MissionError::Runtime("a run is missing".into()));
    };
    let mut report = ours_run.report;
    report.success = ours.success && reference.success && failed.success;
    report.alloc_per_cycle_max = report
        .alloc_per_cycle_max
        .max(ref_run.report.alloc_per_cycle_max)
        .max(failed_run.report.alloc_per_cycle_max);
    report.record = record_info;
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
    if o.json {
        let full = DoaEvalReport {
            mission: report,
            doa_oracle: ours.oracle,
            doa: ours,
            doa_reference: reference,
            doa_one_adapter_failed: failed,
            targets,
        };
        match serde_json::to_string(&full) {
            Ok(s) => println!("{s}"),
            Err(e) => {
                return Err(MissionError::Runtime(format!(
                    "report not serialisable: {e}"
                )));
            }
        }
    }
    Ok(success)
}

/// The mission and robot of a variant: the radio task's estimator, and a failed front-left
/// adapter from the start.
pub(super) fn variant_configs(
    files: &MissionFiles,
    mission: &MissionConfig,
    v: &Variant,
) -> Result<(MissionConfig, RobotConfig), MissionError> {
    let mut r = files.robot.clone();
    let radio_task = r
        .graph
        .tasks
        .iter_mut()
        .find(|t| t.kind == "radio")
        .ok_or_else(|| {
            MissionError::Usage(format!(
                "{}: a doa_evaluation mission needs a radio task in the robot's graph",
                files.robot_path.display()
            ))
        })?;
    radio_task.config.insert(
        "estimator".into(),
        toml::Value::String(
            match v.estimator {
                EstimatorKind::WorldFit => "world_fit",
                EstimatorKind::FiniteDifference => "finite_difference",
            }
            .into(),
        ),
    );
    let failed_index = r.radio_or_default().adapter_at(FAILED_PLACEMENT);
    let mut m = mission.clone();
    m.doa_matrix = None;
    if v.fail {
        let (Some(index), Some(mr)) = (failed_index, m.radio.as_mut()) else {
            return Err(MissionError::Config(ConfigError::Invalid {
                path: files.mission_path.clone(),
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

pub(super) fn targets(ours: &Figures, reference: &Figures, failed: &Figures) -> Targets {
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
    /// The bound: sign(<grad R, v>) of the simulator's noise-free local-mean field.
    oracle: Tally,
    los: u64,
    distance_sum: f64,
    centre: Ewma,
    history: Vec<Option<f64>>,
    span: usize,
    link: usize,
}

impl Scorer {
    fn new(robot: &RobotConfig, ewma_alpha: f64, sample_rate_hz: f64) -> Self {
        let radio = robot.radio_or_default();
        Self {
            tally: Tally::default(),
            oracle: Tally::default(),
            los: 0,
            distance_sum: 0.0,
            centre: Ewma::new(ewma_alpha),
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
        sample: &RadioSample,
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
        let true_rise = speed * (g[0] * yaw.cos() + g[1] * yaw.sin()) > 0.0;
        self.oracle.epoch(Some((0.0, 1.0)));
        if speed.abs() > MIN_SPEED_MPS {
            self.oracle.sign(true_rise, observed, true_rise);
        }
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
            self.tally.sign(predicted, observed, true_rise);
        }
    }
}

/// The radio task's samples and DoA reports.
type RadioSlots = (SlotRef<Option<RadioSample>>, SlotRef<Option<DoaReport>>);

/// The operator station and the scoring beside the lock-step loop.
struct DoaObserver {
    /// The operator station's end of the DoA service, and its node.
    operator: Option<(Subscriber<Transport, DoaReport, ()>, ipc::IpcNode)>,
    slots: Option<RadioSlots>,
    scorer: Scorer,
    period_s: f64,
    last_pose: Option<[f64; 3]>,
    published: u64,
    received: u64,
    samples: u64,
}

impl DoaObserver {
    fn drain(&mut self) {
        if let Some((op, _)) = &self.operator {
            while let Ok(Some(_)) = op.receive() {
                self.received += 1;
            }
        }
    }

    /// The operator station drains what is still in flight (after the run).
    fn after_run(&mut self) {
        let until = Instant::now() + Duration::from_millis(300);
        while Instant::now() < until && self.received < self.published {
            self.drain();
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

impl CycleObserver for DoaObserver {
    fn start(
        &mut self,
        lp: &Loop<LockstepClock>,
        files: &MissionFiles,
        setup: &IpcSetup,
    ) -> Result<(), MissionError> {
        self.slots = Some((
            need_slot(lp, files, "radio.sample", "radio samples (a radio task)")?,
            need_slot(lp, files, "radio.doa", "DoA reports (a radio task)")?,
        ));
        let node = ipc::open_node(
            &format!("operator-{}", std::process::id()),
            setup.config.as_deref(),
        )?;
        let sub = ipc::catalogue::DOA.subscriber(&node, &setup.namespace, &setup.robot)?;
        self.operator = Some((sub, node));
        Ok(())
    }

    fn after_cycle(&mut self, lp: &Loop<LockstepClock>, t: &Truth, wifi: &SharedWifi) {
        let Some((sample_slot, doa_slot)) = self.slots else {
            return;
        };
        let pose = [t.x_m, t.y_m, t.yaw_rad];
        let speed = self.last_pose.map_or(0.0, |p| {
            ((pose[0] - p[0]) * p[2].cos() + (pose[1] - p[1]) * p[2].sin()) / self.period_s
        });
        self.last_pose = Some(pose);
        let doa = lp.read(doa_slot).and_then(|d| *d);
        if doa.is_some() {
            self.published += 1;
        }
        let sample = lp.read(sample_slot).and_then(|s| *s);
        if let (Some(s), Some(w)) = (sample, wifi.get())
            && let Some(sim) = w.sim()
        {
            self.samples += 1;
            self.scorer.sample(sim, &s, doa.as_ref(), pose, speed);
        }
        self.drain();
    }
}

pub(super) fn run_once(
    files: &MissionFiles,
    mission: &MissionConfig,
    robot: &RobotConfig,
    record: Option<&mut crate::recording::Recording>,
    variant: &Variant,
    run_name: &str,
) -> Result<(NavigationRun, DoaFigures), MissionError> {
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
            .filter_map(|f| adapters.get(f.adapter).map(|a| a.placement.name()))
            .collect()
    });
    let ewma_alpha = radio_section(robot)?.ewma_alpha;
    let mut obs = DoaObserver {
        operator: None,
        slots: None,
        scorer: Scorer::new(robot, ewma_alpha, sample_rate),
        period_s: nanos_to_secs(robot.period_ns()),
        last_pose: None,
        published: 0,
        received: 0,
        samples: 0,
    };
    let run = run_lockstep(files, mission, robot, run_name, record, &mut obs)?;
    obs.after_run();
    let scored = obs.scorer.history.len().max(1) as f64;
    let report = &run.report;
    let figures = DoaFigures {
        estimator: match variant.estimator {
            EstimatorKind::WorldFit => "world_fit",
            EstimatorKind::FiniteDifference => "finite_difference",
        },
        failed_adapters,
        figures: obs.scorer.tally.figures(),
        oracle: obs.scorer.oracle.figures(),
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
    Ok((run, figures))
}

/// The radio task's DoA settings in `robot`'s graph.
fn radio_section(robot: &RobotConfig) -> Result<doa::DoaConfig, MissionError> {
    let t = robot
        .graph
        .tasks
        .iter()
        .find(|t| t.kind == "radio")
        .ok_or_else(|| MissionError::Usage("the robot's graph has no radio task".into()))?;
    runtime::task::read_section(&t.config).map_err(|e| {
        MissionError::Usage(format!("the radio task's config: {}: {}", e.key, e.reason))
    })
}
