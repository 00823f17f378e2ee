//! A seeded disaster site for UAV–UGV map registration (annex F): the ground, rubble piles, a
//! tunnel, buildings, vehicles and poles outdoors (Montelibretti-like, 80 m × 80 m), or a machine
//! hall (Dortmund-like, 100 m × 20 m) indoors; and the two robots' maps of it:
//!
//! - [`uav`]: the UAV's dense reconstruction (MVE from images in the reference): what is visible
//!   from above and obliquely, with surface noise, outliers, holes, a scale error and its own
//!   frame;
//! - [`ugv`]: the UGV's LiDAR scans every 0.8 m along a path (a 16-beam scanner), the growing
//!   sub-map in the UGV's odometry frame, and the set-ups of annex F §V-B (basic, intermediate,
//!   complex).
//!
//! The truth (the transform from the UGV's map into the UAV's) is for scoring only.

pub mod shapes;
pub mod uav;
pub mod ugv;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub use shapes::{Ground, Hit, Kind, Part, Solid};

/// Outdoors or indoors.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SiteKind {
    /// A car accident around a tunnel among rubble and buildings (the Montelibretti data).
    Outdoor,
    /// A power plant's machine hall (the Dortmund data).
    Indoor,
}

/// Grid cell of the ray index, m.
const CELL_M: f64 = 4.0;

/// A generated site.
#[derive(Debug, Clone)]
pub struct Site {
    /// Which.
    pub kind: SiteKind,
    /// x, y bounds: min x, min y, max x, max y, m.
    pub bounds: [f64; 4],
    /// The ground.
    pub ground: Ground,
    /// Every solid.
    pub parts: Vec<Part>,
    /// The UGV's path, m (a polyline on the ground).
    pub path: Vec<[f64; 2]>,
    /// The hall's roof height (indoors), m: the UAV flies below it.
    pub roof_m: Option<f64>,
    grid: Vec<Vec<u32>>,
    grid_dims: [usize; 2],
    top_m: f64,
    ground_span: [f64; 2],
}

/// Scratch space of [`Site::raycast`], so a scan's thousands of rays reuse it.
#[derive(Debug, Default, Clone)]
pub struct RayScratch {
    stamp: Vec<u32>,
    current: u32,
    candidates: Vec<u32>,
}

fn dist_to_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let l2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = if l2 > 0.0 {
        (((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1]) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - a[0] - t * ab[0]).hypot(p[1] - a[1] - t * ab[1])
}

/// Distance from `p` to the polyline.
pub fn dist_to_path(path: &[[f64; 2]], p: [f64; 2]) -> f64 {
    path.windows(2)
        .map(|w| dist_to_segment(p, w[0], w[1]))
        .fold(f64::INFINITY, f64::min)
}

fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

impl Site {
    /// The site of `kind` drawn from `seed`.
    pub fn generate(kind: SiteKind, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5349_5445);
        let (bounds, ground, path, parts, roof) = match kind {
            SiteKind::Outdoor => outdoor(&mut rng),
            SiteKind::Indoor => indoor(&mut rng),
        };
        Self::index(kind, bounds, ground, parts, path, roof)
    }

    fn index(
        kind: SiteKind,
        bounds: [f64; 4],
        ground: Ground,
        parts: Vec<Part>,
        path: Vec<[f64; 2]>,
        roof_m: Option<f64>,
    ) -> Self {
        let nx = ((bounds[2] - bounds[0]) / CELL_M).ceil() as usize + 1;
        let ny = ((bounds[3] - bounds[1]) / CELL_M).ceil() as usize + 1;
        let mut grid = vec![Vec::new(); nx * ny];
        let mut top_m = f64::NEG_INFINITY;
        for (i, p) in parts.iter().enumerate() {
            let (c, r) = p.solid.footprint();
            top_m = top_m.max(p.solid.top());
            let cx0 = (((c[0] - r - bounds[0]) / CELL_M).floor().max(0.0) as usize).min(nx - 1);
            let cx1 = (((c[0] + r - bounds[0]) / CELL_M).floor().max(0.0) as usize).min(nx - 1);
            let cy0 = (((c[1] - r - bounds[1]) / CELL_M).floor().max(0.0) as usize).min(ny - 1);
            let cy1 = (((c[1] + r - bounds[1]) / CELL_M).floor().max(0.0) as usize).min(ny - 1);
            for cx in cx0..=cx1 {
                for cy in cy0..=cy1 {
                    grid[cy * nx + cx].push(i as u32);
                }
            }
        }
        let amp: f64 = ground.waves.iter().map(|w| w[0].abs()).sum();
        Self {
            kind,
            bounds,
            ground,
            parts,
            path,
            roof_m,
            grid,
            grid_dims: [nx, ny],
            top_m: top_m.max(amp),
            ground_span: [-amp, amp],
        }
    }

    /// The nearest hit of the ray from `o` along the unit vector `d` within `t_max`: solids and
    /// ground.
    pub fn raycast(
        &self,
        o: [f64; 3],
        d: [f64; 3],
        t_max: f64,
        scratch: &mut RayScratch,
    ) -> Option<Hit> {
        // Only the slab between the lowest ground and the highest top can hold a hit.
        let (z_lo, z_hi) = (self.ground_span[0] - 0.01, self.top_m + 0.01);
        let (mut t0, mut t1) = (0.0, t_max);
        if d[2].abs() < 1e-12 {
            if o[2] < z_lo || o[2] > z_hi {
                return None;
            }
        } else {
            let (a, b) = ((z_lo - o[2]) / d[2], (z_hi - o[2]) / d[2]);
            t0 = f64::max(t0, a.min(b));
            t1 = f64::min(t1, a.max(b));
            if t0 > t1 {
                return None;
            }
        }
        if scratch.stamp.len() != self.parts.len() {
            scratch.stamp = vec![0; self.parts.len()];
            scratch.current = 0;
        }
        scratch.current = scratch.current.wrapping_add(1);
        if scratch.current == 0 {
            scratch.stamp.fill(0);
            scratch.current = 1;
        }
        scratch.candidates.clear();
        let [nx, ny] = self.grid_dims;
        let horiz = d[0].hypot(d[1]) * (t1 - t0);
        let steps = (horiz / (0.5 * CELL_M)).ceil() as usize + 1;
        for k in 0..=steps {
            let t = t0 + (t1 - t0) * k as f64 / steps as f64;
            let x = o[0] + t * d[0];
            let y = o[1] + t * d[1];
            let cx = ((x - self.bounds[0]) / CELL_M).floor();
            let cy = ((y - self.bounds[1]) / CELL_M).floor();
            // The cell and its neighbours: a ray may clip a corner between two samples.
            for dx in -1..=1i64 {
                for dy in -1..=1i64 {
                    let (gx, gy) = (cx as i64 + dx, cy as i64 + dy);
                    if gx < 0 || gy < 0 || gx >= nx as i64 || gy >= ny as i64 {
                        continue;
                    }
                    for &i in &self.grid[gy as usize * nx + gx as usize] {
                        if scratch.stamp[i as usize] != scratch.current {
                            scratch.stamp[i as usize] = scratch.current;
                            scratch.candidates.push(i);
                        }
                    }
                }
            }
        }
        let mut best = self.ground.intersect(o, d, t0, t1);
        for &i in &scratch.candidates {
            let limit = best.map_or(t1, |b| b.t);
            if let Some(h) = self.parts[i as usize].solid.intersect(o, d, 0.0, limit) {
                best = Some(h);
            }
        }
        best
    }

    /// Ground height under the path's point `p`, m.
    pub fn ground_at(&self, p: [f64; 2]) -> f64 {
        self.ground.height(p[0], p[1])
    }
}

/// A smooth path of about `length` metres from `start`, turning gently, inside `bounds` less
/// `margin`: (polyline, the index of its middle segment).
fn random_path(
    rng: &mut ChaCha8Rng,
    bounds: [f64; 4],
    margin: f64,
    length: f64,
    step: f64,
) -> Vec<[f64; 2]> {
    let inside = |p: [f64; 2]| {
        p[0] > bounds[0] + margin
            && p[0] < bounds[2] - margin
            && p[1] > bounds[1] + margin
            && p[1] < bounds[3] - margin
    };
    let mut p = [
        uniform(rng, bounds[0] + margin, bounds[0] + margin + 10.0),
        uniform(rng, bounds[1] + margin, bounds[3] - margin),
    ];
    let mut heading = uniform(rng, -0.6, 0.6);
    let mut path = vec![p];
    let mut travelled = 0.0;
    while travelled < length {
        let mut turn = uniform(rng, -0.35, 0.35);
        let mut next = [
            p[0] + step * (heading + turn).cos(),
            p[1] + step * (heading + turn).sin(),
        ];
        let mut tries = 0;
        while !inside(next) && tries < 24 {
            // Turn towards the inside until the next point is in.
            turn += 0.3;
            next = [
                p[0] + step * (heading + turn).cos(),
                p[1] + step * (heading + turn).sin(),
            ];
            tries += 1;
        }
        heading += turn;
        p = next;
        path.push(p);
        travelled += step;
    }
    path
}

type Drawn = ([f64; 4], Ground, Vec<[f64; 2]>, Vec<Part>, Option<f64>);

fn boxed(centre: [f64; 3], half: [f64; 3], yaw_rad: f64, kind: Kind) -> Part {
    Part {
        solid: Solid::Box {
            centre,
            half,
            yaw_rad,
        },
        kind,
    }
}

fn outdoor(rng: &mut ChaCha8Rng) -> Drawn {
    let bounds = [-40.0, -40.0, 40.0, 40.0];
    let mut ground = Ground {
        flats: Vec::new(),
        waves: (0..3)
            .map(|_| {
                let a = uniform(rng, 0.1, 0.35);
                let l = uniform(rng, 25.0, 70.0);
                let dir = uniform(rng, 0.0, std::f64::consts::TAU);
                let k = std::f64::consts::TAU / l;
                [
                    a,
                    k * dir.cos(),
                    k * dir.sin(),
                    uniform(rng, 0.0, std::f64::consts::TAU),
                ]
            })
            .collect(),
    };
    let path = random_path(rng, bounds, 6.0, 110.0, 5.0);
    let mut parts = Vec::new();
    // The tunnel on the path's middle stretch, along it: walls and a roof, 6 m wide inside.
    let mid = path.len() / 2;
    let (a, b) = (path[mid - 1], path[mid + 1]);
    let c = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
    let yaw = (b[1] - a[1]).atan2(b[0] - a[0]);
    let half_len = 9.0;
    let g = ground.height(c[0], c[1]);
    ground.flats.push((c, half_len + 1.0, g));
    let (s, co) = yaw.sin_cos();
    for side in [-1.0, 1.0] {
        let off = side * 3.3;
        parts.push(boxed(
            [c[0] - s * off, c[1] + co * off, g + 2.0],
            [half_len, 0.3, 2.5],
            yaw,
            Kind::Tunnel,
        ));
    }
    parts.push(boxed(
        [c[0], c[1], g + 4.8],
        [half_len, 3.6, 0.3],
        yaw,
        Kind::Tunnel,
    ));
    let clear = |p: [f64; 2], r: f64, parts: &[Part]| {
        dist_to_path(&path, p) > r + 2.5
            && parts.iter().all(|q| {
                let (qc, qr) = q.solid.footprint();
                (qc[0] - p[0]).hypot(qc[1] - p[1]) > qr + r + 0.5
            })
    };
    let place = |rng: &mut ChaCha8Rng, r: f64, parts: &[Part]| -> Option<[f64; 2]> {
        for _ in 0..200 {
            let p = [
                uniform(rng, bounds[0] + r, bounds[2] - r),
                uniform(rng, bounds[1] + r, bounds[3] - r),
            ];
            if clear(p, r, parts) {
                return Some(p);
            }
        }
        None
    };
    // Buildings.
    for _ in 0..rng.random_range(3..=5) {
        let half = [
            uniform(rng, 4.0, 8.0),
            uniform(rng, 4.0, 7.0),
            uniform(rng, 2.0, 5.0),
        ];
        let r = half[0].hypot(half[1]);
        if let Some(p) = place(rng, r, &parts) {
            let yaw = uniform(rng, 0.0, std::f64::consts::PI);
            let g = ground.height(p[0], p[1]);
            parts.push(boxed(
                [p[0], p[1], g + half[2] - 0.3],
                half,
                yaw,
                Kind::Building,
            ));
        }
    }
    // Vehicles: cars and a truck, some near the tunnel's mouths (the accident).
    for i in 0..rng.random_range(6..=10) {
        let truck = i == 0;
        let half: [f64; 3] = if truck {
            [5.0, 1.25, 1.7]
        } else {
            [2.25, 0.9, 0.75]
        };
        if let Some(p) = place(rng, half[0].hypot(half[1]), &parts) {
            let g = ground.height(p[0], p[1]);
            let yaw = uniform(rng, 0.0, std::f64::consts::TAU);
            parts.push(boxed([p[0], p[1], g + half[2]], half, yaw, Kind::Vehicle));
        }
    }
    // Rubble piles: blocks and slabs heaped around a centre.
    for _ in 0..rng.random_range(8..=12) {
        let r = uniform(rng, 2.0, 4.0);
        if let Some(p) = place(rng, r, &parts) {
            let n = rng.random_range(10..=22);
            for _ in 0..n {
                let a = uniform(rng, 0.0, std::f64::consts::TAU);
                let d = r * rng.random::<f64>().sqrt() * 0.8;
                let q = [p[0] + d * a.cos(), p[1] + d * a.sin()];
                let half = [
                    uniform(rng, 0.2, 0.9),
                    uniform(rng, 0.2, 0.7),
                    uniform(rng, 0.1, 0.5),
                ];
                // Higher towards the centre.
                let lift = (1.0 - d / r) * uniform(rng, 0.0, 1.5);
                let g = ground.height(q[0], q[1]);
                parts.push(boxed(
                    [q[0], q[1], g + half[2] + lift],
                    half,
                    uniform(rng, 0.0, std::f64::consts::PI),
                    Kind::Rubble,
                ));
            }
        }
    }
    // Trees and poles.
    for _ in 0..rng.random_range(10..=20) {
        let radius = uniform(rng, 0.12, 0.4);
        if let Some(p) = place(rng, radius, &parts) {
            let g = ground.height(p[0], p[1]);
            parts.push(Part {
                solid: Solid::Cylinder {
                    base: [p[0], p[1], g - 0.2],
                    radius,
                    height: uniform(rng, 3.0, 8.0),
                },
                kind: Kind::Pole,
            });
        }
    }
    (bounds, ground, path, parts, None)
}

fn indoor(rng: &mut ChaCha8Rng) -> Drawn {
    let (lx, ly, roof) = (50.0, 10.0, 12.0);
    let bounds = [-lx - 1.0, -ly - 1.0, lx + 1.0, ly + 1.0];
    let mut parts = Vec::new();
    // Walls and roof.
    for s in [-1.0, 1.0] {
        parts.push(boxed(
            [0.0, s * (ly + 0.25), roof / 2.0],
            [lx + 0.5, 0.25, roof / 2.0],
            0.0,
            Kind::Hall,
        ));
        parts.push(boxed(
            [s * (lx + 0.25), 0.0, roof / 2.0],
            [0.25, ly, roof / 2.0],
            0.0,
            Kind::Hall,
        ));
    }
    parts.push(boxed(
        [0.0, 0.0, roof + 0.25],
        [lx + 0.5, ly + 0.5, 0.25],
        0.0,
        Kind::Hall,
    ));
    // Pillars along both walls every 10 m.
    let mut x = -lx + 5.0;
    while x < lx {
        for s in [-1.0, 1.0] {
            parts.push(boxed(
                [x, s * (ly - 0.6), roof / 2.0],
                [0.3, 0.3, roof / 2.0],
                0.0,
                Kind::Hall,
            ));
        }
        x += 10.0;
    }
    // The UGV's path: along the hall on one side, across, and back on the other.
    let side = if rng.random::<bool>() { 1.0 } else { -1.0 };
    let y0 = side * uniform(rng, 5.0, 7.0);
    let x0 = -lx + uniform(rng, 4.0, 8.0);
    let x1 = x0 + uniform(rng, 30.0, 40.0);
    let mut path = Vec::new();
    let mut x = x0;
    while x < x1 {
        path.push([x, y0 + 0.5 * (x * 0.2).sin()]);
        x += 2.0;
    }
    let y1 = -y0;
    let mut y = y0;
    while (y - y1).abs() > 1.0 {
        y += (y1 - y).signum() * 2.0;
        path.push([x1, y]);
    }
    let mut x = x1;
    while x > x0 + 10.0 {
        x -= 2.0;
        path.push([x, y1]);
    }
    // Machines: turbines and housings (boxes), tanks (cylinders), pipe runs on supports.
    let clear = |p: [f64; 2], r: f64, parts: &[Part]| {
        dist_to_path(&path, p) > r + 1.8
            && p[1].abs() + r < ly - 1.0
            && p[0].abs() + r < lx - 1.0
            && parts.iter().filter(|q| q.kind != Kind::Hall).all(|q| {
                let (qc, qr) = q.solid.footprint();
                (qc[0] - p[0]).hypot(qc[1] - p[1]) > qr + r + 0.5
            })
    };
    let place = |rng: &mut ChaCha8Rng, r: f64, parts: &[Part]| -> Option<[f64; 2]> {
        for _ in 0..300 {
            let p = [uniform(rng, -lx + r, lx - r), uniform(rng, -ly + r, ly - r)];
            if clear(p, r, parts) {
                return Some(p);
            }
        }
        None
    };
    for _ in 0..rng.random_range(8..=12) {
        let half = [
            uniform(rng, 1.5, 4.0),
            uniform(rng, 1.0, 2.5),
            uniform(rng, 1.0, 3.0),
        ];
        if let Some(p) = place(rng, half[0].hypot(half[1]), &parts) {
            let yaw = if rng.random::<bool>() {
                0.0
            } else {
                std::f64::consts::FRAC_PI_2
            };
            parts.push(boxed([p[0], p[1], half[2]], half, yaw, Kind::Machine));
            // A housing on top, offset.
            if rng.random::<bool>() {
                let h2 = [half[0] * 0.5, half[1] * 0.6, uniform(rng, 0.5, 1.2)];
                parts.push(boxed(
                    [p[0] + 0.3 * half[0], p[1], 2.0 * half[2] + h2[2]],
                    h2,
                    yaw,
                    Kind::Machine,
                ));
            }
        }
    }
    for _ in 0..rng.random_range(4..=7) {
        let radius = uniform(rng, 0.8, 2.2);
        if let Some(p) = place(rng, radius, &parts) {
            parts.push(Part {
                solid: Solid::Cylinder {
                    base: [p[0], p[1], 0.0],
                    radius,
                    height: uniform(rng, 3.0, 7.0),
                },
                kind: Kind::Machine,
            });
        }
    }
    // Pipe runs along the hall at 4-6 m on posts.
    for _ in 0..rng.random_range(2..=3) {
        let y = uniform(rng, -ly + 2.0, ly - 2.0);
        let x = uniform(rng, -lx + 10.0, lx - 25.0);
        let len = uniform(rng, 10.0, 20.0);
        let z = uniform(rng, 4.0, 6.0);
        parts.push(boxed(
            [x + len / 2.0, y, z],
            [len / 2.0, 0.25, 0.25],
            0.0,
            Kind::Machine,
        ));
        let mut px = x;
        while px <= x + len {
            if dist_to_path(&path, [px, y]) > 1.5 {
                parts.push(boxed(
                    [px, y, z / 2.0],
                    [0.1, 0.1, z / 2.0],
                    0.0,
                    Kind::Machine,
                ));
            }
            px += 5.0;
        }
    }
    (bounds, Ground::flat(), path, parts, Some(roof))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sites_are_seeded_and_differ_between_seeds() {
        for kind in [SiteKind::Outdoor, SiteKind::Indoor] {
            let a = Site::generate(kind, 1);
            let b = Site::generate(kind, 1);
            let c = Site::generate(kind, 2);
            assert_eq!(a.parts, b.parts);
            assert_ne!(a.parts, c.parts);
            assert!(a.parts.len() > 40, "{kind:?}: {} parts", a.parts.len());
        }
    }

    #[test]
    fn the_path_is_clear_except_through_the_tunnel() {
        for seed in 0..5 {
            let s = Site::generate(SiteKind::Outdoor, seed);
            let mut scratch = RayScratch::default();
            let mut blocked = 0;
            for p in &s.path {
                // Straight down from 1.2 m above the ground: the ground, not a solid.
                let g = s.ground_at(*p);
                let h = s.raycast([p[0], p[1], g + 1.2], [0.0, 0.0, -1.0], 5.0, &mut scratch);
                let t = h.map(|h| h.t).unwrap_or(f64::NAN);
                if (t - 1.2).abs() > 0.02 {
                    blocked += 1;
                }
            }
            assert_eq!(blocked, 0, "seed {seed}");
            let tunnel = s.parts.iter().filter(|p| p.kind == Kind::Tunnel).count();
            assert_eq!(tunnel, 3);
        }
    }

    #[test]
    fn raycast_finds_the_nearest_of_solids_and_ground() {
        let s = Site::generate(SiteKind::Indoor, 3);
        let mut scratch = RayScratch::default();
        // Up from the floor in the open: the roof's underside at 12 m.
        let p = s.path[0];
        let h = s
            .raycast([p[0], p[1], 0.5], [0.0, 0.0, 1.0], 50.0, &mut scratch)
            .expect("roof");
        assert!((h.t - 11.5).abs() < 1e-6, "{}", h.t);
        // Towards a long wall: at most the wall's distance.
        let h = s
            .raycast([p[0], p[1], 1.0], [0.0, 1.0, 0.0], 50.0, &mut scratch)
            .expect("wall");
        assert!(h.t <= 10.0 - p[1] + 1e-6, "{}", h.t);
        // Brute force agrees with the grid on many random rays.
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for _ in 0..500 {
            let o = [
                uniform(&mut rng, -45.0, 45.0),
                uniform(&mut rng, -9.0, 9.0),
                uniform(&mut rng, 0.2, 11.0),
            ];
            let a = uniform(&mut rng, 0.0, std::f64::consts::TAU);
            let e = uniform(&mut rng, -1.2, 1.2);
            let d = [e.cos() * a.cos(), e.cos() * a.sin(), e.sin()];
            let fast = s.raycast(o, d, 40.0, &mut scratch).map(|h| h.t);
            let mut slow = s.ground.intersect(o, d, 0.0, 40.0).map(|h| h.t);
            for q in &s.parts {
                if let Some(h) = q.solid.intersect(o, d, 0.0, slow.unwrap_or(40.0)) {
                    slow = Some(h.t);
                }
            }
            match (fast, slow) {
                (Some(f), Some(s)) => assert!((f - s).abs() < 1e-9, "{f} vs {s}"),
                (f, s) => assert_eq!(f.is_some(), s.is_some(), "{o:?} {d:?}"),
            }
        }
    }
}
