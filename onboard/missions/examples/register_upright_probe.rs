//! Whether SHOT in a gravity-aligned frame, matched to its k nearest and estimated by upright
//! (four-degree-of-freedom, two-point) RANSAC, registers a trial: how many correspondences are
//! true (within 1 m of the truth), at which rank, and the estimate's errors before ICP.
//!
//! `cargo run --release -p missions --example register_upright_probe -- outdoor|indoor SEED
//! basic|intermediate|complex SCANS K`; `UP_SRC_GRID=G` (or `UP_MAP_GRID`) describes one point per
//! G-metre cell of the sub-map (the map) instead of its ISS key-points.

use std::time::Instant;

use nalgebra::{Point3, Vector3};
use registration::cloud::PointCloud;
use registration::descriptors::shot;
use registration::estimation::Estimate;
use registration::estimation::ransac::{RansacOptions, ransac};
use registration::estimation::upright::{UprightOptions, ransac_upright};
use registration::keypoints::{IssOptions, iss};
use registration::matching::{Search, nearest_k};
use registration::normals;
use registration::search::Tree3;
use settings::registration::UgvScanner;
use sim_hal::site::SiteKind;
use sim_hal::site::ugv::{Setup, errors};

/// The pipeline's defaults (`RegistrationOptions::default`).
const SUPPORT_M: f32 = 2.0;
const VOXEL_M: f32 = 0.2;
const NORMAL_M: f32 = 0.6;
const ORIENT_M: f32 = 2.0;

struct Prepared {
    cloud: PointCloud,
    keypoints: Vec<usize>,
    descriptors: registration::descriptors::Descriptors,
}

impl Prepared {
    /// `grid_m`: features one per cell of that side instead of ISS key-points.
    fn new(points: &[[f32; 3]], grid_m: Option<f32>) -> Self {
        let mut cloud = PointCloud::from_points(points).voxel_down_sample(VOXEL_M);
        let tree = Tree3::new(&cloud.points());
        cloud.set_normals(normals::estimate(&cloud, &tree, NORMAL_M, ORIENT_M));
        let keypoints = match grid_m {
            None => iss(&cloud, &tree, &IssOptions::default()),
            Some(g) => {
                let mut seen = std::collections::HashSet::new();
                (0..cloud.len())
                    .filter(|&i| seen.insert(cloud.point(i).map(|v| (v / g).floor() as i64)))
                    .collect()
            }
        };
        let descriptors = shot::describe_upright(&cloud, &tree, SUPPORT_M, &keypoints);
        Self {
            cloud,
            keypoints,
            descriptors,
        }
    }

    fn keypoint(&self, row: usize) -> Vector3<f64> {
        self.cloud.vector(self.keypoints[row]).cast()
    }
}

/// The cell side in the environment variable `name`, if set; a value that is not a positive
/// number is refused (exit 2), not ignored.
fn grid(name: &str) -> Option<f32> {
    let v = std::env::var(name).ok()?;
    match v.parse::<f32>() {
        Ok(g) if g.is_finite() && g > 0.0 => Some(g),
        _ => {
            eprintln!("{name}={v}: a cell side in metres, positive");
            std::process::exit(2);
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: register_upright_probe outdoor|indoor SEED SETUP SCANS K";
    let parsed = (args.len() == 5).then(|| {
        (
            match args[0].as_str() {
                "outdoor" => Some(SiteKind::Outdoor),
                "indoor" => Some(SiteKind::Indoor),
                _ => None,
            },
            args[1].parse::<u64>().ok(),
            Setup::ALL.into_iter().find(|s| s.name() == args[2]),
            args[3].parse::<usize>().ok(),
            args[4].parse::<usize>().ok(),
        )
    });
    let Some((Some(kind), Some(seed), Some(setup), Some(n), Some(k))) = parsed else {
        eprintln!("{usage}");
        std::process::exit(2);
    };
    let (src_grid, map_grid) = (grid("UP_SRC_GRID"), grid("UP_MAP_GRID"));
    let trial =
        missions::kinds::registration::sweep::Trial::draw(kind, UgvScanner::Multibeam, seed);
    let (source, target) = trial.clouds(setup, n as u32, 5.0);
    let truth = trial.rigid_truth(&source);
    let src = Prepared::new(&source, src_grid);
    let map = Prepared::new(&target, map_grid);
    let nn = nearest_k(&src.descriptors, &map.descriptors, k, Search::Auto);
    let (mut s, mut d) = (Vec::new(), Vec::new());
    let mut true_at_rank = vec![0usize; k];
    let mut sources_with_a_true = 0;
    for (i, near) in nn.iter().enumerate() {
        let p = src.keypoint(i);
        let q = truth * Point3::from(p);
        let mut any = false;
        for (rank, &(j, _)) in near.iter().enumerate() {
            let m = map.keypoint(j);
            if (q.coords - m).norm() <= 1.0 {
                true_at_rank[rank] += 1;
                any = true;
            }
            s.push(p);
            d.push(m);
        }
        sources_with_a_true += usize::from(any);
    }
    println!(
        "{} source / {} map key-points; {} correspondences, true (within 1 m) {} ({} sources), \
         by rank {:?}",
        src.keypoints.len(),
        map.keypoints.len(),
        s.len(),
        true_at_rank.iter().sum::<usize>(),
        sources_with_a_true,
        true_at_rank
    );
    let report = |name: &str, e: Option<Estimate>, start: Instant| {
        let Some(e) = e else {
            println!("{name}: no estimate");
            return;
        };
        let m = e.transform.to_homogeneous();
        let rows: [[f64; 4]; 4] = core::array::from_fn(|r| core::array::from_fn(|c| m[(r, c)]));
        let (e_t, e_r) = errors(&trial.run, &trial.uav.frame, &source, &rows);
        println!(
            "{name}: {} inliers, e_t {e_t:.2} m, e_r {:.2}°, {} ms",
            e.inliers.len(),
            e_r.to_degrees(),
            start.elapsed().as_millis()
        );
    };
    let start = Instant::now();
    let upright = ransac_upright(&s, &d, &UprightOptions::default(), seed);
    report("upright RANSAC (2 points, 4 DoF)", upright, start);
    // The baseline on the same correspondences: table I's RANSAC (3 points, 6 DoF), its
    // threshold set to the upright one's.
    let start = Instant::now();
    let options = RansacOptions {
        inlier_m: UprightOptions::default().inlier_m,
        ..RansacOptions::default()
    };
    report(
        "RANSAC (3 points, 6 DoF)",
        ransac(&s, &d, &options, seed),
        start,
    );
}
