//! Whether the trials register when the two maps are compared where both modalities see the
//! same thing: the footprints of vertical surfaces (walls, vehicles' sides, poles, machines),
//! projected on the ground plane. Both maps are gravity-aligned to within the UAV's tilt (its
//! IMU; the UGV's), so the search is over yaw and a planar translation: every pair of a
//! sub-map cell and a map cell votes for the translation that would lay one on the other, per
//! yaw, and the best few peaks are lifted to 3-D (height from the ground's cells) and refined
//! by the pipeline's ICP; the refined one that fits best wins. Aerial-ground alignment on
//! projected structure, as in Kümmerle et al. 2011 (ground LiDAR against aerial edges).
//!
//! `cargo run --release -p missions --example register_footprint -- outdoor|indoor SEED0 TRIALS
//! basic|intermediate|complex SCANS`

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rayon::prelude::*;
use registration::cloud::PointCloud;
use registration::icp::{IcpOptions, evaluate, icp};
use registration::normals;
use registration::search::Tree3;
use settings::registration::UgvScanner;
use sim_hal::site::SiteKind;
use sim_hal::site::ugv::{Setup, errors};
use std::time::Instant;

const VOXEL_M: f32 = 0.2;
const NORMAL_M: f32 = 0.6;
const ORIENT_M: f32 = 2.0;
/// A point is on a vertical surface when its normal is within this of horizontal (|n_z|).
const VERTICAL_NZ: f32 = 0.35;
/// A point is on the ground (for the height) when its normal is within this of vertical.
const GROUND_NZ: f32 = 0.9;
/// The footprint grid, m.
const CELL_M: f32 = 0.5;
/// Yaw steps over the full turn.
const YAWS: usize = 180;
/// Peaks refined by ICP.
const PEAKS: usize = 4;

struct Prepared {
    cloud: PointCloud,
    tree: Tree3,
    /// Occupied footprint cells of vertical surfaces (cell centres, m).
    walls: Vec<[f32; 2]>,
    /// Ground points (x, y, z).
    ground: Vec<[f32; 3]>,
}

impl Prepared {
    fn new(points: &[[f32; 3]]) -> Self {
        let mut cloud = PointCloud::from_points(points).voxel_down_sample(VOXEL_M);
        let tree = Tree3::new(&cloud.points());
        cloud.set_normals(normals::estimate(&cloud, &tree, NORMAL_M, ORIENT_M));
        let n = cloud.normals().expect("normals were just set");
        let mut cells = std::collections::HashSet::new();
        let mut ground = Vec::new();
        for i in 0..cloud.len() {
            let nz = n.get(i)[2].abs();
            let p = cloud.point(i);
            if nz < VERTICAL_NZ {
                cells.insert((
                    (p[0] / CELL_M).floor() as i32,
                    (p[1] / CELL_M).floor() as i32,
                ));
            } else if nz > GROUND_NZ {
                ground.push(p);
            }
        }
        let mut walls: Vec<[f32; 2]> = cells
            .into_iter()
            .map(|(i, j)| [(i as f32 + 0.5) * CELL_M, (j as f32 + 0.5) * CELL_M])
            .collect();
        walls.sort_by(|a, b| a.partial_cmp(b).expect("finite"));
        Self {
            cloud,
            tree,
            walls,
            ground,
        }
    }
}

/// A planar hypothesis: yaw, translation in x and y, and its votes.
#[derive(Clone, Copy, Debug)]
struct Peak {
    yaw: f32,
    tx: f32,
    ty: f32,
    votes: u32,
}

/// The best translation for one yaw by voting every pair of footprint cells, the
/// accumulator smoothed over 3 × 3 cells.
fn vote(src: &[[f32; 2]], dst: &[[f32; 2]], yaw: f32) -> Peak {
    let (s, c) = yaw.sin_cos();
    let rotated: Vec<[f32; 2]> = src
        .iter()
        .map(|p| [c * p[0] - s * p[1], s * p[0] + c * p[1]])
        .collect();
    let bounds = |v: &[[f32; 2]], k: usize| {
        v.iter().fold((f32::MAX, f32::MIN), |(lo, hi), p| {
            (lo.min(p[k]), hi.max(p[k]))
        })
    };
    let (dx0, dx1) = bounds(dst, 0);
    let (dy0, dy1) = bounds(dst, 1);
    let (sx0, sx1) = bounds(&rotated, 0);
    let (sy0, sy1) = bounds(&rotated, 1);
    let (x0, y0) = (dx0 - sx1 - CELL_M, dy0 - sy1 - CELL_M);
    let w = (((dx1 - sx0) - x0) / CELL_M).ceil() as usize + 2;
    let h = (((dy1 - sy0) - y0) / CELL_M).ceil() as usize + 2;
    let mut acc = vec![0u32; w * h];
    for r in &rotated {
        for d in dst {
            let i = ((d[0] - r[0] - x0) / CELL_M).floor() as usize;
            let j = ((d[1] - r[1] - y0) / CELL_M).floor() as usize;
            acc[j * w + i] += 1;
        }
    }
    let mut best = Peak {
        yaw,
        tx: 0.0,
        ty: 0.0,
        votes: 0,
    };
    for j in 1..h - 1 {
        for i in 1..w - 1 {
            let v: u32 = (j - 1..=j + 1)
                .flat_map(|jj| (i - 1..=i + 1).map(move |ii| (jj, ii)))
                .map(|(jj, ii)| acc[jj * w + ii])
                .sum();
            if v > best.votes {
                best = Peak {
                    yaw,
                    tx: x0 + (i as f32 + 0.5) * CELL_M,
                    ty: y0 + (j as f32 + 0.5) * CELL_M,
                    votes: v,
                };
            }
        }
    }
    best
}

/// The height offset that lays the sub-map's ground on the map's: the mode of the height
/// differences of ground points in the same footprint cell.
fn height(src: &Prepared, dst: &Prepared, p: &Peak) -> f32 {
    let mut map = std::collections::HashMap::<(i32, i32), Vec<f32>>::new();
    for g in &dst.ground {
        let k = (
            (g[0] / CELL_M).floor() as i32,
            (g[1] / CELL_M).floor() as i32,
        );
        map.entry(k).or_default().push(g[2]);
    }
    let (s, c) = p.yaw.sin_cos();
    let mut hist = std::collections::HashMap::<i32, u32>::new();
    for g in src.ground.iter().step_by(4) {
        let x = c * g[0] - s * g[1] + p.tx;
        let y = s * g[0] + c * g[1] + p.ty;
        let k = ((x / CELL_M).floor() as i32, (y / CELL_M).floor() as i32);
        if let Some(zs) = map.get(&k) {
            for z in zs {
                *hist.entry(((z - g[2]) / 0.2).round() as i32).or_default() += 1;
            }
        }
    }
    hist.into_iter()
        .max_by_key(|&(b, n)| (n, -b))
        .map_or(0.0, |(b, _)| b as f32 * 0.2)
}

fn isometry(p: &Peak, z: f32) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(f64::from(p.tx), f64::from(p.ty), f64::from(z)),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), f64::from(p.yaw)),
    )
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: register_footprint outdoor|indoor SEED0 TRIALS SETUP SCANS";
    let parsed = (args.len() == 5).then(|| {
        let kind = match args[0].as_str() {
            "outdoor" => Some(SiteKind::Outdoor),
            "indoor" => Some(SiteKind::Indoor),
            _ => None,
        };
        (
            kind,
            args[1].parse::<u64>().ok(),
            args[2].parse::<u64>().ok(),
            Setup::ALL.into_iter().find(|s| s.name() == args[3]),
            args[4].parse::<u32>().ok(),
        )
    });
    let Some((Some(kind), Some(seed0), Some(trials), Some(setup), Some(n))) = parsed else {
        eprintln!("{usage}");
        std::process::exit(2);
    };
    let mut ok = 0;
    for seed in seed0..seed0 + trials {
        let trial =
            missions::kinds::registration::sweep::Trial::draw(kind, UgvScanner::Multibeam, seed);
        let (source, target) = trial.clouds(setup, n, 5.0);
        let t0 = Instant::now();
        let src = Prepared::new(&source);
        let dst = Prepared::new(&target);
        let t_prep = t0.elapsed();
        let peaks: Vec<Peak> = (0..YAWS)
            .into_par_iter()
            .map(|k| {
                vote(
                    &src.walls,
                    &dst.walls,
                    k as f32 * std::f32::consts::TAU / YAWS as f32,
                )
            })
            .collect();
        // Local maxima over the turn only: neighbouring yaws repeat one peak.
        let mut peaks: Vec<Peak> = (0..YAWS)
            .filter(|&k| {
                let v = peaks[k].votes;
                v >= peaks[(k + 1) % YAWS].votes && v >= peaks[(k + YAWS - 1) % YAWS].votes
            })
            .map(|k| peaks[k])
            .collect();
        peaks.sort_by(|a, b| b.votes.cmp(&a.votes));
        let t_vote = t0.elapsed();
        let opt = IcpOptions::default();
        let best = peaks
            .iter()
            .take(PEAKS)
            .map(|p| {
                let init = isometry(p, height(&src, &dst, p));
                let t = icp(&src.cloud, &dst.cloud, &dst.tree, init, &opt);
                let fit = evaluate(&src.cloud, &dst.tree, &t, 0.5);
                (t, fit, *p)
            })
            .max_by(|a, b| a.1.fitness.total_cmp(&b.1.fitness))
            .expect("at least one peak");
        let m = best.0.to_homogeneous();
        let est: [[f64; 4]; 4] = core::array::from_fn(|i| core::array::from_fn(|j| m[(i, j)]));
        let (e_t, e_r) = errors(&trial.run, &trial.uav.frame, &source, &est);
        let success = e_t <= 3.0 && e_r.to_degrees() <= 5.0;
        ok += usize::from(success);
        let truth_yaw = {
            let r = trial.rigid_truth(&source).rotation;
            let v = r * Vector3::x();
            v.y.atan2(v.x).to_degrees()
        };
        println!(
            "seed {seed}: {} walls {} / {} ground {} / {}; peaks {:?}; truth yaw {truth_yaw:.1}; \
             chosen yaw {:.1} votes {} fitness {:.2}; e_t {e_t:.2} m e_r {:.2} deg {}; prep {:.0} ms vote {:.0} ms total {:.0} ms",
            setup.name(),
            src.walls.len(),
            dst.walls.len(),
            src.ground.len(),
            dst.ground.len(),
            peaks
                .iter()
                .take(PEAKS)
                .map(|p| (p.yaw.to_degrees().round() as i32, p.votes))
                .collect::<Vec<_>>(),
            best.2.yaw.to_degrees(),
            best.2.votes,
            best.1.fitness,
            e_r.to_degrees(),
            if success { "OK" } else { "fail" },
            t_prep.as_secs_f64() * 1e3,
            (t_vote - t_prep).as_secs_f64() * 1e3,
            t0.elapsed().as_secs_f64() * 1e3,
        );
    }
    println!("{ok} of {trials} within 3 m and 5 deg");
}
