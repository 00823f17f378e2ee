//! Garbage in never panics and always gives a defined status; the statuses say why.

mod common;

use common::{Synth, odom, weave};
use doa::{Doa, DoaConfig, DoaStatus, EstimatorKind};
use hal::base::Odometry;
use hal::wifi::{Bssid, LinkState, MAX_ADAPTERS, RssSample, WifiReadings};
use hal::{ErrorKind, Reading, Status};

fn both() -> [Doa; 2] {
    let fd = DoaConfig {
        estimator: EstimatorKind::FiniteDifference,
        ..DoaConfig::default()
    };
    [
        Doa::new(&fd).expect("valid"),
        Doa::new(&DoaConfig::default()).expect("valid"),
    ]
}

#[test]
fn nothing_read_yet_is_no_input() {
    for mut d in both() {
        let out = d.update(0, &odom([0.0; 3], 0.0), &WifiReadings::default());
        assert_eq!(out.status, DoaStatus::NoInput);
        assert!(!out.is_valid() && out.confidence == 0.0 && out.gradient_db_per_m == [0.0, 0.0]);
        assert!(out.corner_rss_dbm.iter().all(|v| v.is_nan()));
    }
}

#[test]
fn nan_and_failed_inputs_never_panic_and_are_never_valid() {
    let bad_values = [
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        1e30,
        -1e30,
        20.0,
        -300.0,
    ];
    let statuses = [
        Status::Fresh,
        Status::Stale,
        Status::Failed(ErrorKind::Disconnected),
        Status::Failed(ErrorKind::Timeout),
    ];
    let poses = [
        odom([0.0; 3], 0.2),
        odom([f64::NAN, 0.0, 0.0], 0.2),
        odom([0.0, 0.0, f64::INFINITY], 0.2),
        Odometry {
            linear_mps: f64::NAN,
            ..odom([1.0, 1.0, 1.0], 0.0)
        },
        odom([1e300, -1e300, 1e10], 1e300),
    ];
    for mut d in both() {
        let mut k = 0u64;
        for (i, v) in bad_values.iter().enumerate() {
            for (j, st) in statuses.iter().enumerate() {
                for p in &poses {
                    k += 1;
                    let mut r = WifiReadings {
                        count: (k % 12) as u8,
                        ..WifiReadings::default()
                    };
                    for a in 0..MAX_ADAPTERS {
                        r.adapters[a] = Reading {
                            value: RssSample {
                                rss_dbm: *v,
                                link: LinkState::Connected,
                                bssid: Bssid([i as u8, j as u8, 0, 0, 0, 0]),
                            },
                            status: *st,
                            stamp_ns: k.wrapping_mul(7_919) % 5,
                        };
                    }
                    let now = k.wrapping_mul(1_000_000_007);
                    let out = d.update(now, p, &r);
                    assert!(!out.is_valid(), "garbage gave an estimate: {out:?}");
                    assert!(out.confidence == 0.0 && out.doa_robot_rad == 0.0);
                }
            }
        }
    }
}

#[test]
fn invalid_pose_is_reported_and_ingests_nothing() {
    let cfg = DoaConfig::default();
    let mut synth = Synth::new(&cfg, [1.0, 0.0], 0.3);
    let mut d = Doa::new(&cfg).expect("valid");
    let r = synth.readings([0.0; 3], 0, &[]);
    let out = d.update(0, &odom([f64::NAN, 0.0, 0.0], 0.0), &r);
    assert_eq!(out.status, DoaStatus::InvalidPose);
    let out = d.update(1, &odom([0.0; 3], 0.0), &r);
    assert_ne!(out.status, DoaStatus::InvalidPose);
}

/// Runs `d` along the weave for `secs` from `t0` with `failed` adapters; returns the last output.
fn drive(d: &mut Doa, synth: &mut Synth, t0: f64, secs: f64, failed: &[usize]) -> doa::DoaOutput {
    let mut last = None;
    let mut readings = WifiReadings::default();
    for k in 0..(secs * 20.0) as usize {
        let t = t0 + k as f64 / 20.0;
        let pose = weave(t);
        let now = (t * 1e9) as u64;
        if k % 4 == 0 {
            readings = synth.readings(pose, now, failed);
        }
        last = Some(d.update(now, &odom(pose, 0.3), &readings));
    }
    last.expect("at least one cycle")
}

#[test]
fn statuses_say_why() {
    let cfg = DoaConfig::default();
    let mut synth = Synth::new(&cfg, [1.0, 0.5], 0.3);
    let mut d = Doa::new(&cfg).expect("valid");
    // The first samples: filters not settled yet.
    let out = drive(&mut d, &mut synth, 0.0, 0.1, &[]);
    assert_eq!(out.status, DoaStatus::WarmingUp);
    // A second of samples at one spot: settled, but no travel yet.
    let mut r = synth.readings([0.0; 3], 0, &[]);
    for k in 0..30u64 {
        r = synth.readings([0.0; 3], k * 200_000_000, &[]);
        d.update(k * 200_000_000, &odom([0.0; 3], 0.0), &r);
    }
    assert_eq!(
        d.update(6_000_000_000, &odom([0.0; 3], 0.0), &r).status,
        DoaStatus::NotEnoughTravel
    );
    // Driving: valid.
    let out = drive(&mut d, &mut synth, 10.0, 10.0, &[]);
    assert_eq!(out.status, DoaStatus::Valid);
    // No new readings for longer than max_input_age_s: stale.
    let out = d.update(
        21_500_000_000,
        &odom(weave(21.5), 0.3),
        &WifiReadings::default(),
    );
    assert_eq!(out.status, DoaStatus::StaleInput);
    // Another AP: everything restarts.
    synth.bssid = Bssid([2, 0, 0, 0, 0, 9]);
    let out = drive(&mut d, &mut synth, 30.0, 0.5, &[]);
    assert_eq!(out.status, DoaStatus::WarmingUp);
    assert_eq!(out.bssid, synth.bssid);
    let out = drive(&mut d, &mut synth, 30.5, 10.0, &[]);
    assert_eq!(out.status, DoaStatus::Valid);
}

#[test]
fn baseline_needs_every_corner_and_says_so() {
    let cfg = DoaConfig {
        estimator: EstimatorKind::FiniteDifference,
        ..DoaConfig::default()
    };
    let mut synth = Synth::new(&cfg, [1.0, 0.5], 0.3);
    let mut d = Doa::new(&cfg).expect("valid");
    assert_eq!(
        drive(&mut d, &mut synth, 0.0, 10.0, &[]).status,
        DoaStatus::Valid
    );
    // A corner fails: after the freshness limit its last values are no longer used.
    let out = drive(&mut d, &mut synth, 10.0, 2.0, &[2]);
    assert_eq!(out.status, DoaStatus::TooFewAdapters);
    assert!(out.corner_rss_dbm[2].is_nan() && out.corner_rss_dbm[0].is_finite());
}

#[test]
fn world_fit_with_only_two_adapters_left_is_too_few_until_it_travels() {
    let cfg = DoaConfig::default();
    let mut synth = Synth::new(&cfg, [1.0, 0.5], 0.3);
    let mut d = Doa::new(&cfg).expect("valid");
    // Two adapters at one spot cannot span a plane.
    let mut r = synth.readings([0.0; 3], 0, &[0, 1, 2]);
    for k in 0..10u64 {
        r = synth.readings([0.0; 3], k * 200_000_000, &[0, 1, 2]);
        d.update(k * 200_000_000, &odom([0.0; 3], 0.0), &r);
    }
    assert_eq!(
        d.update(2_000_000_000, &odom([0.0; 3], 0.0), &r).status,
        DoaStatus::TooFewAdapters
    );
}

#[test]
fn bad_config_is_rejected_with_its_key() {
    let mut cfg = DoaConfig::default();
    cfg.fit.decay_m = -1.0;
    assert_eq!(
        Doa::new(&cfg).map(|_| ()).map_err(|e| e.key),
        Err("fit.decay_m")
    );
}
