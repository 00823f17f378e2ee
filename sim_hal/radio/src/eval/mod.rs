//! Scores the DoA estimators on teleoperation-style drives past an AP (annex C §3.4, table 1).
//!
//! Each trial drives a seeded operator ([`paths::Driver`]) around one AP in a world with walls.
//! Every estimator sees the same world, drive and noise: the reference finite differences and
//! our world fit on the full adapter set, and our world fit once more on a second, identically
//! seeded adapter set whose FL adapter has failed from the start. At every RSS sample epoch the
//! valid estimates are scored against the direction of the true local-mean gradient at the robot
//! centre; while the robot drives, sign(<g, v>) is scored against the sign of the filtered centre
//! adapter's change over the last second (as table 1 did with the real robot) and against the sign
//! of the true local-mean change `<grad R, v>`.
//!
//! It lives here, beside the world, because it needs the ground truth that onboard code must never
//! read; `examples/doa_eval.rs` prints its report as JSON.

pub mod metrics;
pub mod paths;

use doa::{Doa, DoaConfig, EstimatorKind};
use hal::base::Odometry;
use hal::clock::secs_to_nanos;
use hal::wifi::{AdapterPlacement, WifiAdapters, WifiReadings};
use serde::{Deserialize, Serialize};

use crate::config::{ApConfig, ConfigError, SimWifiConfig, WallConfig, WorldConfig};
use crate::rng::{stream, sub_seed};
use crate::sim_wifi::SimWifi;
use crate::world::RadioWorld;
use metrics::{Figures, Tally};
use paths::{DriveConfig, Driver};

/// What to evaluate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EvalConfig {
    /// Seed of the worlds, drives and noise.
    pub seed: u64,
    /// Trials (annex C §3.4 had eight).
    pub trials: usize,
    /// Length of one trial, s.
    pub trial_duration_s: f64,
    /// Control-loop rate the DoA runs at, Hz (our choice: 20 Hz, four cycles per RSS sample).
    pub control_rate_hz: f64,
    /// Speed below which an epoch is not scored for sign(<g, v>), m/s.
    pub min_speed_mps: f64,
    /// Span of the filtered centre adapter's change, s (our choice: 1 s).
    pub observed_span_s: f64,
    /// The world; each trial reseeds it from `seed`. Its first AP is the one driven around.
    pub world: WorldConfig,
    /// The adapters.
    pub wifi: SimWifiConfig,
    /// The DoA task (the estimator field is overridden per run).
    pub doa: DoaConfig,
    /// The drives.
    pub drive: DriveConfig,
    /// The adapter failed in the degraded run.
    pub failed: AdapterPlacement,
}

/// The evaluation world: one AP with a building corner and a partition near it (our choice: a
/// mix of line-of-sight and walled-off regions within the drive area).
pub fn default_world() -> WorldConfig {
    let wall = |x0_m, y0_m, x1_m, y1_m| WallConfig {
        x0_m,
        y0_m,
        x1_m,
        y1_m,
        attenuation_db: 6.0,
    };
    WorldConfig {
        seed: 0,
        radio: crate::config::RadioParams::default(),
        aps: vec![ApConfig {
            name: "ap1".into(),
            bssid: [0x02, 0, 0, 0, 0, 0x01],
            network: 0,
            x_m: 0.0,
            y_m: 0.0,
            rss_d0_dbm: -40.0,
            events: Vec::new(),
        }],
        walls: vec![
            wall(-8.0, 5.0, 4.0, 5.0),
            wall(6.0, -10.0, 6.0, 1.0),
            wall(-12.0, -6.0, -4.0, -6.0),
        ],
    }
}

impl Default for EvalConfig {
    fn default() -> Self {
        Self {
            seed: 1,
            trials: 8,
            trial_duration_s: 180.0,
            control_rate_hz: 20.0,
            min_speed_mps: 0.05,
            observed_span_s: 1.0,
            world: default_world(),
            wifi: SimWifiConfig::default(),
            doa: DoaConfig::default(),
            drive: DriveConfig::default(),
            failed: AdapterPlacement::FrontLeft,
        }
    }
}

/// The figures of one evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    /// Trials run.
    pub trials: usize,
    /// Simulated time in total, s.
    pub duration_s: f64,
    /// The reference (annex C eqs. 2-3), all adapters.
    pub baseline: Figures,
    /// Ours, all adapters.
    pub world_fit: Figures,
    /// Ours with the failed adapter.
    pub world_fit_failed: Figures,
    /// Share of epochs the reference gives an estimate with the failed adapter (it needs all four corners).
    pub baseline_failed_valid_fraction: f64,
    /// Share of epochs in line of sight of the AP.
    pub line_of_sight_fraction: f64,
    /// Mean distance from the AP, m.
    pub mean_distance_m: f64,
}

/// What one scored sample epoch looked like, for plots and diagnosis.
#[derive(Debug, Clone, Copy)]
pub struct EpochTrace {
    /// Trial index.
    pub trial: usize,
    /// Mission time, s.
    pub t_s: f64,
    /// The robot's true motion.
    pub motion: paths::Motion,
    /// Distance to the AP, m.
    pub distance_m: f64,
    /// Line of sight to the AP.
    pub line_of_sight: bool,
    /// True local-mean gradient at the robot centre, world frame, dB/m.
    pub true_gradient: [f64; 2],
    /// Outputs of: baseline, world fit, world fit degraded, baseline degraded.
    pub outputs: [doa::DoaOutput; 4],
}

struct Run {
    doa: Doa,
    tally: Tally,
}

/// Runs the evaluation.
pub fn run(cfg: &EvalConfig) -> Result<EvalReport, ConfigError> {
    run_traced(cfg, |_| {})
}

/// Runs the evaluation and hands every scored epoch to `trace`.
pub fn run_traced(
    cfg: &EvalConfig,
    mut trace: impl FnMut(&EpochTrace),
) -> Result<EvalReport, ConfigError> {
    let failed_index = cfg
        .wifi
        .adapters
        .iter()
        .position(|a| a.placement == cfg.failed);
    let doa_err = |e: doa::ConfigError| ConfigError {
        key: format!("doa.{}", e.key),
        reason: e.reason.into(),
    };
    let make = |kind| {
        Doa::new(&DoaConfig {
            estimator: kind,
            ..cfg.doa.clone()
        })
        .map_err(doa_err)
    };
    let mut runs = [
        Run {
            doa: make(EstimatorKind::FiniteDifference)?,
            tally: Tally::default(),
        },
        Run {
            doa: make(EstimatorKind::WorldFit)?,
            tally: Tally::default(),
        },
        Run {
            doa: make(EstimatorKind::WorldFit)?,
            tally: Tally::default(),
        },
        Run {
            doa: make(EstimatorKind::FiniteDifference)?,
            tally: Tally::default(),
        },
    ];
    let dt = 1.0 / cfg.control_rate_hz;
    let steps = (cfg.trial_duration_s * cfg.control_rate_hz).round() as usize;
    let span = ((cfg.observed_span_s * cfg.wifi.sample_rate_hz).round() as usize).max(1);
    let (mut los, mut dist, mut epochs) = (0u64, 0.0, 0u64);
    for trial in 0..cfg.trials {
        let world_cfg = WorldConfig {
            seed: sub_seed(cfg.seed, 2 * trial as u64),
            ..cfg.world.clone()
        };
        let world = RadioWorld::new(&world_cfg)?;
        let wifi_cfg = SimWifiConfig {
            seed: sub_seed(cfg.seed, 2 * trial as u64 + 1),
            ..cfg.wifi.clone()
        };
        let mut full = SimWifi::new(world.clone(), &wifi_cfg)?;
        let mut degraded = SimWifi::new(world, &wifi_cfg)?;
        if let Some(i) = failed_index {
            degraded.fail_adapter(i, 0);
        }
        let centre = full.world().ap_position(0, 0).unwrap_or([0.0, 0.0]);
        let mut driver = Driver::new(&cfg.drive, centre, stream(cfg.seed, 1000 + trial as u64));
        for r in runs.iter_mut() {
            r.doa.reset();
        }
        let link = full.link_index();
        let (mut ra, mut rb) = (WifiReadings::default(), WifiReadings::default());
        let mut last_stamp = None;
        let mut history: Vec<Option<f64>> = Vec::with_capacity(steps);
        for k in 0..steps {
            let now = secs_to_nanos(k as f64 * dt);
            let m = driver.step(dt);
            let [x, y, yaw] = m.pose;
            full.set_pose(x, y, yaw, now);
            degraded.set_pose(x, y, yaw, now);
            full.read_all(now, &mut ra);
            degraded.read_all(now, &mut rb);
            let odom = Odometry {
                x_m: x,
                y_m: y,
                yaw_rad: yaw,
                linear_mps: m.linear_mps,
                angular_radps: m.angular_radps,
            };
            let outs = [
                runs[0].doa.update(now, &odom, &ra),
                runs[1].doa.update(now, &odom, &ra),
                runs[2].doa.update(now, &odom, &rb),
                runs[3].doa.update(now, &odom, &rb),
            ];
            let stamp = ra.adapters[link].stamp_ns;
            if last_stamp == Some(stamp) {
                continue;
            }
            last_stamp = Some(stamp);
            let Some(ap) = full.reported_ap() else {
                continue;
            };
            let w = full.world();
            let (Some(g), Some(pos)) = (
                w.local_mean_gradient(ap, [x, y], now),
                w.ap_position(ap, now),
            ) else {
                continue;
            };
            epochs += 1;
            los += u64::from(w.line_of_sight(ap, [x, y], now));
            dist += (x - pos[0]).hypot(y - pos[1]);
            let truth = g[1].atan2(g[0]);
            trace(&EpochTrace {
                trial,
                t_s: k as f64 * dt,
                motion: m,
                distance_m: (x - pos[0]).hypot(y - pos[1]),
                line_of_sight: w.line_of_sight(ap, [x, y], now),
                true_gradient: g,
                outputs: outs,
            });
            // The filtered centre adapter (EWMA of eq. 1), and its change over the last span.
            history.push(runs[0].doa.front_end().ewma(link, now));
            let observed = match (
                history.last().copied().flatten(),
                history.len().checked_sub(span + 1),
            ) {
                (Some(now_v), Some(i)) => {
                    history[i].and_then(|then| (now_v != then).then_some(now_v > then))
                }
                _ => None,
            };
            let moving = m.linear_mps.abs() > cfg.min_speed_mps;
            let true_rise = m.linear_mps * (g[0] * yaw.cos() + g[1] * yaw.sin()) > 0.0;
            for (r, o) in runs.iter_mut().zip(outs) {
                let valid = o.is_valid();
                r.tally.epoch(valid.then(|| {
                    (
                        doa::angle::angle_between(o.doa_robot_rad + yaw, truth),
                        o.confidence,
                    )
                }));
                if valid && moving {
                    // <g, v> with v along the robot's x axis: the forward gradient times the speed.
                    let predicted = o.gradient_db_per_m[0] * m.linear_mps > 0.0;
                    r.tally.sign(predicted, observed, true_rise);
                }
            }
        }
    }
    let epochs_f = epochs.max(1) as f64;
    Ok(EvalReport {
        trials: cfg.trials,
        duration_s: cfg.trials as f64 * cfg.trial_duration_s,
        baseline: runs[0].tally.figures(),
        world_fit: runs[1].tally.figures(),
        world_fit_failed: runs[2].tally.figures(),
        baseline_failed_valid_fraction: runs[3].tally.figures().valid_fraction,
        line_of_sight_fraction: los as f64 / epochs_f,
        mean_distance_m: dist / epochs_f,
    })
}
