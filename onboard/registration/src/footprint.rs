//! Footprint registration (ours, beyond annex F's table I): the two maps compared where both
//! modalities see the same thing, the footprints of vertical surfaces (walls, vehicles' sides,
//! poles, machines) projected on the ground plane.
//!
//! Why: a local descriptor's support differs between a ground LiDAR's partial, occlusion-bound
//! view and a reconstruction seen from above (README, "UAV–UGV registration missions"); where
//! a wall stands does not. Both maps are gravity-aligned to within their IMUs' tilt, so the
//! search is over yaw and a planar translation: per yaw, every pair of a source cell and a
//! target cell votes for the translation that lays one on the other (a Hough transform of the
//! 2-D correlation), the height comes from the ground cells under the footprint, and the best
//! few peaks go on to ICP. Aligning ground scans on structure seen from the air is Kümmerle et
//! al. 2011's prior (ground LiDAR against aerial-image edges); the voting is ours.

use std::collections::{HashMap, HashSet};

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rayon::prelude::*;

use crate::cloud::PointCloud;

/// Footprint parameters (ours).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FootprintOptions {
    /// Side of the footprint grid, m.
    pub cell_m: f32,
    /// A point is on a vertical surface when |n_z| is below this.
    pub vertical_nz: f32,
    /// A point is on the ground (for the height) when |n_z| is above this.
    pub ground_nz: f32,
    /// Yaw hypotheses over the full turn.
    pub yaw_steps: usize,
    /// Peaks (local maxima over yaw) lifted to 3-D and refined.
    pub peaks: usize,
    /// Bin of the height vote, m.
    pub height_bin_m: f32,
}

impl Default for FootprintOptions {
    fn default() -> Self {
        Self {
            cell_m: 0.5,
            vertical_nz: 0.35,
            ground_nz: 0.9,
            yaw_steps: 180,
            peaks: 4,
            height_bin_m: 0.2,
        }
    }
}

type Cell = (i32, i32);

fn cell_of(x: f32, y: f32, side: f32) -> Cell {
    ((x / side).floor() as i32, (y / side).floor() as i32)
}

/// A cloud's footprint: the occupied cells of its vertical surfaces, and its ground heights
/// per cell.
#[derive(Debug, Clone)]
pub struct Footprint {
    /// Centres of the occupied cells, m, in a fixed order.
    walls: Vec<[f32; 2]>,
    /// Ground points' heights by cell.
    ground: HashMap<Cell, Vec<f32>>,
    /// Ground points (every one, for the source side of the height vote).
    ground_points: Vec<[f32; 3]>,
    cell_m: f32,
}

impl Footprint {
    /// The footprint of `cloud`, whose normals must be set (`None` otherwise).
    pub fn of(cloud: &PointCloud, opt: &FootprintOptions) -> Option<Self> {
        let normals = cloud.normals()?;
        let mut cells = HashSet::new();
        let mut ground: HashMap<Cell, Vec<f32>> = HashMap::new();
        let mut ground_points = Vec::new();
        for i in 0..cloud.len() {
            let nz = normals.get(i)[2].abs();
            let p = cloud.point(i);
            if nz < opt.vertical_nz {
                cells.insert(cell_of(p[0], p[1], opt.cell_m));
            } else if nz > opt.ground_nz {
                ground
                    .entry(cell_of(p[0], p[1], opt.cell_m))
                    .or_default()
                    .push(p[2]);
                ground_points.push(p);
            }
        }
        let mut cells: Vec<Cell> = cells.into_iter().collect();
        cells.sort_unstable();
        let walls = cells
            .into_iter()
            .map(|(i, j)| [(i as f32 + 0.5) * opt.cell_m, (j as f32 + 0.5) * opt.cell_m])
            .collect();
        Some(Self {
            walls,
            ground,
            ground_points,
            cell_m: opt.cell_m,
        })
    }

    /// Occupied cells of vertical surfaces.
    pub fn cells(&self) -> usize {
        self.walls.len()
    }
}

/// A transform hypothesis: a yaw, a translation, and the votes its planar part got.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hypothesis {
    /// Rotation about z, rad.
    pub yaw: f32,
    /// Translation, m.
    pub translation: [f32; 3],
    /// Pairs of cells that agreed with it (3 × 3 cells about the peak).
    pub votes: u32,
}

impl Hypothesis {
    /// As a rigid transform (source into target).
    pub fn isometry(&self) -> Isometry3<f64> {
        let t = self.translation.map(f64::from);
        Isometry3::from_parts(
            Translation3::new(t[0], t[1], t[2]),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), f64::from(self.yaw)),
        )
    }
}

/// The best planar translation for one yaw, by voting every pair of cells; the accumulator is
/// summed over 3 × 3 cells so that a peak split across a cell border still counts whole.
fn vote(src: &[[f32; 2]], dst: &[[f32; 2]], yaw: f32, side: f32) -> Hypothesis {
    let (s, c) = yaw.sin_cos();
    let rotated: Vec<[f32; 2]> = src
        .iter()
        .map(|p| [c * p[0] - s * p[1], s * p[0] + c * p[1]])
        .collect();
    let span = |v: &[[f32; 2]], k: usize| {
        v.iter().fold((f32::MAX, f32::MIN), |(lo, hi), p| {
            (lo.min(p[k]), hi.max(p[k]))
        })
    };
    let ((dx0, dx1), (dy0, dy1)) = (span(dst, 0), span(dst, 1));
    let ((sx0, sx1), (sy0, sy1)) = (span(&rotated, 0), span(&rotated, 1));
    let (x0, y0) = (dx0 - sx1 - side, dy0 - sy1 - side);
    let w = (((dx1 - sx0) - x0) / side).ceil() as usize + 2;
    let h = (((dy1 - sy0) - y0) / side).ceil() as usize + 2;
    let mut acc = vec![0u32; w * h];
    for r in &rotated {
        for d in dst {
            let i = ((d[0] - r[0] - x0) / side) as usize;
            let j = ((d[1] - r[1] - y0) / side) as usize;
            acc[j * w + i] += 1;
        }
    }
    let mut best = Hypothesis {
        yaw,
        translation: [0.0; 3],
        votes: 0,
    };
    for j in 1..h - 1 {
        for i in 1..w - 1 {
            let votes: u32 = (j - 1..=j + 1)
                .map(|jj| acc[jj * w + i - 1] + acc[jj * w + i] + acc[jj * w + i + 1])
                .sum();
            if votes > best.votes {
                best.votes = votes;
                best.translation = [
                    x0 + (i as f32 + 0.5) * side,
                    y0 + (j as f32 + 0.5) * side,
                    0.0,
                ];
            }
        }
    }
    best
}

/// The height that lays the source's ground on the target's under a planar hypothesis: the
/// mode of the height differences of ground points in the same cell (0 with no overlap).
fn height(src: &Footprint, dst: &Footprint, h: &Hypothesis, bin_m: f32) -> f32 {
    let (s, c) = h.yaw.sin_cos();
    let mut hist: HashMap<i32, u32> = HashMap::new();
    // Every fourth source point: the ground is dense, the mode does not need them all.
    for g in src.ground_points.iter().step_by(4) {
        let x = c * g[0] - s * g[1] + h.translation[0];
        let y = s * g[0] + c * g[1] + h.translation[1];
        if let Some(zs) = dst.ground.get(&cell_of(x, y, dst.cell_m)) {
            for z in zs {
                *hist.entry(((z - g[2]) / bin_m).round() as i32).or_default() += 1;
            }
        }
    }
    hist.into_iter()
        .max_by_key(|&(bin, n)| (n, -bin))
        .map_or(0.0, |(bin, _)| bin as f32 * bin_m)
}

/// The best `opt.peaks` hypotheses, most votes first: the local maxima over yaw of each yaw's
/// best translation, each given its height. Empty when either footprint has no cells.
pub fn hypotheses(src: &Footprint, dst: &Footprint, opt: &FootprintOptions) -> Vec<Hypothesis> {
    let n = opt.yaw_steps.max(1);
    if src.walls.is_empty() || dst.walls.is_empty() {
        return Vec::new();
    }
    let per_yaw: Vec<Hypothesis> = (0..n)
        .into_par_iter()
        .map(|k| {
            let yaw = k as f32 * std::f32::consts::TAU / n as f32;
            vote(&src.walls, &dst.walls, yaw, dst.cell_m)
        })
        .collect();
    // Neighbouring yaws repeat one peak: keep the local maxima over the turn.
    let mut peaks: Vec<Hypothesis> = (0..n)
        .filter(|&k| {
            let v = per_yaw[k].votes;
            v > 0 && v >= per_yaw[(k + 1) % n].votes && v >= per_yaw[(k + n - 1) % n].votes
        })
        .map(|k| per_yaw[k])
        .collect();
    peaks.sort_by(|a, b| b.votes.cmp(&a.votes).then(a.yaw.total_cmp(&b.yaw)));
    peaks.truncate(opt.peaks.max(1));
    for p in &mut peaks {
        p.translation[2] = height(src, dst, p, opt.height_bin_m);
    }
    peaks
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::normals;
    use crate::search::Tree3;

    /// An L of two walls and a box on a floor, 0.1 m apart.
    fn scene() -> Vec<[f32; 3]> {
        let mut p = Vec::new();
        for i in 0..200 {
            for j in 0..200 {
                p.push([i as f32 * 0.1, j as f32 * 0.1, 0.0]);
            }
        }
        for i in 0..200 {
            for k in 1..30 {
                p.push([i as f32 * 0.1, 0.0, k as f32 * 0.1]);
                if i < 120 {
                    p.push([0.0, i as f32 * 0.1, k as f32 * 0.1]);
                }
            }
        }
        for i in 0..20 {
            for k in 1..15 {
                p.push([12.0 + i as f32 * 0.1, 8.0, k as f32 * 0.1]);
                p.push([12.0, 8.0 + i as f32 * 0.1, k as f32 * 0.1]);
            }
        }
        p
    }

    fn prepared(points: &[[f32; 3]]) -> PointCloud {
        let mut c = PointCloud::from_points(points).voxel_down_sample(0.2);
        let tree = Tree3::new(&c.points());
        c.set_normals(normals::estimate(&c, &tree, 0.6, 2.0));
        c
    }

    #[test]
    fn the_best_hypothesis_is_the_true_yaw_and_translation() {
        let target = scene();
        let truth = Isometry3::from_parts(
            Translation3::new(30.0, -12.0, 4.0),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 1.1),
        );
        let inverse = truth.inverse().cast::<f32>();
        let source: Vec<[f32; 3]> = target
            .iter()
            .map(|p| {
                let q = inverse * nalgebra::Point3::from(*p);
                [q.x, q.y, q.z]
            })
            .collect();
        let opt = FootprintOptions::default();
        let s = Footprint::of(&prepared(&source), &opt).expect("normals");
        let t = Footprint::of(&prepared(&target), &opt).expect("normals");
        assert!(s.cells() > 50 && t.cells() > 50);
        let best = hypotheses(&s, &t, &opt)[0];
        let yaw_error = (best.yaw - 1.1).rem_euclid(std::f32::consts::TAU);
        assert!(
            yaw_error.min(std::f32::consts::TAU - yaw_error) < 0.05,
            "yaw {}",
            best.yaw
        );
        let found = best.isometry();
        for p in [[5.0, 5.0, 0.0], [15.0, 2.0, 1.0]] {
            let q = nalgebra::Point3::from(p).cast::<f64>();
            let d = (found * (truth.inverse() * q) - q).norm();
            assert!(d < 1.0, "{p:?} lands {d} m from its place");
        }
    }

    #[test]
    fn a_cloud_without_normals_or_walls_gives_nothing() {
        let opt = FootprintOptions::default();
        let bare = PointCloud::from_points(&[[0.0, 0.0, 0.0]; 20]);
        assert!(Footprint::of(&bare, &opt).is_none());
        let floor: Vec<[f32; 3]> = (0..400)
            .map(|i| [(i % 20) as f32 * 0.1, (i / 20) as f32 * 0.1, 0.0])
            .collect();
        let f = Footprint::of(&prepared(&floor), &opt).expect("normals");
        assert_eq!(f.cells(), 0);
        assert!(hypotheses(&f, &f, &opt).is_empty());
    }
}
