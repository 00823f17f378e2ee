//! Behaviour of the WMG as a whole: start-up, sample management, layers.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::*;
use crate::geom::dist;
use crate::radio_model::LogDistanceAp;

fn small_config() -> WmgConfig {
    WmgConfig {
        sampling: SamplingConfig {
            min_samples: 10,
            max_samples: 60,
            reoptimise_every: 0,
            ..SamplingConfig::default()
        },
        optimiser: OptimiserConfig {
            restarts: 0,
            max_iterations: 30,
            ..OptimiserConfig::default()
        },
        ..WmgConfig::default()
    }
}

/// Readings every 0.1 m along a polyline, 10 per second.
fn drive(route: &[Point], t0: f64) -> Vec<(f64, Point)> {
    let mut out = Vec::new();
    let mut t = t0;
    for w in route.windows(2) {
        let n = (dist(w[0], w[1]) / 0.1).ceil() as usize;
        for k in 0..n {
            let s = k as f64 / n as f64;
            out.push((
                t,
                [
                    w[0][0] + s * (w[1][0] - w[0][0]),
                    w[0][1] + s * (w[1][1] - w[0][1]),
                ],
            ));
            t += 0.1;
        }
    }
    out
}

fn min_pair_distance(points: &[Point]) -> f64 {
    let mut best = f64::INFINITY;
    for i in 0..points.len() {
        for j in 0..i {
            best = best.min(dist(points[i], points[j]));
        }
    }
    best
}

#[test]
fn starts_after_five_metres_and_keeps_the_set_within_limits() {
    let cfg = small_config();
    let ap = LogDistanceAp {
        position: [0.0, 10.0],
        ..LogDistanceAp::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut wmg = Wmg::new(cfg).expect("valid config");
    // Out along the AP's coverage, then far away (disconnected), then back.
    let route = [
        [0.0, 8.0],
        [12.0, 8.0],
        [12.0, 4.0],
        [0.0, 4.0],
        [60.0, 4.0],
        [60.0, -40.0],
        [0.0, 6.0],
    ];
    let mut shrink_optimisations = 0;
    let mut was_ready = false;
    for (t, p) in drive(&route, 0.0) {
        let rss = ap.sample(p, None, &mut rng);
        let out = wmg
            .ingest(&Measurement {
                t_s: t,
                position: p,
                rss_dbm: rss,
                bssid: None,
            })
            .expect("finite");
        let layer = wmg.layer(ANY_BSSID).expect("layer exists");
        if !was_ready && layer.ready() {
            assert!(
                wmg.travelled_m() >= cfg.start_distance_m,
                "ready after {} m",
                wmg.travelled_m()
            );
            assert!(
                out.update.optimised.is_some(),
                "first optimisation when ready"
            );
            was_ready = true;
        }
        if !layer.ready() {
            assert!(layer.predict(p).is_none());
            assert!(wmg.travelled_m() < cfg.start_distance_m + 1.0);
        }
        let n = layer.grf().len();
        assert!(n <= cfg.sampling.max_samples, "{n} samples");
        if layer.ready() {
            assert!(n >= cfg.sampling.min_samples, "{n} samples");
        }
        if !layer.connected() && out.update.optimised.is_some() {
            assert_eq!(layer.capacity(), cfg.sampling.min_samples);
            shrink_optimisations += 1;
        }
        let d = min_pair_distance(layer.grf().points());
        assert!(
            d >= cfg.sampling.min_spacing_m - 1e-12,
            "{d} after {:?} at t = {t}",
            out.update
        );
    }
    let layer = wmg.layer(ANY_BSSID).expect("layer exists");
    assert!(was_ready);
    assert!(
        shrink_optimisations >= 1,
        "re-optimisation at the minimum while disconnected"
    );
    assert!(
        layer.capacity() > cfg.sampling.min_samples,
        "grew again after reconnecting"
    );
}

#[test]
fn capacity_grows_while_connected_and_shrinks_while_disconnected() {
    let cfg = small_config();
    let mut wmg = Wmg::new(cfg).expect("valid config");
    let mut t = 0.0;
    let mut feed = |wmg: &mut Wmg, x: f64, rss: f64| {
        t += 1.0;
        wmg.ingest(&Measurement {
            t_s: t,
            position: [x, 0.0],
            rss_dbm: rss,
            bssid: Some("ap".into()),
        })
        .expect("finite");
    };
    for k in 0..100 {
        feed(&mut wmg, k as f64, -60.0 - 0.1 * k as f64);
    }
    let l = wmg.layer("ap").expect("layer");
    assert_eq!(l.capacity(), cfg.sampling.max_samples);
    assert_eq!(l.grf().len(), cfg.sampling.max_samples);
    for k in 100..140 {
        feed(&mut wmg, k as f64, -95.0);
    }
    let l = wmg.layer("ap").expect("layer");
    assert_eq!(l.capacity(), cfg.sampling.min_samples);
    assert_eq!(l.grf().len(), cfg.sampling.min_samples);
    assert!(!l.connected());
}

#[test]
fn surprising_readings_replace_outdated_neighbours() {
    let cfg = small_config();
    let mut wmg = Wmg::new(cfg).expect("valid config");
    let ap = LogDistanceAp {
        position: [5.0, 5.0],
        noise_sigma_db: 0.5,
        ..LogDistanceAp::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let route = [[0.0, 0.0], [10.0, 0.0], [10.0, 2.0], [0.0, 2.0]];
    for (t, p) in drive(&route, 0.0) {
        let rss = ap.sample(p, None, &mut rng);
        wmg.ingest(&Measurement {
            t_s: t,
            position: p,
            rss_dbm: rss,
            bssid: None,
        })
        .expect("finite");
    }
    let before = wmg.layer(ANY_BSSID).expect("layer").grf().len();
    // The AP is switched off: a reading at the floor in a mapped, well predicted place.
    let out = wmg
        .ingest(&Measurement {
            t_s: 100.0,
            position: [5.02, 0.0],
            rss_dbm: -95.0,
            bssid: None,
        })
        .expect("finite");
    let Admission::Surprise { dropped } = out.update.admission else {
        panic!("expected a surprise, got {:?}", out.update.admission);
    };
    assert!(dropped >= 2, "dropped {dropped}");
    let l = wmg.layer(ANY_BSSID).expect("layer");
    assert!(l.grf().len() <= before);
    let near: Vec<&Point> = l
        .grf()
        .points()
        .iter()
        .filter(|q| dist(**q, [5.02, 0.0]) < 1.5)
        .collect();
    assert_eq!(near.len(), 1, "only the new reading remains nearby");
}

#[test]
fn one_layer_per_access_point() {
    let cfg = small_config();
    let a = LogDistanceAp {
        position: [0.0, 0.0],
        noise_sigma_db: 1.0,
        ..LogDistanceAp::default()
    };
    let b = LogDistanceAp {
        position: [20.0, 0.0],
        noise_sigma_db: 1.0,
        ..LogDistanceAp::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut wmg = Wmg::new(cfg).expect("valid config");
    for (t, p) in drive(&[[0.0, 1.0], [20.0, 1.0], [20.0, 3.0], [0.0, 3.0]], 0.0) {
        for (name, ap) in [("aa:aa", &a), ("bb:bb", &b)] {
            let rss = ap.sample(p, None, &mut rng);
            wmg.ingest(&Measurement {
                t_s: t,
                position: p,
                rss_dbm: rss,
                bssid: Some(name.into()),
            })
            .expect("finite");
        }
    }
    assert_eq!(wmg.layers().count(), 2);
    let near_a = [4.0, 2.0];
    let pa = wmg.predict("aa:aa", near_a).expect("ready");
    let pb = wmg.predict("bb:bb", near_a).expect("ready");
    assert!(pa.mean_dbm > pb.mean_dbm + 10.0, "{pa:?} {pb:?}");
    assert!(
        (pa.mean_dbm - a.mean_rss(near_a, None)).abs() < 3.0,
        "{pa:?} vs {}",
        a.mean_rss(near_a, None)
    );
    let refs = wmg.layer_refs();
    let best = MaxOverLayers::new(&refs, wmg.version());
    let far_right = [18.0, 2.0];
    let m = RssField::predict(&best, far_right).mean_dbm;
    assert!((m - wmg.predict("bb:bb", far_right).expect("ready").mean_dbm).abs() < 1e-9);
}

#[test]
fn bad_readings_are_errors_not_panics() {
    let mut wmg = Wmg::new(small_config()).expect("valid config");
    let bad = Measurement {
        t_s: 0.0,
        position: [f64::NAN, 0.0],
        rss_dbm: -50.0,
        bssid: None,
    };
    assert!(matches!(wmg.ingest(&bad), Err(WmgError::Layer { .. })));
    let bad = Measurement {
        t_s: 0.0,
        position: [0.0, 0.0],
        rss_dbm: f64::NAN,
        bssid: Some("x".into()),
    };
    assert!(wmg.ingest(&bad).is_err());
    let cfg = WmgConfig {
        sampling: SamplingConfig {
            min_samples: 50,
            max_samples: 10,
            ..SamplingConfig::default()
        },
        ..WmgConfig::default()
    };
    assert!(matches!(Wmg::new(cfg), Err(WmgError::Config(_))));
}
