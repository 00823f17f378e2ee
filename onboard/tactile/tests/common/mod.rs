//! Synthetic scenes of annex D §V: a 0.7 × 0.6 m table at z = 0 seen by a depth camera, sampled
//! on a jittered 6 mm grid with 1 mm noise, with gaps (no points: an occlusion or a reflective
//! patch) and boxes; and simulated fingertip descents.

#![allow(dead_code)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tactile::TactileSample;

/// An axis-aligned square in xy: centre and side, m.
#[derive(Clone, Copy)]
pub struct Square {
    pub centre: [f64; 2],
    pub side: f64,
}

impl Square {
    pub fn contains(&self, x: f64, y: f64) -> bool {
        (x - self.centre[0]).abs() <= self.side / 2.0
            && (y - self.centre[1]).abs() <= self.side / 2.0
    }
}

/// A standard normal by Box-Muller.
pub fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let (u, v): (f64, f64) = (rng.random_range(f64::EPSILON..1.0), rng.random());
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

/// The table `size` (x, y) at z = 0 on a `spacing` grid jittered by ±spacing/4, with 1 mm of
/// noise; no points in `gaps`; box tops of `height` over `boxes`.
pub fn table(
    size: [f64; 2],
    spacing: f64,
    gaps: &[Square],
    boxes: &[(Square, f64)],
    seed: u64,
) -> Vec<[f64; 3]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (nx, ny) = ((size[0] / spacing) as usize, (size[1] / spacing) as usize);
    let mut points = Vec::with_capacity(nx * ny);
    for i in 0..=nx {
        for j in 0..=ny {
            let x =
                (i as f64 * spacing + rng.random_range(-0.25..0.25) * spacing).clamp(0.0, size[0]);
            let y =
                (j as f64 * spacing + rng.random_range(-0.25..0.25) * spacing).clamp(0.0, size[1]);
            if gaps.iter().any(|g| g.contains(x, y)) {
                continue;
            }
            let top = boxes
                .iter()
                .find(|b| b.0.contains(x, y))
                .map_or(0.0, |b| b.1);
            points.push([x, y, top + 0.001 * normal(&mut rng)]);
        }
    }
    points
}

/// The annex's scene: a 0.7 × 0.6 m table at 6 mm.
pub const TABLE: [f64; 2] = [0.7, 0.6];
pub const SPACING: f64 = 0.006;

/// A vertical descent at `xy` from `from_z` to `to_z` in 1 mm steps; if `contact`, then five
/// samples pressing 2 N down at `to_z`.
pub fn descent(xy: [f64; 2], from_z: f64, to_z: f64, contact: bool) -> Vec<TactileSample> {
    let steps = ((from_z - to_z) / 0.001).round() as usize;
    let mut s: Vec<TactileSample> = (0..=steps)
        .map(|k| TactileSample {
            tip: [xy[0], xy[1], from_z - k as f64 * 0.001],
            force: [0.0; 3],
        })
        .collect();
    if contact {
        for _ in 0..5 {
            s.push(TactileSample {
                tip: [xy[0], xy[1], to_z],
                force: [0.0, 0.0, -2.0],
            });
        }
    }
    s
}

/// A three-finger touch: descents at `xy` and 2 cm either side of it in x.
pub fn three_fingers(
    xy: [f64; 2],
    from_z: f64,
    to_z: f64,
    contact: bool,
) -> Vec<Vec<TactileSample>> {
    [-0.02, 0.0, 0.02]
        .iter()
        .map(|dx| descent([xy[0] + dx, xy[1]], from_z, to_z, contact))
        .collect()
}
