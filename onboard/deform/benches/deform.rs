//! One β estimation (annex E §III-C) on the reference's ROI: 20 × 20 cm at 0.5 cm (41×41 =
//! 1681 particles), 20 β samples, clusters 3×3, linear and quadratic; the observation is a
//! Gaussian dent (ℓ = 3 cm, 10 mm deep) on a flat patch. Target: ≤ 1 s per estimation.
//!
//! `cargo bench -p deform --bench deform`.

use std::hint::black_box;
use std::time::Instant;

use deform::{
    BetaConfig, HeightGrid, Mode, Push, ShapeMatching, SimConfig, estimate_beta, pushed_pin,
};

/// Runs `f` `runs` times after one warm-up; prints and returns the median, ms.
fn bench<T>(name: &str, runs: usize, mut f: impl FnMut() -> T) -> f64 {
    black_box(f());
    let mut times: Vec<f64> = (0..runs)
        .map(|_| {
            let start = Instant::now();
            black_box(f());
            start.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    times.sort_by(f64::total_cmp);
    let (median, min) = (times[times.len() / 2], times[0]);
    println!("{name:<64} median {median:>9.1} ms, min {min:>9.1} ms ({runs} runs)");
    median
}

fn main() {
    println!("rayon threads: {}", rayon::current_num_threads());
    let (h, n) = (0.005, 41);
    let flat = HeightGrid::from_fn([0.0, 0.0], h, n, n, |_, _| 0.0).expect("grid");
    let (cx, cy, depth, width) = (0.1, 0.1, 0.010, 0.03);
    let dent =
        |x: f64, y: f64| -depth * (-((x - cx).powi(2) + (y - cy).powi(2)) / (width * width)).exp();
    let observed = HeightGrid::from_fn([0.0, 0.0], h, n, n, dent)
        .expect("grid")
        .points();
    let push = Push {
        xy: [cx, cy],
        depth_m: depth,
    };
    for mode in [Mode::Linear, Mode::Quadratic] {
        let cfg = BetaConfig {
            sim: SimConfig {
                mode,
                ..SimConfig::default()
            },
            ..BetaConfig::default()
        };
        let e = estimate_beta(&flat, push, &observed, &cfg).expect("estimate");
        println!(
            "{mode:?}: β = {:.2}, E = {:.3} mm, {} iterations, converged {}",
            e.beta,
            e.error_m * 1e3,
            e.iterations,
            e.converged
        );
        let sm = ShapeMatching::new(&flat, cfg.sim).expect("clusters");
        let pin = pushed_pin(&flat, &push).expect("pin");
        bench(
            &format!("one simulation, β = 0.5, {mode:?}, 41×41, 3×3"),
            5,
            || sm.simulate(0.5, &[pin]).expect("sim"),
        );
        bench(
            &format!("β estimation, 20 samples, {mode:?}, 41×41, 3×3"),
            5,
            || estimate_beta(&flat, push, &observed, &cfg).expect("estimate"),
        );
    }
}
