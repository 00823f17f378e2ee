//! Why the descriptors do not carry from the UGV's LiDAR sub-map to the UAV's map: for one
//! trial, at the key-points whose true place has a map key-point within 1 m (repeatable pairs),
//! - how much of each cloud's 2 m support sphere the other cloud covers, and how the two clouds'
//!   normals agree there;
//! - where the true partner's SHOT ranks among all the map's SHOTs, with Tombari's local frame
//!   and with a gravity-aligned one (z up, x the main horizontal direction), and how often the
//!   two frames agree.
//!
//! `view` re-orients the normals by where the sensors were: the sub-map's towards the nearest
//! scan position, the map's up (or, for walls, to the emptier side).
//!
//! `cargo run --release -p missions --example register_ranks -- outdoor|indoor SEED
//! basic|intermediate|complex SCANS [view]`

use nalgebra::{Isometry3, Matrix3, Point3, Vector3};
use registration::cloud::{Normals, PointCloud};
use registration::descriptors::shot;
use registration::keypoints::{IssOptions, iss};
use registration::normals;
use registration::search::Tree3;
use settings::registration::UgvScanner;
use sim_hal::site::SiteKind;
use sim_hal::site::ugv::Setup;

/// SHOT's support radius, m (annex F §V-C), and the pipeline's own voxel and normal radii.
const SUPPORT_M: f32 = 2.0;
const VOXEL_M: f32 = 0.2;
const NORMAL_M: f32 = 0.6;
const ORIENT_M: f32 = 2.0;

/// A cloud down-sampled, with normals and ISS key-points, as the pipeline prepares it.
struct Prepared {
    cloud: PointCloud,
    tree: Tree3,
    keypoints: Vec<usize>,
}

impl Prepared {
    fn new(points: &[[f32; 3]]) -> Self {
        let mut cloud = PointCloud::from_points(points).voxel_down_sample(VOXEL_M);
        let tree = Tree3::new(&cloud.points());
        cloud.set_normals(normals::estimate(&cloud, &tree, NORMAL_M, ORIENT_M));
        let keypoints = iss(&cloud, &tree, &IssOptions::default());
        Self {
            cloud,
            tree,
            keypoints,
        }
    }

    fn normal(&self, i: usize) -> Vector3<f32> {
        self.cloud
            .normals()
            .map_or(Vector3::z(), |n| Vector3::from(n.get(i)))
    }

    fn set_normals(&mut self, rows: &[Vector3<f32>]) {
        self.cloud.set_normals(Normals {
            x: rows.iter().map(|n| n.x).collect(),
            y: rows.iter().map(|n| n.y).collect(),
            z: rows.iter().map(|n| n.z).collect(),
        });
    }
}

fn frame(c: &Prepared, p: Vector3<f32>, gravity: bool) -> Option<Matrix3<f32>> {
    let near = c.tree.within(&[p.x, p.y, p.z], SUPPORT_M);
    if gravity {
        shot::gravity_frame(&c.cloud, p, &near, SUPPORT_M)
    } else {
        shot::local_frame(&c.cloud, p, &near, SUPPORT_M)
    }
}

fn describe(c: &Prepared, p: Vector3<f32>, gravity: bool) -> Option<Vec<f32>> {
    let near = c.tree.within(&[p.x, p.y, p.z], SUPPORT_M);
    shot::shot_with_frame(&c.cloud, p, &near, SUPPORT_M, &frame(c, p, gravity)?)
}

fn distance(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

fn to_f32(p: Point3<f64>) -> [f32; 3] {
    [p.x as f32, p.y as f32, p.z as f32]
}

/// Re-orients the normals by where the sensors were: the sub-map's towards the nearest scan
/// position; the map's up where they are not walls, else to the side with fewer points.
fn orient_by_view(src: &mut Prepared, map: &mut Prepared, sensors: &[[f32; 3]]) {
    let sensor_tree = Tree3::new(sensors);
    let rows: Vec<Vector3<f32>> = (0..src.cloud.len())
        .map(|i| {
            let n = src.normal(i);
            let Some((k, _)) = sensor_tree.nearest(&src.cloud.point(i)) else {
                return n;
            };
            let towards = Vector3::from(sensors[k]) - src.cloud.vector(i);
            if n.dot(&towards) < 0.0 { -n } else { n }
        })
        .collect();
    src.set_normals(&rows);
    let rows: Vec<Vector3<f32>> = (0..map.cloud.len())
        .map(|i| {
            let n = map.normal(i);
            if n.z.abs() >= 0.3 {
                return if n.z < 0.0 { -n } else { n };
            }
            let p = map.cloud.vector(i);
            let (mut ahead, mut behind) = (0, 0);
            for (j, _) in map.tree.within(&map.cloud.point(i), 1.5) {
                let a = (map.cloud.vector(j) - p).dot(&n);
                ahead += usize::from(a > 0.2);
                behind += usize::from(a < -0.2);
            }
            if ahead > behind { -n } else { n }
        })
        .collect();
    map.set_normals(&rows);
}

/// Within the support spheres of the source's key-points: how much of each side the other
/// covers (0.3 m), and how the normals agree where both are.
fn coverage(src: &Prepared, map: &Prepared, truth: &Isometry3<f64>) {
    let inv = truth.inverse();
    let rot = truth.rotation.to_rotation_matrix().matrix().cast::<f32>();
    let (mut src_in, mut src_covered, mut map_in, mut map_covered) = (0usize, 0, 0, 0);
    let (mut pairs, mut axes, mut signs) = (0usize, 0, 0);
    for &i in &src.keypoints {
        let q = to_f32(truth * Point3::from(src.cloud.vector(i).cast::<f64>()));
        for (j, _) in src.tree.within(&src.cloud.point(i), SUPPORT_M) {
            src_in += 1;
            let m = to_f32(truth * Point3::from(src.cloud.vector(j).cast::<f64>()));
            if let Some((k, d2)) = map.tree.nearest(&m)
                && d2 < 0.09
            {
                src_covered += 1;
                let c = (rot * src.normal(j)).dot(&map.normal(k));
                pairs += 1;
                axes += usize::from(c.abs() > 0.9);
                signs += usize::from(c > 0.9);
            }
        }
        for (j, _) in map.tree.within(&q, SUPPORT_M) {
            map_in += 1;
            let m = to_f32(inv * Point3::from(map.cloud.vector(j).cast::<f64>()));
            map_covered += usize::from(src.tree.nearest(&m).is_some_and(|(_, d2)| d2 < 0.09));
        }
    }
    let pc = |a: usize, b: usize| 100.0 * a as f64 / b.max(1) as f64;
    println!(
        "support spheres: source {src_in} points, {:.0} % with a map point within 0.3 m; map \
         {map_in} points, {:.0} % with a source point within 0.3 m; normals there: axes agree \
         {:.0} %, signs too {:.0} %",
        pc(src_covered, src_in),
        pc(map_covered, map_in),
        pc(axes, pairs),
        pc(signs, pairs)
    );
}

/// The true partner's rank among the map's descriptors, per repeatable pair.
fn ranks(src: &Prepared, map: &Prepared, truth: &Isometry3<f64>, gravity: bool) {
    let map_kp: Vec<[f32; 3]> = map.keypoints.iter().map(|&j| map.cloud.point(j)).collect();
    let kp_tree = Tree3::new(&map_kp);
    let map_desc: Vec<Option<Vec<f32>>> = map
        .keypoints
        .iter()
        .map(|&j| describe(map, map.cloud.vector(j), gravity))
        .collect();
    let rot = truth.rotation.to_rotation_matrix().matrix().cast::<f32>();
    let (mut pairs, mut top1, mut top5, mut exact_nearest, mut frames_agree) = (0, 0, 0, 0, 0);
    let mut rank_list = Vec::new();
    for &i in &src.keypoints {
        let p = src.cloud.vector(i);
        let q = to_f32(truth * Point3::from(p.cast::<f64>()));
        let Some((k, _)) = kp_tree.nearest(&q).filter(|&(_, d2)| d2 <= 1.0) else {
            continue;
        };
        let (Some(ds), Some(dk)) = (describe(src, p, gravity), map_desc[k].as_ref()) else {
            continue;
        };
        let to_true = distance(&ds, dk);
        let rank = map_desc
            .iter()
            .flatten()
            .filter(|m| distance(&ds, m) < to_true)
            .count();
        pairs += 1;
        top1 += usize::from(rank == 0);
        top5 += usize::from(rank < 5);
        rank_list.push(rank);
        // The descriptor computed at the exact true place in the map, not at its key-point.
        if let Some(dx) = describe(map, Vector3::from(q), gravity) {
            let best = map_desc
                .iter()
                .flatten()
                .map(|m| distance(&ds, m))
                .fold(f32::MAX, f32::min);
            exact_nearest += usize::from(distance(&ds, &dx) <= best);
        }
        let mk = map.cloud.vector(map.keypoints[k]);
        if let (Some(fs), Some(fm)) = (frame(src, p, gravity), frame(map, mk, gravity)) {
            let x = (rot * fs.row(0).transpose()).dot(&fm.row(0).transpose());
            let z = (rot * fs.row(2).transpose()).dot(&fm.row(2).transpose());
            frames_agree += usize::from(x > 0.94 && z > 0.94);
        }
    }
    rank_list.sort_unstable();
    let median = rank_list.get(rank_list.len() / 2).copied().unwrap_or(0);
    println!(
        "{}: {pairs} repeatable pairs of {} source / {} map key-points; the true partner nearest \
         in {top1}, among the 5 nearest in {top5}, median rank {median}; the descriptor at the \
         exact true place nearest in {exact_nearest}; frames within 20° in {frames_agree}",
        if gravity {
            "gravity-aligned frame"
        } else {
            "Tombari's frame"
        },
        src.keypoints.len(),
        map.keypoints.len()
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: register_ranks outdoor|indoor SEED SETUP SCANS [view]";
    if !(4..=5).contains(&args.len()) {
        eprintln!("{usage}");
        std::process::exit(2);
    }
    let kind = match args[0].as_str() {
        "outdoor" => SiteKind::Outdoor,
        "indoor" => SiteKind::Indoor,
        _ => {
            eprintln!("{usage}");
            std::process::exit(2);
        }
    };
    let (Ok(seed), Some(setup), Ok(n)) = (
        args[1].parse::<u64>(),
        Setup::ALL.into_iter().find(|s| s.name() == args[2]),
        args[3].parse::<usize>(),
    ) else {
        eprintln!("{usage}");
        std::process::exit(2);
    };
    let trial =
        missions::kinds::registration::sweep::Trial::draw(kind, UgvScanner::Multibeam, seed);
    let (source, target) = trial.clouds(setup, n as u32, 5.0);
    let truth = trial.rigid_truth(&source);
    let mut src = Prepared::new(&source);
    let mut map = Prepared::new(&target);
    if args.get(4).map(String::as_str) == Some("view") {
        let sensors: Vec<[f32; 3]> = trial
            .run
            .scans
            .iter()
            .take(n)
            .map(|s| s.odometry.p.map(|v| v as f32))
            .collect();
        orient_by_view(&mut src, &mut map, &sensors);
        println!("normals oriented by view: the sub-map's to the sensors, the map's up or free");
    }
    coverage(&src, &map, &truth);
    ranks(&src, &map, &truth, false);
    ranks(&src, &map, &truth, true);
}
