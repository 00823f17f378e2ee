//! Hyperparameter fitting recovers the kernel that generated the data.

use gp::{SeKernel, fit_kernel};
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A standard normal by Box-Muller.
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let (u, v): (f64, f64) = (rng.random_range(f64::EPSILON..1.0), rng.random());
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

#[test]
fn recovers_known_hyperparameters() {
    let truth = SeKernel {
        sigma_c: 0.05,
        length_m: 0.1,
        noise: 0.004,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let n = 350;
    let points: Vec<[f64; 2]> = (0..n)
        .map(|_| [rng.random_range(0.0..1.0), rng.random_range(0.0..1.0)])
        .collect();
    let k = DMatrix::from_fn(n, n, |i, j| {
        truth.cov(&points[i], &points[j]) + if i == j { truth.noise.powi(2) } else { 0.0 }
    });
    let l = k.cholesky().expect("positive definite").unpack();
    let z = DVector::from_iterator(n, (0..n).map(|_| normal(&mut rng)));
    let values: Vec<f64> = (l * z).iter().map(|v| v + 0.3).collect();

    let initial = SeKernel {
        sigma_c: 0.3,
        length_m: 0.5,
        noise: 0.05,
    };
    let fitted = fit_kernel(&points, &values, initial, 3).expect("fit");
    println!("fitted {fitted:?}, truth {truth:?}");
    let within = |got: f64, want: f64, factor: f64| got < want * factor && got > want / factor;
    assert!(within(fitted.sigma_c, truth.sigma_c, 2.0), "{fitted:?}");
    assert!(within(fitted.length_m, truth.length_m, 1.5), "{fitted:?}");
    assert!(within(fitted.noise, truth.noise, 1.5), "{fitted:?}");
}

#[test]
fn learned_kernel_is_better_than_the_start() {
    // The fit's likelihood beats the initial kernel's on the same data.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let points: Vec<[f64; 1]> = (0..200).map(|_| [rng.random_range(0.0..2.0)]).collect();
    let values: Vec<f64> = points
        .iter()
        .map(|p| (4.0 * p[0]).sin() + 0.01 * normal(&mut rng))
        .collect();
    let initial = SeKernel {
        sigma_c: 5.0,
        length_m: 0.02,
        noise: 0.5,
    };
    let fitted = fit_kernel(&points, &values, initial, 1).expect("fit");
    let lml = |k| {
        gp::ExactGp::new(&points, &values, gp::fit::median(&values), k)
            .expect("gp")
            .log_marginal_likelihood()
    };
    assert!(lml(fitted) > lml(initial) + 10.0, "{fitted:?}");
    assert!(fitted.noise < 0.03, "{fitted:?}");
}
