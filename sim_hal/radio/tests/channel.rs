//! The channel of annex B eq. 1: path-loss slope, shadowing statistics, fading, walls, seeds.

use std::f64::consts::{LN_10, TAU};

use rand::Rng;
use sim_radio::fading::FadingField;
use sim_radio::rng::stream;
use sim_radio::{ApConfig, RadioParams, RadioWorld, WallConfig, WorldConfig};

fn ap(x_m: f64, y_m: f64) -> ApConfig {
    ApConfig {
        name: "ap".into(),
        bssid: [2, 0, 0, 0, 0, 1],
        network: 0,
        x_m,
        y_m,
        rss_d0_dbm: -40.0,
        events: Vec::new(),
    }
}

fn open_world(seed: u64) -> RadioWorld {
    RadioWorld::new(&WorldConfig {
        seed,
        aps: vec![ap(0.0, 0.0)],
        ..WorldConfig::default()
    })
    .expect("valid world")
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let (ma, mb) = (mean(a), mean(b));
    let cov: f64 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f64 = a.iter().map(|x| (x - ma) * (x - ma)).sum();
    let vb: f64 = b.iter().map(|y| (y - mb) * (y - mb)).sum();
    cov / (va * vb).sqrt()
}

#[test]
fn path_loss_slope_matches_eta_in_open_space() {
    // Many worlds, so that the shadowing near each AP (one realisation spans metres) averages out.
    let mut rng = stream(11, 0);
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    for seed in 0..16 {
        let w = open_world(seed);
        for i in 0..16 {
            let d = 2.0 * (40.0_f64 / 2.0).powf(i as f64 / 15.0);
            for k in 0..8 {
                let a = TAU * (k as f64 + rng.random::<f64>()) / 8.0;
                let c = [d * a.cos(), d * a.sin()];
                // Average the received power (linear) over a 0.5 m patch: the fading averages out.
                let mut p = 0.0;
                for _ in 0..30 {
                    let q = [
                        c[0] + 0.5 * rng.random::<f64>(),
                        c[1] + 0.5 * rng.random::<f64>(),
                    ];
                    p += 10f64.powf(w.received_dbm(0, q, 0, 0.0).expect("AP on") / 10.0);
                }
                xs.push(10.0 * d.log10());
                ys.push(10.0 * (p / 30.0).log10());
            }
        }
    }
    let (mx, my) = (mean(&xs), mean(&ys));
    let slope = xs
        .iter()
        .zip(&ys)
        .map(|(x, y)| (x - mx) * (y - my))
        .sum::<f64>()
        / xs.iter().map(|x| (x - mx) * (x - mx)).sum::<f64>();
    assert!(
        (slope + 3.0).abs() < 0.1,
        "fitted path-loss exponent {}",
        -slope
    );
}

/// The shadowing Psi over a square grid of `n x n` points `step` apart (local mean minus path loss).
fn shadowing_grid(w: &RadioWorld, n: usize, step: f64) -> Vec<f64> {
    let mut v = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            let p = [500.0 + step * i as f64, 500.0 + step * j as f64];
            v.push(w.path_loss_dbm(0, p, 0).expect("on") - w.local_mean_dbm(0, p, 0).expect("on"));
        }
    }
    v
}

#[test]
fn shadowing_has_sigma_and_is_e_minus_1_correlated_at_the_decorrelation_distance() {
    // Correlation exp(-d^2 / d_c^2): 1 at 0, e^-1 at d_c = 3 m, e^-4 at 6 m.
    let w = open_world(5);
    let (n, step) = (240, 0.75);
    let v = shadowing_grid(&w, n, step);
    let std = (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64 - mean(&v).powi(2)).sqrt();
    assert!((std - 2.0).abs() < 0.2, "shadowing std {std}");
    for (lag_m, expected) in [
        (3.0, (-1.0_f64).exp()),
        (6.0, (-4.0_f64).exp()),
        (1.5, (-0.25_f64).exp()),
    ] {
        let lag = (lag_m / step) as usize;
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for i in 0..n - lag {
            for j in 0..n {
                a.push(v[i * n + j]);
                b.push(v[(i + lag) * n + j]);
                a.push(v[j * n + i]);
                b.push(v[j * n + i + lag]);
            }
        }
        let r = correlation(&a, &b);
        assert!(
            (r - expected).abs() < 0.08,
            "correlation at {lag_m} m: {r}, expected {expected}"
        );
    }
}

#[test]
fn local_mean_gradient_matches_finite_differences() {
    let w = open_world(8);
    for p in [[3.0, 4.0], [-7.0, 1.5], [12.0, -9.0]] {
        let g = w.local_mean_gradient(0, p, 0).expect("on");
        let h = 1e-4;
        let f = |q: [f64; 2]| w.local_mean_dbm(0, q, 0).expect("on");
        let gx = (f([p[0] + h, p[1]]) - f([p[0] - h, p[1]])) / (2.0 * h);
        let gy = (f([p[0], p[1] + h]) - f([p[0], p[1] - h])) / (2.0 * h);
        assert!(
            (g[0] - gx).abs() < 1e-5 && (g[1] - gy).abs() < 1e-5,
            "{g:?} vs {gx}, {gy}"
        );
        let d = (p[0] * p[0] + p[1] * p[1]).sqrt();
        let pl = [
            -30.0 / LN_10 * p[0] / (d * d),
            -30.0 / LN_10 * p[1] / (d * d),
        ];
        assert!(
            (g[0] - pl[0]).abs() + (g[1] - pl[1]).abs() > 1e-3,
            "shadowing contributes a gradient"
        );
    }
}

/// Power samples of `field` for Nakagami `m` at random points of a 40 m square.
fn fading_powers(field: &FadingField, m: f64, n: usize) -> Vec<f64> {
    let mut rng = stream(21, 1);
    (0..n)
        .map(|_| field.power([40.0 * rng.random::<f64>(), 40.0 * rng.random::<f64>()], m))
        .collect()
}

#[test]
fn fading_has_the_nakagami_mean_power_and_spread() {
    let lambda = RadioParams::default().wavelength_m();
    let mut rng = stream(4, 2);
    let field = FadingField::new(lambda, 6, 32, &mut rng);
    for m in [1.0, 3.0] {
        let p = fading_powers(&field, m, 20_000);
        let mu = mean(&p);
        let var = p.iter().map(|x| (x - mu) * (x - mu)).sum::<f64>() / p.len() as f64;
        // Nakagami-m power: Gamma(m, 1/m), mean 1 (unit mean power), variance 1/m.
        assert!((mu - 1.0).abs() < 0.05, "m = {m}: mean power {mu}");
        assert!(
            (var * m - 1.0).abs() < 0.15,
            "m = {m}: power variance {var}"
        );
    }
}

#[test]
fn fading_decorrelates_over_half_a_wavelength_and_stays_put_when_stopped() {
    let lambda = RadioParams::default().wavelength_m();
    let mut rng = stream(6, 3);
    let field = FadingField::new(lambda, 2, 32, &mut rng);
    let mut pts = stream(7, 4);
    let corr_at = |lag: f64, pts: &mut rand_chacha::ChaCha8Rng| {
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for _ in 0..8_000 {
            let p = [30.0 * pts.random::<f64>(), 30.0 * pts.random::<f64>()];
            let dir = TAU * pts.random::<f64>();
            a.push(field.power(p, 1.0));
            b.push(field.power([p[0] + lag * dir.cos(), p[1] + lag * dir.sin()], 1.0));
        }
        correlation(&a, &b)
    };
    let near = corr_at(lambda / 20.0, &mut pts);
    let half = corr_at(lambda / 2.0, &mut pts);
    let far = corr_at(5.0 * lambda, &mut pts);
    // Rayleigh power correlation J0(k d)^2: 0.98 at lambda/20, 0.09 at lambda/2.
    assert!(near > 0.85, "lambda/20: {near}");
    assert!(half < 0.2, "lambda/2: {half}");
    assert!(far.abs() < 0.1, "5 lambda: {far}");

    // The fading is a function of place: a stopped robot sees the same value at any time.
    let w = open_world(9);
    let p = [4.0, 2.0];
    assert_eq!(w.fading_db(0, p, 0), w.fading_db(0, p, 60_000_000_000));
    assert_ne!(
        w.fading_db(0, p, 0),
        w.fading_db(0, [p[0] + lambda / 2.0, p[1]], 0)
    );
}

#[test]
fn a_wall_attenuates_and_takes_the_line_of_sight() {
    let wall = WallConfig {
        x0_m: 5.0,
        y0_m: -10.0,
        x1_m: 5.0,
        y1_m: 10.0,
        attenuation_db: 8.0,
    };
    let cfg = WorldConfig {
        seed: 2,
        aps: vec![ap(0.0, 0.0)],
        walls: vec![wall],
        ..WorldConfig::default()
    };
    let walled = RadioWorld::new(&cfg).expect("valid");
    let open = open_world(2);
    for y in [-3.0, 0.0, 4.0] {
        let (front, behind) = ([4.99, y], [5.01, y]);
        let step = walled.local_mean_dbm(0, front, 0).expect("on")
            - walled.local_mean_dbm(0, behind, 0).expect("on");
        assert!(
            (step - 8.0).abs() < 0.1,
            "loss across the wall at y = {y}: {step}"
        );
        let same = walled.local_mean_dbm(0, front, 0).expect("on")
            - open.local_mean_dbm(0, front, 0).expect("on");
        assert!(same.abs() < 1e-12, "in front of the wall nothing changes");
        assert!(walled.line_of_sight(0, front, 0) && !walled.line_of_sight(0, behind, 0));
        assert_eq!(walled.nakagami_m(0, front, 0), 3.0);
        assert_eq!(walled.nakagami_m(0, behind, 0), 1.0);
    }
}

#[test]
fn fields_are_reproducible_from_the_seed() {
    let (a, b, c) = (open_world(42), open_world(42), open_world(43));
    let pts = [[1.0, 2.0], [-5.5, 3.25], [17.0, -8.0]];
    for p in pts {
        assert_eq!(a.received_dbm(0, p, 0, 0.0), b.received_dbm(0, p, 0, 0.0));
        assert_eq!(
            a.local_mean_gradient(0, p, 0),
            b.local_mean_gradient(0, p, 0)
        );
    }
    assert!(
        pts.iter()
            .any(|p| a.received_dbm(0, *p, 0, 0.0) != c.received_dbm(0, *p, 0, 0.0))
    );
}

#[test]
fn bad_world_config_names_its_key() {
    let mut cfg = WorldConfig {
        aps: vec![ap(0.0, 0.0)],
        ..WorldConfig::default()
    };
    cfg.radio.nakagami_m_los = 0.1;
    let e = RadioWorld::new(&cfg).map(|_| ()).expect_err("m below 1/2");
    assert_eq!(e.key, "radio.nakagami_m_los");
    let mut cfg = WorldConfig {
        aps: vec![ap(0.0, 0.0)],
        ..WorldConfig::default()
    };
    cfg.aps[0]
        .events
        .push(sim_radio::ApEvent::SwitchOff { at_s: -1.0 });
    let e = RadioWorld::new(&cfg)
        .map(|_| ())
        .expect_err("negative time");
    assert_eq!(e.key, "aps[0].events[0].at_s");
}
