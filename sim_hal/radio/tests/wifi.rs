//! The simulated adapters: sampling, link hysteresis, scripted AP switch-off, roaming, failures,
//! determinism and the configuration files.

use hal::wifi::{AdapterPlacement, Bssid, LinkState, WifiAdapters, WifiReadings};
use hal::{ErrorKind, Status};
use sim_radio::{
    AdapterFailure, ApConfig, ApEvent, RadioWorld, SimWifi, SimWifiConfig, WorldConfig,
};

const MS: u64 = 1_000_000;

fn ap(name: &str, last: u8, network: u32, x_m: f64, events: Vec<ApEvent>) -> ApConfig {
    ApConfig {
        name: name.into(),
        bssid: [2, 0, 0, 0, 0, last],
        network,
        x_m,
        y_m: 0.0,
        rss_d0_dbm: -40.0,
        events,
    }
}

fn wifi(aps: Vec<ApConfig>, seed: u64) -> SimWifi {
    let world = RadioWorld::new(&WorldConfig {
        seed,
        aps,
        ..WorldConfig::default()
    })
    .expect("valid world");
    SimWifi::new(
        world,
        &SimWifiConfig {
            seed,
            ..SimWifiConfig::default()
        },
    )
    .expect("valid adapters")
}

#[test]
fn samples_at_the_configured_rate_with_the_fig_3_adapters() {
    let mut w = wifi(vec![ap("a", 1, 0, 0.0, vec![])], 1);
    assert_eq!(w.adapter_count(), 5);
    assert_eq!(w.placement(0), AdapterPlacement::FrontRight);
    assert_eq!(w.placement(4), AdapterPlacement::Centre);
    w.set_pose(3.0, 0.0, 0.0, 0);
    let mut r = WifiReadings::default();
    let mut stamps = Vec::new();
    for k in 0..40u64 {
        w.read_all(k * 50 * MS, &mut r);
        if stamps.last() != Some(&r.adapters[4].stamp_ns) {
            stamps.push(r.adapters[4].stamp_ns);
        }
        assert!(r.as_slice().iter().all(|a| a.status == Status::Fresh));
    }
    // 20 Hz reads of a 5 Hz sampler: a new sample every 200 ms.
    assert_eq!(stamps, (0..10).map(|k| k * 200 * MS).collect::<Vec<_>>());
    // Readings refer to the associated AP; a read long after the last sample is stale.
    assert_eq!(r.adapters[0].value.bssid, Bssid([2, 0, 0, 0, 0, 1]));
    assert_eq!(r.adapters[0].value.link, LinkState::Connected);
}

#[test]
fn link_is_lost_after_a_second_below_threshold_and_regained_with_hysteresis() {
    let mut w = wifi(vec![ap("a", 1, 0, 0.0, vec![])], 2);
    let mut r = WifiReadings::default();
    // Drive away at 1 m/s to 120 m and back; sample every 200 ms.
    let (mut below_since, mut was) = (None, LinkState::Disconnected);
    let (mut losses, mut regains) = (0, 0);
    for k in 0..1200u64 {
        let t = k * 200 * MS;
        let s = k as f64 * 0.2;
        let x = if s < 120.0 { 1.0 + s } else { 241.0 - s };
        w.set_pose(x, 0.0, 0.0, t);
        w.read_all(t, &mut r);
        let f = w.link_filtered_dbm(0).expect("filtered");
        let state = w.link_state();
        if was == LinkState::Connected && f < -85.0 {
            below_since.get_or_insert(t);
        } else {
            below_since = None;
        }
        if was == LinkState::Connected && state == LinkState::Disconnected {
            losses += 1;
            let since =
                below_since.expect("lost only after the filtered RSS fell below the threshold");
            assert!(
                t - since >= 1_000 * MS,
                "lost after {} ms below",
                (t - since) / MS
            );
        }
        if was == LinkState::Disconnected && state == LinkState::Connected {
            regains += 1;
            assert!(f >= -82.0, "regained at {f} dBm, below threshold + 3 dB");
        }
        assert_eq!(r.adapters[4].value.link, state);
        was = state;
    }
    assert!(
        losses >= 1 && regains >= 2,
        "losses {losses}, regains {regains}"
    );
    assert_eq!(was, LinkState::Connected, "back at the AP");
}

#[test]
fn ap_switches_off_at_its_scripted_time_and_the_robot_roams_within_its_network() {
    let aps = vec![
        ap("ap1", 1, 0, 0.0, vec![ApEvent::SwitchOff { at_s: 10.0 }]),
        ap("other_network", 2, 7, 4.0, vec![]),
        ap("ap2", 3, 0, 12.0, vec![]),
    ];
    let mut w = wifi(aps, 3);
    assert!(w.world().ap_is_on(0, 9_999 * MS) && !w.world().ap_is_on(0, 10_000 * MS));
    assert!(
        w.world()
            .local_mean_dbm(0, [3.0, 0.0], 10_000 * MS)
            .is_none()
    );
    let mut r = WifiReadings::default();
    let mut switched_at = None;
    for k in 0..100u64 {
        let t = k * 200 * MS;
        w.set_pose(3.0, 0.5, 0.0, t);
        w.read_all(t, &mut r);
        let bssid = r.adapters[4].value.bssid;
        if t < 10_000 * MS {
            assert_eq!(w.connected_ap(), Some(0), "at {t} ns");
            assert_eq!(bssid, Bssid([2, 0, 0, 0, 0, 1]));
        } else if switched_at.is_none() && w.connected_ap() == Some(2) {
            switched_at = Some(t);
        }
        assert_ne!(
            w.connected_ap(),
            Some(1),
            "never the AP of another network, stronger as it is"
        );
    }
    let t = switched_at.expect("roamed to ap2");
    // ap1's filtered RSS sinks toward the floor; ap2, 6 dB stronger, takes over within a second
    // (before the 1 s link-loss timer would have run out).
    assert!(
        (10_000 * MS..=11_000 * MS).contains(&t),
        "roamed at {} ms",
        t / MS
    );
    assert_eq!(
        r.adapters[0].value.bssid,
        Bssid([2, 0, 0, 0, 0, 3]),
        "every adapter follows the link"
    );
}

#[test]
fn a_moved_ap_is_somewhere_else_with_new_fields() {
    let mut w = wifi(
        vec![ap(
            "a",
            1,
            0,
            0.0,
            vec![ApEvent::MoveTo {
                at_s: 5.0,
                x_m: 20.0,
                y_m: 0.0,
            }],
        )],
        4,
    );
    assert_eq!(w.world().ap_position(0, 4_999 * MS), Some([0.0, 0.0]));
    assert_eq!(w.world().ap_position(0, 5_000 * MS), Some([20.0, 0.0]));
    let p = [19.0, 0.0];
    let before = w.world().local_mean_dbm(0, p, 0).expect("on");
    let after = w.world().local_mean_dbm(0, p, 5_000 * MS).expect("on");
    assert!(
        after - before > 30.0,
        "19 m away, then 1 m: {before} -> {after}"
    );
    let mut r = WifiReadings::default();
    w.set_pose(19.0, 0.0, 0.0, 0);
    w.read_all(6_000 * MS, &mut r);
    assert!(r.adapters[4].value.rss_dbm > -60.0);
}

#[test]
fn a_failed_adapter_reads_failed_disconnected_from_its_time_on() {
    let world = RadioWorld::new(&WorldConfig {
        seed: 5,
        aps: vec![ap("a", 1, 0, 0.0, vec![])],
        ..WorldConfig::default()
    })
    .expect("valid");
    let cfg = SimWifiConfig {
        failures: vec![AdapterFailure {
            adapter: 1,
            at_s: 2.0,
        }],
        ..SimWifiConfig::default()
    };
    let mut w = SimWifi::new(world, &cfg).expect("valid");
    w.set_pose(4.0, 1.0, 0.3, 0);
    let mut r = WifiReadings::default();
    for k in 0..20u64 {
        let t = k * 200 * MS;
        w.read_all(t, &mut r);
        let s = r.adapters[1].status;
        if t < 2_000 * MS {
            assert_eq!(s, Status::Fresh);
        } else {
            assert_eq!(s, Status::Failed(ErrorKind::Disconnected));
            assert_eq!(r.adapters[0].status, Status::Fresh, "the others go on");
        }
    }
    w.fail_adapter(3, 4_000 * MS);
    w.read_all(4_000 * MS, &mut r);
    assert_eq!(
        r.adapters[3].status,
        Status::Failed(ErrorKind::Disconnected)
    );
    w.restore_adapter(3);
    w.read_all(4_200 * MS, &mut r);
    assert_eq!(r.adapters[3].status, Status::Fresh);
}

#[test]
fn out_of_range_adapters_hear_nothing() {
    let mut w = wifi(vec![ap("a", 1, 0, 0.0, vec![])], 6);
    w.set_pose(2_000.0, 0.0, 0.0, 0);
    let mut r = WifiReadings::default();
    w.read_all(0, &mut r);
    assert!(
        r.as_slice()
            .iter()
            .all(|a| a.status == Status::Failed(ErrorKind::Timeout))
    );
    assert_eq!(w.link_state(), LinkState::Disconnected);
}

/// Every reading of a drive of `w`, as (status byte, rss) pairs.
fn record(mut w: SimWifi) -> Vec<(u8, f32)> {
    let mut r = WifiReadings::default();
    let mut out = Vec::new();
    for k in 0..200u64 {
        let t = k * 50 * MS;
        w.set_pose(2.0 + 0.02 * k as f64, 1.0, 0.01 * k as f64, t);
        w.read_all(t, &mut r);
        out.extend(
            r.as_slice()
                .iter()
                .map(|a| (a.status.to_u8(), a.value.rss_dbm)),
        );
    }
    out
}

#[test]
fn runs_are_reproducible_from_the_seeds() {
    let aps = || vec![ap("a", 1, 0, 0.0, vec![])];
    assert_eq!(record(wifi(aps(), 7)), record(wifi(aps(), 7)));
    assert_ne!(record(wifi(aps(), 7)), record(wifi(aps(), 8)));
    // A failure changes only the failed adapter: the noise stream is drawn the same way.
    let world = RadioWorld::new(&WorldConfig {
        seed: 7,
        aps: aps(),
        ..WorldConfig::default()
    })
    .expect("valid");
    let mut failed = SimWifi::new(
        world,
        &SimWifiConfig {
            seed: 7,
            ..SimWifiConfig::default()
        },
    )
    .expect("valid");
    failed.fail_adapter(1, 0);
    let (a, b) = (record(wifi(aps(), 7)), record(failed));
    for (i, (x, y)) in a.iter().zip(&b).enumerate() {
        if i % 5 != 1 {
            assert_eq!(x, y, "reading {i}");
        }
    }
}

const TOML: &str = r#"
seed = 3

[radio]
shadowing_std_db = 2.0

[[aps]]
name = "ap1"
bssid = "02:00:00:00:00:01"
x_m = 0.0
y_m = 0.0
events = [{ kind = "switch_off", at_s = 30.0 }, { kind = "move_to", at_s = 60.0, x_m = 5.0, y_m = 1.0 }]

[[walls]]
x0_m = 0.0
y0_m = 5.0
x1_m = 10.0
y1_m = 5.0
"#;

#[test]
fn configuration_reads_from_toml_and_rejects_unknown_keys() {
    let cfg: WorldConfig = toml::from_str(TOML).expect("valid TOML");
    assert_eq!(cfg.radio.path_loss_exponent, 3.0, "defaults fill the rest");
    assert_eq!(cfg.aps[0].events.len(), 2);
    assert_eq!(cfg.walls[0].attenuation_db, 6.0);
    assert!(RadioWorld::new(&cfg).is_ok());
    let back: WorldConfig =
        toml::from_str(&toml::to_string(&cfg).expect("writes")).expect("reads back");
    assert_eq!(back, cfg);

    let typo = TOML.replace("shadowing_std_db", "shadowing_sdt_db");
    let e = toml::from_str::<WorldConfig>(&typo).expect_err("unknown key");
    assert!(e.to_string().contains("shadowing_sdt_db"), "{e}");
    let bad_event = TOML.replace("switch_off", "explode");
    assert!(toml::from_str::<WorldConfig>(&bad_event).is_err());
    let bad_bssid = TOML.replace("02:00:00:00:00:01", "02:00:00");
    assert!(toml::from_str::<WorldConfig>(&bad_bssid).is_err());

    let wifi: SimWifiConfig = toml::from_str(
        r#"
sample_rate_hz = 10.0
[link]
threshold_dbm = -80.0
[[adapters]]
placement = "centre"
x_m = 0.0
y_m = 0.0
boresight_rad = 0.0
antenna = { kind = "omni", gain_dbi = 2.0 }
"#,
    )
    .expect("valid adapters");
    assert_eq!((wifi.adapters.len(), wifi.link.loss_time_s), (1, 1.0));
    assert!(toml::from_str::<SimWifiConfig>("[link]\nthreshold = -80.0\n").is_err());
    let eval: sim_radio::eval::EvalConfig =
        toml::from_str("trials = 2\nfailed = \"back_left\"\n").expect("valid");
    assert_eq!(eval.failed, AdapterPlacement::BackLeft);
}

fn with_gain_error(seed: u64, gain_error_db: f64) -> SimWifi {
    let world = RadioWorld::new(&WorldConfig {
        seed: 11,
        aps: vec![ap("a", 1, 0, 0.0, vec![])],
        ..WorldConfig::default()
    })
    .expect("valid world");
    SimWifi::new(
        world,
        &SimWifiConfig {
            seed,
            gain_error_db,
            ..SimWifiConfig::default()
        },
    )
    .expect("valid adapters")
}

#[test]
fn gain_errors_are_seeded_bounded_and_added_to_the_readings() {
    let a = with_gain_error(5, 3.0);
    let b = with_gain_error(5, 3.0);
    let c = with_gain_error(6, 3.0);
    assert_eq!(
        a.gain_errors_db(),
        b.gain_errors_db(),
        "same seed, same errors"
    );
    assert_ne!(
        a.gain_errors_db(),
        c.gain_errors_db(),
        "another seed, other errors"
    );
    assert_eq!(a.gain_errors_db().len(), 5);
    assert!(a.gain_errors_db().iter().all(|e| e.abs() <= 3.0));
    assert!(a.gain_errors_db().iter().any(|e| e.abs() > 0.1));
    let none = with_gain_error(5, 0.0);
    assert!(none.gain_errors_db().iter().all(|e| *e == 0.0));
    // The noise stream is the same with and without the error: the readings differ by the error
    // (to the whole-dBm rounding), sample by sample.
    let (mut with, mut without) = (a, none);
    let (mut r1, mut r0) = (WifiReadings::default(), WifiReadings::default());
    let mut sum = [0.0; 5];
    let samples = 200u64;
    for k in 0..samples {
        let t = k * 200 * MS;
        let (x, yaw) = (4.0 + 0.01 * k as f64, 0.05 * k as f64);
        with.set_pose(x, 1.0, yaw, t);
        without.set_pose(x, 1.0, yaw, t);
        with.read_all(t, &mut r1);
        without.read_all(t, &mut r0);
        for (j, s) in sum.iter_mut().enumerate() {
            *s += f64::from(r1.adapters[j].value.rss_dbm - r0.adapters[j].value.rss_dbm);
        }
    }
    for (j, s) in sum.iter().enumerate() {
        let mean = s / samples as f64;
        let e = with.gain_errors_db()[j];
        assert!((mean - e).abs() < 0.6, "adapter {j}: {mean} vs {e}");
    }
    let world = RadioWorld::new(&WorldConfig::default()).expect("valid world");
    let bad = SimWifi::new(
        world,
        &SimWifiConfig {
            gain_error_db: -1.0,
            ..SimWifiConfig::default()
        },
    )
    .expect_err("negative bound");
    assert_eq!(bad.key, "gain_error_db");
}
