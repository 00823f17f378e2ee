//! Annex D's costly stages on synthetic tables (tests/common) of N = 5 000 and 21 000 points
//! (§V-B's range): the random field's variance at the Delaunay barycentres (all, and those that
//! meet the area constraint), one exploration step (random field + triangulation + ROI), the
//! GPIS's training and one touch's update, one iso-surface over the 0.7 × 0.6 × 0.6 m VRS.
//!
//! `cargo bench -p tactile --bench tactile`.

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;
use std::sync::Arc;
use std::time::Instant;

use common::{Square, TABLE, table, three_fingers};
use gp::LocalGp;
use tactile::explore::{Model, plan_step};
use tactile::gpis::test_set;
use tactile::triangulation::triangulate;
use tactile::{ExploreConfig, GrfConfig, TerrainGrf, Volume};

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

/// A table with a 10 cm gap and a 12 cm box 10 cm high, about `n` points.
fn scene(n: usize) -> Vec<[f64; 3]> {
    let spacing = (TABLE[0] * TABLE[1] / n as f64).sqrt();
    let gap = Square {
        centre: [0.45, 0.3],
        side: 0.1,
    };
    let bx = Square {
        centre: [0.2, 0.3],
        side: 0.12,
    };
    table(TABLE, spacing, &[gap], &[(bx, 0.1)], 1)
}

fn main() -> Result<(), tactile::Error> {
    println!("rayon threads: {}", rayon::current_num_threads());
    let config = ExploreConfig::default();
    for n in [5_000, 21_000] {
        let points = scene(n);
        let n = points.len();
        let grf = TerrainGrf::fit(&points, &config.grf)?;
        let triangles = triangulate(&points)?;
        let all: Vec<[f64; 2]> = triangles
            .iter()
            .map(|t| [t.barycentre[0], t.barycentre[1]])
            .collect();
        let large: Vec<[f64; 2]> = triangles
            .iter()
            .filter(|t| t.area_m2 >= config.roi.min_area_m2)
            .map(|t| [t.barycentre[0], t.barycentre[1]])
            .collect();
        println!(
            "N = {n}: {} triangles, {} of area >= {} m²; kernel {:?}",
            all.len(),
            large.len(),
            config.roi.min_area_m2,
            grf.kernel()
        );
        bench(&format!("N = {n}: GRF fit, learned kernel"), 5, || {
            TerrainGrf::fit(&points, &config.grf)
        });
        let fixed = GrfConfig {
            learn_kernel: false,
            kernel: *grf.kernel(),
            ..config.grf
        };
        bench(
            &format!("N = {n}: GRF fit, given kernel (k-d tree only)"),
            5,
            || TerrainGrf::fit(&points, &fixed),
        );
        bench(&format!("N = {n}: Delaunay triangulation"), 5, || {
            triangulate(&points)
        });
        bench(
            &format!("N = {n}: GRF variance at all {} barycentres", all.len()),
            5,
            || grf.predict_many(&all),
        );
        bench(
            &format!(
                "N = {n}: GRF variance at the {} area-constrained ones",
                large.len()
            ),
            5,
            || grf.predict_many(&large),
        );
        bench(
            &format!("N = {n}: exploration step, learned kernel"),
            5,
            || plan_step(&points, &config),
        );
        let given = ExploreConfig {
            grf: fixed,
            ..config
        };
        bench(
            &format!("N = {n}: exploration step, given kernel"),
            5,
            || plan_step(&points, &given),
        );

        let grf = Arc::new(grf);
        bench(&format!("N = {n}: GPIS training (1.4 N points)"), 3, || {
            Model::new(&points, grf.clone(), &config)
        });
        let touch = three_fingers([0.45, 0.3], 0.1, -0.08, false);
        let mut model = Model::new(&points, grf.clone(), &config)?;
        let mut added = 0;
        bench(
            &format!("N = {n}: GPIS update, one 3-finger touch"),
            5,
            || {
                for finger in &touch {
                    added = model.touch(finger).map(|r| r.points).unwrap_or(0);
                }
            },
        );
        println!(
            "    ({added} points per finger, GPIS now {} points)",
            model.gpis().len()
        );
        // The update's k-d tree rebuild alone, at the GPIS's size.
        let cloud: Vec<[f64; 3]> = (0..model.gpis().len()).map(|i| points[i % n]).collect();
        let zeros = vec![0.0; cloud.len()];
        bench(
            &format!("N = {n}: k-d tree build over {} points", cloud.len()),
            5,
            || LocalGp::new(&cloud, &zeros, 0.0, config.gpis.kernel, 32),
        );
        let volume = Volume {
            min: [0.0, 0.0, -0.3],
            max: [0.7, 0.6, 0.3],
            cell_m: 0.01,
        };
        let mut triangles_out = 0;
        bench(
            &format!("N = {n}: iso-surface 0.7 x 0.6 x 0.6 m at 1 cm"),
            3,
            || {
                triangles_out = model.mesh(&volume).map(|m| m.triangles.len()).unwrap_or(0);
            },
        );
        println!("    ({triangles_out} triangles)");
        let set = test_set(model.grf(), 0.01, 1.0, 0.03, 0.005)?;
        bench(
            &format!(
                "N = {n}: GPIS mean over Algorithm 1's {} test points",
                set.len()
            ),
            3,
            || model.gpis().mean_many(&set),
        );
    }
    Ok(())
}
