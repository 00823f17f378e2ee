//! β estimation (annex E §III-C, eq. 13): self-consistency, independent Gaussian dents, errors.

mod common;

use deform::{
    BetaConfig, DeformError, HeightGrid, Mode, Push, ShapeMatching, SimConfig, cluster_size_study,
    error_eq13, estimate_beta, pushed_pin,
};

const PUSH: Push = Push {
    xy: [0.1, 0.1],
    depth_m: 0.012,
};

fn cfg(mode: Mode) -> BetaConfig {
    BetaConfig {
        sim: SimConfig {
            mode,
            ..SimConfig::default()
        },
        ..BetaConfig::default()
    }
}

/// The solver's own dent for β (the observation of the self-consistency tests).
fn simulated(grid: &HeightGrid, mode: Mode, beta: f64) -> Vec<[f64; 3]> {
    let sm = ShapeMatching::new(grid, cfg(mode).sim).expect("sm");
    let pin = pushed_pin(grid, &PUSH).expect("pin");
    sm.simulate(beta, &[pin]).expect("sim").positions
}

#[test]
fn recovers_its_own_beta() {
    let grid = common::flat(0.2, 21);
    let step = 1.0 / BetaConfig::default().samples as f64;
    for mode in [Mode::Quadratic, Mode::Linear] {
        for truth in [0.1, 0.3, 0.5, 0.7, 0.9] {
            let obs = simulated(&grid, mode, truth);
            let e = estimate_beta(&grid, PUSH, &obs, &cfg(mode)).expect("estimate");
            println!(
                "{mode:?} β = {truth}: estimated {:.2}, E = {:.2e} m",
                e.beta, e.error_m
            );
            assert!(e.converged);
            assert_eq!(e.curve.len(), 20);
            assert!(
                (e.beta - truth).abs() <= step + 1e-9,
                "{mode:?}: β {truth} estimated {}",
                e.beta
            );
        }
    }
}

#[test]
fn recovers_its_own_beta_on_a_curved_tilted_patch() {
    // A GP mean is never flat: the clusters span z a little (the regularised directions).
    let grid = common::bumpy(0.2, 21);
    for truth in [0.3, 0.7] {
        let obs = simulated(&grid, Mode::Quadratic, truth);
        let e = estimate_beta(&grid, PUSH, &obs, &BetaConfig::default()).expect("estimate");
        assert!(
            (e.beta - truth).abs() < 1e-9,
            "β {truth} estimated {}",
            e.beta
        );
        assert!(e.error_m < 1e-6);
    }
}

#[test]
fn warm_start_reaches_the_same_equilibrium() {
    let grid = common::flat(0.2, 21);
    let sm = ShapeMatching::new(&grid, SimConfig::default()).expect("sm");
    let pin = pushed_pin(&grid, &PUSH).expect("pin");
    let cold = sm.simulate(0.55, &[pin]).expect("cold");
    let near = sm.simulate(0.5, &[pin]).expect("near");
    let warm = sm
        .simulate_from(0.55, &[pin], Some(&near.positions))
        .expect("warm");
    assert!(
        warm.iterations < cold.iterations,
        "{} vs {}",
        warm.iterations,
        cold.iterations
    );
    let d = cold
        .positions
        .iter()
        .zip(&warm.positions)
        .map(|(a, b)| (0..3).map(|c| (a[c] - b[c]).powi(2)).sum::<f64>().sqrt())
        .fold(0.0, f64::max);
    assert!(d < 1e-6, "cold and warm differ by {d} m");
    assert!(
        sm.simulate_from(0.5, &[pin], Some(&near.positions[1..]))
            .is_err()
    );
}

#[test]
fn recovers_its_own_beta_under_1mm_noise() {
    // Literal quadratic (the default): E(β) is steep enough for 1 mm of z noise on every point.
    let grid = common::flat(0.2, 21);
    let step = 1.0 / BetaConfig::default().samples as f64;
    for (seed, truth) in [0.1, 0.3, 0.5, 0.7, 0.9].into_iter().enumerate() {
        let obs = common::with_z_noise(
            &simulated(&grid, Mode::Quadratic, truth),
            0.001,
            seed as u64,
        );
        let e = estimate_beta(&grid, PUSH, &obs, &BetaConfig::default()).expect("estimate");
        println!(
            "noisy β = {truth}: estimated {:.2}, E = {:.3} mm",
            e.beta,
            e.error_m * 1e3
        );
        assert!(
            (e.beta - truth).abs() <= 2.0 * step + 1e-9,
            "β {truth} estimated {}",
            e.beta
        );
    }
}

#[test]
fn refinement_lands_between_samples() {
    let grid = common::flat(0.2, 21);
    let obs = simulated(&grid, Mode::Quadratic, 0.42);
    let c = BetaConfig {
        refine: 12,
        ..BetaConfig::default()
    };
    let e = estimate_beta(&grid, PUSH, &obs, &c).expect("estimate");
    assert!((e.beta - 0.42).abs() < 0.01, "refined β {}", e.beta);
}

/// β of Gaussian dents of width `width` and depths 5-20 mm on the reference's ROI
/// (20 × 20 cm at 0.5 cm, 41×41 nodes).
fn gaussian_betas(mode: Mode, width: f64) -> Vec<f64> {
    let grid = common::flat(0.2, 41);
    [0.005, 0.010, 0.015, 0.020]
        .map(|d| {
            let obs = common::gaussian_dent(&grid, [0.1, 0.1], d, width);
            let push = Push {
                xy: [0.1, 0.1],
                depth_m: d,
            };
            let e = estimate_beta(&grid, push, &obs, &cfg(mode)).expect("estimate");
            println!(
                "{mode:?} ℓ = {width} m, d = {d} m: β = {:.2}, E = {:.3} mm",
                e.beta,
                e.error_m * 1e3
            );
            e.beta
        })
        .to_vec()
}

#[test]
fn gaussian_dents_3cm_beta_does_not_decrease_with_depth() {
    // The brief's case, ℓ = 3 cm. Found: β does not decrease, but only because every depth
    // lands on the largest sample (0.95): a 3 cm Gaussian is narrower than any equilibrium of
    // the 20 cm patch with its edges fixed, so E falls all the way to β → 1.
    let b = gaussian_betas(Mode::Quadratic, 0.03);
    assert!(b.windows(2).all(|w| w[1] >= w[0]), "{b:?}");
    assert!(
        b.iter().all(|&v| v >= 0.9),
        "saturated at the top sample: {b:?}"
    );
}

#[test]
fn gaussian_dents_5cm_beta_grows_with_depth() {
    // ℓ = 5 cm: the minimum is inside (0, 1) and moves up with depth.
    let b = gaussian_betas(Mode::Quadratic, 0.05);
    assert!(b.windows(2).all(|w| w[1] >= w[0]), "{b:?}");
    assert!(b[3] > b[0] && b[0] > 0.0 && b[3] < 0.9, "{b:?}");
}

#[test]
fn cluster_size_of_the_generating_model_fits_best() {
    let grid = common::flat(0.2, 21);
    let obs = simulated(&grid, Mode::Quadratic, 0.5);
    let c = BetaConfig {
        samples: 10,
        ..BetaConfig::default()
    };
    let study = cluster_size_study(&grid, PUSH, &obs, &[2, 3, 4, 5], &c).expect("study");
    let best = study
        .iter()
        .min_by(|a, b| a.error_m.total_cmp(&b.error_m))
        .expect("sizes");
    assert_eq!(best.cluster, 3, "{study:?}");
    assert!(best.error_m < 1e-6);
}

#[test]
fn bad_input_is_an_error() {
    let grid = common::flat(0.2, 21);
    let obs = grid.points();
    let c = BetaConfig::default();
    let mut nan = grid.clone();
    nan.z[7] = f64::NAN;
    assert!(matches!(
        estimate_beta(&nan, PUSH, &obs, &c),
        Err(DeformError::NonFinite(_))
    ));
    let empty = HeightGrid {
        origin_xy: [0.0; 2],
        spacing_m: 0.01,
        nx: 0,
        ny: 0,
        z: vec![],
    };
    assert!(matches!(
        estimate_beta(&empty, PUSH, &obs, &c),
        Err(DeformError::EmptyGrid(_))
    ));
    for xy in [[0.3, 0.1], [0.1, -0.01], [0.0, 0.1], [f64::NAN, 0.1]] {
        let push = Push { xy, depth_m: 0.01 };
        assert!(
            matches!(
                estimate_beta(&grid, push, &obs, &c),
                Err(DeformError::PushOutside { .. })
            ),
            "{xy:?}"
        );
    }
    let deep = Push {
        xy: [0.1, 0.1],
        depth_m: f64::INFINITY,
    };
    assert!(estimate_beta(&grid, deep, &obs, &c).is_err());
    assert!(matches!(
        estimate_beta(&grid, PUSH, &obs[..2], &c),
        Err(DeformError::TooFewPoints { got: 2, .. })
    ));
    let mut bad_obs = obs.clone();
    bad_obs[3][2] = f64::NAN;
    assert!(matches!(
        estimate_beta(&grid, PUSH, &bad_obs, &c),
        Err(DeformError::NonFinite(_))
    ));
    let tiny = common::flat(0.02, 3);
    let mut c5 = c;
    c5.sim.cluster = 5;
    assert!(matches!(
        estimate_beta(
            &tiny,
            Push {
                xy: [0.01, 0.01],
                depth_m: 0.001
            },
            &tiny.points(),
            &c5
        ),
        Err(DeformError::GridTooSmall { .. })
    ));
    let mut one = c;
    one.samples = 1;
    assert!(matches!(
        estimate_beta(&grid, PUSH, &obs, &one),
        Err(DeformError::Config(_))
    ));
    assert!(error_eq13(&obs, &[]).is_err());
}

#[test]
fn eq13_is_the_mean_nearest_distance() {
    let obs = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let sim = [[0.0, 0.0, 0.5], [1.0, 0.0, -0.25], [0.4, 0.0, 0.0]];
    let e = error_eq13(&sim, &obs).expect("e");
    assert!((e - (0.5 + 0.25 + 0.4) / 3.0).abs() < 1e-12);
}
