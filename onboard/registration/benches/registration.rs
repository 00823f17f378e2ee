//! The registration's costly stages on synthetic scenes (tests/common): FPFH and SHOT
//! description of 10 000 key-points, descriptor matching of 10 000 against 10 000 by k-d tree
//! and by brute force, one RANSAC, one ICP, and whole registrations (table III's "per scan").
//!
//! `cargo bench -p registration --bench registration`.

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;
use std::time::Instant;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use registration::descriptors::{fpfh, shot};
use registration::estimation::ransac::{RansacOptions, ransac};
use registration::icp::{IcpOptions, icp};
use registration::matching::{Search, nearest_k};
use registration::search::Tree3;
use registration::{Method, PointCloud, normals, register};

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
    println!("{name:<48} median {median:>9.1} ms, min {min:>9.1} ms ({runs} runs)");
    median
}

fn main() {
    let threads = rayon::current_num_threads();
    println!("rayon threads: {threads}");

    // A 60 m site: 0.2 m voxels, normals, 10 000 key-points spread evenly over it.
    let scene = common::Scene::new(60.0, 90, 30, 1);
    let mut cloud =
        PointCloud::from_points(&scene.sample(30.0, 0.02, 2, |_| true)).voxel_down_sample(0.2);
    let tree = Tree3::new(&cloud.points());
    cloud.set_normals(normals::estimate(&cloud, &tree, 0.5, 1.5));
    let step = (cloud.len() / 10_000).max(1);
    let keys: Vec<usize> = (0..cloud.len()).step_by(step).take(10_000).collect();
    println!("cloud {} points, {} key-points", cloud.len(), keys.len());
    for radius in [1.0f32, 2.0] {
        bench(
            &format!("FPFH of 10 000 key-points, r = {radius} m"),
            5,
            || fpfh::describe(&cloud, &tree, radius, &keys),
        );
        bench(
            &format!("SHOT of 10 000 key-points, r = {radius} m"),
            5,
            || shot::describe(&cloud, &tree, radius, &keys),
        );
    }

    // Matching: the descriptors of the same key-points in a second sampling of the site.
    let mut other =
        PointCloud::from_points(&scene.sample(30.0, 0.02, 3, |_| true)).voxel_down_sample(0.2);
    let other_tree = Tree3::new(&other.points());
    other.set_normals(normals::estimate(&other, &other_tree, 0.5, 1.5));
    let other_keys: Vec<usize> = (0..other.len())
        .step_by((other.len() / 10_000).max(1))
        .take(10_000)
        .collect();
    let (fa, fb) = (
        fpfh::describe(&cloud, &tree, 1.0, &keys),
        fpfh::describe(&other, &other_tree, 1.0, &other_keys),
    );
    let (sa, sb) = (
        shot::describe(&cloud, &tree, 1.0, &keys),
        shot::describe(&other, &other_tree, 1.0, &other_keys),
    );
    bench("match FPFH 10k x 10k, k-d tree (2 nearest)", 5, || {
        nearest_k(&fa, &fb, 2, Search::KdTree)
    });
    bench("match FPFH 10k x 10k, brute force (2 nearest)", 5, || {
        nearest_k(&fa, &fb, 2, Search::BruteForce)
    });
    bench("match SHOT 10k x 10k, brute force (2 nearest)", 3, || {
        nearest_k(&sa, &sb, 2, Search::BruteForce)
    });

    // RANSAC: 2000 correspondences, 90 % outliers.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let truth = common::true_transform();
    let mut draw = || {
        Vector3::new(
            rng.random_range(-30.0..30.0),
            rng.random_range(-30.0..30.0),
            rng.random_range(0.0..3.0),
        )
    };
    let mut src = Vec::new();
    let mut dst = Vec::new();
    for i in 0..2000 {
        let p = draw();
        src.push(p);
        dst.push(if i % 10 == 0 {
            (truth * Point3::from(p)).coords
        } else {
            draw()
        });
    }
    bench("RANSAC, 2000 correspondences, 90 % outliers", 5, || {
        ransac(&src, &dst, &RansacOptions::default(), 1)
    });

    // ICP: the test problem's clouds, 0.3 m and 3° off.
    let (source, target, truth) = common::problem(11);
    let source = source.voxel_down_sample(0.2);
    let mut target = target.voxel_down_sample(0.2);
    let target_tree = Tree3::new(&target.points());
    target.set_normals(normals::estimate(&target, &target_tree, 0.5, 1.5));
    let start = Isometry3::from_parts(
        Translation3::new(0.3, -0.2, 0.1),
        UnitQuaternion::from_euler_angles(0.0, 0.0, 0.05),
    ) * truth;
    println!(
        "ICP source {} points, target {} points",
        source.len(),
        target.len()
    );
    bench("ICP point-to-plane, 30 iterations at most", 5, || {
        icp(
            &source,
            &target,
            &target_tree,
            start,
            &IcpOptions::default(),
        )
    });

    // Whole registrations of the test problem, per stage.
    let (source, target, _) = common::problem(11);
    for method in [
        Method::Fpfh,
        Method::FpfhGr,
        Method::Shot,
        Method::ShotGr,
        Method::ShotFgr,
        Method::EsfSeg,
    ] {
        let opt = common::options(method);
        let mut last = None;
        bench(&format!("register {method} (24 m scene)"), 5, || {
            last = register(&source, &target, &opt).ok();
        });
        if let Some(r) = last {
            let t = r.time_ms;
            println!(
                "    stages ms: keypoints {:.1}, descriptors {:.1}, matching {:.1}, estimation {:.1}, refinement {:.1}, total {:.1}",
                t.keypoints, t.descriptors, t.matching, t.estimation, t.refinement, t.total
            );
        }
    }
}
