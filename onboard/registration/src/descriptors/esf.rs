//! ESF, the ensemble of shape functions (Wohlkinger and Vincze 2011; annex F ref. [23]) of a
//! segment: from random point triples, the histograms of their distances (D2), angles (A3) and
//! triangle areas (D3), each split by whether the triple's lines run on the surface ("in"),
//! off it ("out") or both ("mixed"), plus the histogram of the on-surface fraction of the
//! lines. 10 histograms × 64 bins = 640.

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::cloud::PointCloud;

/// Bins per histogram (Wohlkinger 2011).
pub const BINS: usize = 64;
/// Descriptor width.
pub const DIM: usize = 10 * BINS;
/// Cells per side of the occupancy grid the lines are traced in (Wohlkinger 2011: 64³).
const GRID: usize = 64;
/// Random triples per segment (Wohlkinger 2011 and PCL: 20 000).
pub const SAMPLES: usize = 20_000;

/// The occupancy grid of a segment over its bounding cube.
struct Occupancy {
    min: Vector3<f32>,
    cell: f32,
    full: Vec<bool>,
}

impl Occupancy {
    fn new(points: &[Vector3<f32>]) -> Self {
        let mut min = points[0];
        let mut max = points[0];
        for p in points {
            min = min.inf(p);
            max = max.sup(p);
        }
        let side = (max - min).max().max(1e-3);
        let cell = side / GRID as f32;
        let mut grid = Self {
            min,
            cell,
            full: vec![false; GRID * GRID * GRID],
        };
        let mut occupied = vec![false; GRID * GRID * GRID];
        for p in points {
            occupied[grid.index(p)] = true;
        }
        // Dilated by one cell, so that a line on a sampled surface reads "in" between samples.
        let g = GRID as i64;
        for (k, &o) in occupied.iter().enumerate() {
            if !o {
                continue;
            }
            let k = k as i64;
            let (x, y, z) = (k % g, (k / g) % g, k / (g * g));
            for dz in -1..=1 {
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let (u, v, w) = (x + dx, y + dy, z + dz);
                        if (0..g).contains(&u) && (0..g).contains(&v) && (0..g).contains(&w) {
                            grid.full[((w * g + v) * g + u) as usize] = true;
                        }
                    }
                }
            }
        }
        grid
    }

    fn index(&self, p: &Vector3<f32>) -> usize {
        let c = |v: f32, m: f32| (((v - m) / self.cell) as usize).min(GRID - 1);
        let (x, y, z) = (c(p.x, self.min.x), c(p.y, self.min.y), c(p.z, self.min.z));
        (z * GRID + y) * GRID + x
    }

    /// Fraction of the line a→b (ends excluded) that runs through occupied cells.
    fn on_surface(&self, a: &Vector3<f32>, b: &Vector3<f32>) -> f32 {
        let steps = (((b - a).norm() / self.cell).ceil() as usize).max(2);
        let mut hits = 0;
        for s in 1..steps {
            let p = a + (b - a) * (s as f32 / steps as f32);
            if self.near_full(&p) {
                hits += 1;
            }
        }
        hits as f32 / (steps - 1) as f32
    }

    fn near_full(&self, p: &Vector3<f32>) -> bool {
        self.full[self.index(p)]
    }
}

/// On-surface fraction → class: 0 in, 1 out, 2 mixed (ours: 0.9 and 0.1 bound noise).
fn class(ratio: f32) -> usize {
    if ratio >= 0.9 {
        0
    } else if ratio <= 0.1 {
        1
    } else {
        2
    }
}

fn bin(v: f32) -> usize {
    ((v * BINS as f32) as usize).min(BINS - 1)
}

/// ESF of the points `indices` of `cloud`, from `samples` triples drawn with `seed`.
pub fn describe_segment(
    cloud: &PointCloud,
    indices: &[usize],
    samples: usize,
    seed: u64,
) -> Option<Vec<f32>> {
    if indices.len() < 3 {
        return None;
    }
    let points: Vec<Vector3<f32>> = indices.iter().map(|&i| cloud.vector(i)).collect();
    let grid = Occupancy::new(&points);
    let diameter = (GRID as f32 * grid.cell) * 3f32.sqrt();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut hist = vec![0.0f32; DIM];
    let mut counted = 0usize;
    for _ in 0..samples {
        let [a, b, c] = [0; 3].map(|_| points[rng.random_range(0..points.len())]);
        let (ab, bc, ca) = (b - a, c - b, a - c);
        if ab.norm() <= f32::EPSILON || bc.norm() <= f32::EPSILON || ca.norm() <= f32::EPSILON {
            continue;
        }
        counted += 1;
        let r_ab = grid.on_surface(&a, &b);
        let r_bc = grid.on_surface(&b, &c);
        let r_ca = grid.on_surface(&c, &a);
        // D2: the distance a–b.
        hist[class(r_ab) * BINS + bin(ab.norm() / diameter)] += 1.0;
        // A3: the angle at c, classed by the line facing it.
        let angle = (-ca).angle(&bc);
        hist[(3 + class(r_ab)) * BINS + bin(angle / std::f32::consts::PI)] += 1.0;
        // D3: the square root of the area, classed by the three lines together.
        let area = 0.5 * ab.cross(&(-ca)).norm();
        let classes = [class(r_ab), class(r_bc), class(r_ca)];
        let all = if classes.iter().all(|&k| k == 0) {
            0
        } else if classes.iter().all(|&k| k == 1) {
            1
        } else {
            2
        };
        // The largest area in the bounding sphere is that of the equilateral triangle in it.
        let max_area = 3f32.sqrt() / 4.0 * diameter * diameter;
        hist[(6 + all) * BINS + bin((area / max_area).sqrt())] += 1.0;
        // The D2 ratio: the on-surface fraction of a–b.
        hist[9 * BINS + bin(r_ab)] += 1.0;
    }
    (counted > 0).then(|| {
        hist.iter_mut().for_each(|v| *v /= counted as f32);
        hist
    })
}
