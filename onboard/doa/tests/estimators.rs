//! Both estimators against synthetic linear RSS fields, with and without a failed adapter.

mod common;

use common::{Synth, angle_err, odom, weave};
use doa::{AntennaPattern, Doa, DoaConfig, DoaStatus, EstimatorKind};

const SAMPLE_EVERY: usize = 4; // 5 Hz samples in a 20 Hz control loop

/// A straight drive at 0.3 m/s heading 0.7 rad.
fn straight(t: f64) -> [f64; 3] {
    [0.3 * t * 0.7_f64.cos(), 0.3 * t * 0.7_f64.sin(), 0.7]
}

/// Runs `cfg` along the weave for `secs` and returns the errors (world frame) of valid outputs.
fn run(
    cfg: &DoaConfig,
    g: [f64; 2],
    noise_db: f64,
    failed: &[usize],
    secs: f64,
) -> (Vec<f64>, Vec<doa::DoaOutput>) {
    let synth = Synth::new(cfg, g, noise_db);
    run_with(cfg, synth, weave, failed, secs)
}

/// Runs `cfg` on `synth` along `path` for `secs`: errors of valid outputs and every output.
fn run_with(
    cfg: &DoaConfig,
    mut synth: Synth,
    path: fn(f64) -> [f64; 3],
    failed: &[usize],
    secs: f64,
) -> (Vec<f64>, Vec<doa::DoaOutput>) {
    let mut task = Doa::new(cfg).expect("valid config");
    let truth = synth.g[1].atan2(synth.g[0]);
    let mut errors = Vec::new();
    let mut outs = Vec::new();
    let mut readings = synth.readings(path(0.0), 0, failed);
    for k in 0..(secs * 20.0) as usize {
        let t = k as f64 / 20.0;
        let now = (t * 1e9) as u64;
        let pose = path(t);
        if k % SAMPLE_EVERY == 0 {
            readings = synth.readings(pose, now, failed);
        }
        let out = task.update(now, &odom(pose, 0.3), &readings);
        if out.is_valid() {
            errors.push(angle_err(out.doa_robot_rad + pose[2], truth));
        }
        outs.push(out);
    }
    (errors, outs)
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

#[test]
fn finite_difference_recovers_a_linear_gradient_with_omni_corners() {
    let mut cfg = DoaConfig {
        estimator: EstimatorKind::FiniteDifference,
        ..DoaConfig::default()
    };
    for a in cfg.adapters.iter_mut() {
        a.antenna = AntennaPattern::Omni { gain_dbi: 2.0 };
    }
    let synth = Synth::new(&cfg, [1.5, -2.0], 0.0);
    let (errors, outs) = run_with(&cfg, synth, straight, &[], 20.0);
    assert!(errors.len() > 300, "valid after warm-up: {}", errors.len());
    assert!(
        errors.iter().all(|e| *e < 0.01),
        "max error {}",
        errors.iter().cloned().fold(0.0, f64::max)
    );
    let last = outs.last().copied().expect("outputs");
    let [gx, gy] = last.gradient_db_per_m;
    assert!(
        ((gx * gx + gy * gy).sqrt() - 2.5).abs() < 0.05,
        "eq. 2 gives the magnitude too"
    );
}

#[test]
fn finite_difference_points_at_the_ap_with_directional_corners() {
    let cfg = DoaConfig {
        estimator: EstimatorKind::FiniteDifference,
        ..DoaConfig::default()
    };
    let (errors, _) = run(&cfg, [0.5, 1.0], 0.5, &[], 30.0);
    assert!(errors.len() > 400);
    // The corners' gain difference dominates; eq. 2 then points roughly toward the AP.
    assert!(mean(&errors) < 0.3, "mean error {}", mean(&errors));
}

#[test]
fn finite_difference_lags_in_turns_but_follows_on_average() {
    let mut cfg = DoaConfig {
        estimator: EstimatorKind::FiniteDifference,
        ..DoaConfig::default()
    };
    for a in cfg.adapters.iter_mut() {
        a.antenna = AntennaPattern::Omni { gain_dbi: 2.0 };
    }
    let (errors, _) = run(&cfg, [1.5, -2.0], 0.0, &[], 30.0);
    // The moving average mixes corner differences taken at earlier headings (a few seconds).
    assert!(mean(&errors) < 0.15, "mean error {}", mean(&errors));
}

#[test]
fn world_fit_recovers_a_linear_gradient() {
    let cfg = DoaConfig::default();
    for g in [[1.0, 0.5], [-0.8, 0.9], [0.2, -1.2]] {
        let (errors, outs) = run(&cfg, g, 0.3, &[], 40.0);
        assert!(
            errors.len() > 500,
            "valid most of the time: {}",
            errors.len()
        );
        assert!(
            mean(&errors) < 0.1,
            "gradient {g:?}: mean error {}",
            mean(&errors)
        );
        let last = outs.last().copied().expect("outputs");
        assert_eq!(last.adapters_used, 5);
        assert!(
            last.confidence > 0.5 && last.confidence <= 1.0,
            "confidence {}",
            last.confidence
        );
    }
}

#[test]
fn world_fit_survives_a_failed_corner_and_the_baseline_does_not() {
    let cfg = DoaConfig::default();
    let fl = 1; // FR, FL, BR, BL, centre
    let (errors, outs) = run(&cfg, [1.0, 0.5], 0.3, &[fl], 40.0);
    assert!(
        errors.len() > 500,
        "valid most of the time: {}",
        errors.len()
    );
    assert!(mean(&errors) < 0.12, "mean error {}", mean(&errors));
    assert_eq!(outs.last().map(|o| o.adapters_used), Some(4));
    assert!(
        outs.last().is_some_and(|o| o.corner_rss_dbm[1].is_nan()),
        "failed corner shows no RSS"
    );

    let base = DoaConfig {
        estimator: EstimatorKind::FiniteDifference,
        ..cfg
    };
    let (errors, outs) = run(&base, [1.0, 0.5], 1.0, &[fl], 10.0);
    assert!(errors.is_empty());
    assert_eq!(
        outs.last().map(|o| o.status),
        Some(DoaStatus::TooFewAdapters)
    );
}

#[test]
fn world_fit_survives_any_single_failure() {
    let cfg = DoaConfig::default();
    for failed in 0..5 {
        let (errors, _) = run(&cfg, [-0.6, -1.0], 0.3, &[failed], 30.0);
        assert!(
            errors.len() > 350,
            "adapter {failed} failed: {} valid",
            errors.len()
        );
        assert!(
            mean(&errors) < 0.15,
            "adapter {failed} failed: mean error {}",
            mean(&errors)
        );
    }
}

#[test]
fn camera_frame_subtracts_the_camera_yaw() {
    let cfg = DoaConfig {
        camera_yaw_rad: 0.5,
        ..DoaConfig::default()
    };
    let (_, outs) = run(&cfg, [1.0, 0.0], 0.5, &[], 20.0);
    let o = outs.last().copied().expect("outputs");
    assert!(o.is_valid());
    assert!(angle_err(o.doa_camera_rad, o.doa_robot_rad - 0.5) < 1e-9);
}

#[test]
fn world_fit_measures_the_gradient_where_the_baseline_follows_the_bearing() {
    // Shadowing can bend the gradient off the bearing to the AP: here by 0.5 rad. With its
    // priors relaxed (this field does not follow the path-loss model) the fit follows the data.
    let mut cfg = DoaConfig::default();
    cfg.fit.magnitude_prior = false;
    cfg.fit.cross_gradient_std_db_per_m = 3.0;
    let mut synth = Synth::new(&cfg, [1.2, 0.6], 0.3);
    synth.ap_bearing_rad = 0.6_f64.atan2(1.2) + 0.5;
    let (errors, _) = run_with(&cfg, synth, weave, &[], 40.0);
    assert!(errors.len() > 500);
    assert!(
        mean(&errors) < 0.25,
        "world fit mean error {}",
        mean(&errors)
    );

    let base = DoaConfig {
        estimator: EstimatorKind::FiniteDifference,
        ..DoaConfig::default()
    };
    let mut synth = Synth::new(&base, [1.2, 0.6], 0.3);
    synth.ap_bearing_rad = 0.6_f64.atan2(1.2) + 0.5;
    let (errors, _) = run_with(&base, synth, weave, &[], 40.0);
    assert!(
        mean(&errors) > 0.3,
        "baseline follows the antenna gains: mean error {}",
        mean(&errors)
    );
}
