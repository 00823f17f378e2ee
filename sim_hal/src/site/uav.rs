//! The UAV's map of a site: a dense reconstruction from its images (MVE in the reference). It
//! holds what a camera sees from above and obliquely (roofs, the ground, the tops and the sides
//! of rubble and vehicles; not the tunnel's inside, nor under the hall's roof), with surface
//! noise along the normal, outliers, holes where the texture was poor, a scale error (the
//! reference scaled its maps by GPS, or indoors by the windows) and a frame of its own.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{RayScratch, Site};
use crate::noise::Gaussian;

/// How the UAV map is made.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UavConfig {
    /// Spacing of the rays on the ground, m (the map's density before noise).
    pub spacing_m: f64,
    /// The oblique views' tilt from the vertical, rad (four views, one per heading).
    pub oblique_rad: f64,
    /// Surface noise along the normal, m (1 σ).
    pub noise_m: f64,
    /// Fraction of points that are outliers (within ±0.5 m of the surface).
    pub outlier_fraction: f64,
    /// Holes: discs of poor texture with no points, per 100 m².
    pub holes_per_100m2: f64,
    /// The largest scale error, as a fraction (drawn uniformly in ±).
    pub scale_error_max: f64,
    /// The largest tilt of the map's frame, rad.
    pub tilt_max_rad: f64,
}

impl Default for UavConfig {
    fn default() -> Self {
        Self {
            spacing_m: 0.3,
            oblique_rad: 0.5,
            noise_m: 0.05,
            outlier_fraction: 0.02,
            holes_per_100m2: 0.3,
            scale_error_max: 0.02,
            tilt_max_rad: 0.01,
        }
    }
}

/// Where the UAV map's frame is: p_uav = scale · (R · p_world + t).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UavFrame {
    /// R, row-major.
    pub rotation: [[f64; 3]; 3],
    /// t, m.
    pub translation: [f64; 3],
    /// The scale error (1 + ε).
    pub scale: f64,
}

impl UavFrame {
    /// A world point in the UAV map.
    pub fn from_world(&self, p: [f64; 3]) -> [f64; 3] {
        let r = &self.rotation;
        core::array::from_fn(|i| {
            self.scale * (r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2] + self.translation[i])
        })
    }
}

/// The UAV's map.
#[derive(Debug, Clone)]
pub struct UavMap {
    /// Points in the UAV frame, m.
    pub points: Vec<[f32; 3]>,
    /// The frame (the truth).
    pub frame: UavFrame,
}

fn rot_zyx(yaw: f64, pitch: f64, roll: f64) -> [[f64; 3]; 3] {
    let (sy, cy) = yaw.sin_cos();
    let (sp, cp) = pitch.sin_cos();
    let (sr, cr) = roll.sin_cos();
    [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
}

/// The UAV map of `site` drawn from `seed`.
pub fn reconstruct(site: &Site, c: &UavConfig, seed: u64) -> UavMap {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5541_5600);
    let mut noise = Gaussian::new(seed ^ 0x4e4f_4953);
    let [x0, y0, x1, y1] = site.bounds;
    let area = (x1 - x0) * (y1 - y0);
    let holes: Vec<([f64; 2], f64)> = (0..(area / 100.0 * c.holes_per_100m2).round() as usize)
        .map(|_| {
            (
                [rng.random_range(x0..x1), rng.random_range(y0..y1)],
                rng.random_range(0.5..2.0),
            )
        })
        .collect();
    // Rays start just below the roof indoors (the UAV flies inside the hall), high above
    // outdoors.
    let start_z = site.roof_m.map_or(30.0, |r| r - 0.5);
    let views: Vec<[f64; 3]> = std::iter::once([0.0, 0.0, -1.0])
        .chain((0..4).map(|k| {
            let a = std::f64::consts::FRAC_PI_2 * k as f64 + 0.3;
            let (s, co) = c.oblique_rad.sin_cos();
            [s * a.cos(), s * a.sin(), -co]
        }))
        .collect();
    let mut scratch = RayScratch::default();
    let mut world = Vec::new();
    let n = ((x1 - x0) / c.spacing_m) as usize;
    let m = ((y1 - y0) / c.spacing_m) as usize;
    for (vi, d) in views.iter().enumerate() {
        // Each view's rays land on a jittered grid (the images' pixels do not line up).
        let jitter = [rng.random::<f64>(), rng.random::<f64>()];
        // Oblique views start back along the ray so they land on the same grid.
        let back = if d[2] < 0.0 { -(start_z) / d[2] } else { 0.0 };
        for i in 0..n {
            for j in 0..m {
                let gx = x0 + (i as f64 + jitter[0]) * c.spacing_m;
                let gy = y0 + (j as f64 + jitter[1]) * c.spacing_m;
                let o = [gx - back * d[0], gy - back * d[1], start_z];
                let Some(h) = site.raycast(o, *d, back * 1.5 + 5.0, &mut scratch) else {
                    continue;
                };
                let p = [o[0] + h.t * d[0], o[1] + h.t * d[1], o[2] + h.t * d[2]];
                if p[0] < x0 || p[0] > x1 || p[1] < y0 || p[1] > y1 {
                    continue;
                }
                // A grazing view of a surface is not reconstructed.
                let cos = -(h.normal[0] * d[0] + h.normal[1] * d[1] + h.normal[2] * d[2]);
                if cos < 0.25 || (vi > 0 && rng.random::<f64>() > 0.5) {
                    continue;
                }
                if holes
                    .iter()
                    .any(|(c, r)| (p[0] - c[0]).hypot(p[1] - c[1]) < *r)
                {
                    continue;
                }
                let e = if rng.random::<f64>() < c.outlier_fraction {
                    rng.random_range(-0.5..0.5)
                } else {
                    c.noise_m * noise.sample()
                };
                world.push([
                    p[0] + e * h.normal[0],
                    p[1] + e * h.normal[1],
                    p[2] + e * h.normal[2],
                ]);
            }
        }
    }
    let frame = UavFrame {
        rotation: rot_zyx(
            rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
            rng.random_range(-c.tilt_max_rad..=c.tilt_max_rad),
            rng.random_range(-c.tilt_max_rad..=c.tilt_max_rad),
        ),
        translation: [
            rng.random_range(-50.0..50.0),
            rng.random_range(-50.0..50.0),
            rng.random_range(-5.0..5.0),
        ],
        scale: 1.0 + rng.random_range(-c.scale_error_max..=c.scale_error_max),
    };
    let points = world
        .iter()
        .map(|p| {
            let q = frame.from_world(*p);
            [q[0] as f32, q[1] as f32, q[2] as f32]
        })
        .collect();
    UavMap { points, frame }
}

#[cfg(test)]
mod tests {
    use super::super::SiteKind;
    use super::*;

    #[test]
    fn the_map_sees_the_tunnel_roof_but_not_its_inside() {
        let site = Site::generate(SiteKind::Outdoor, 4);
        let c = UavConfig {
            spacing_m: 0.5,
            outlier_fraction: 0.0,
            holes_per_100m2: 0.0,
            ..UavConfig::default()
        };
        let map = reconstruct(&site, &c, 4);
        assert!(map.points.len() > 20_000, "{}", map.points.len());
        // Back into the world to look at the tunnel.
        let f = map.frame;
        let r = f.rotation;
        let to_world = |q: [f32; 3]| -> [f64; 3] {
            let u: [f64; 3] =
                core::array::from_fn(|i| f64::from(q[i]) / f.scale - f.translation[i]);
            core::array::from_fn(|i| r[0][i] * u[0] + r[1][i] * u[1] + r[2][i] * u[2])
        };
        // The roof: the tunnel's highest part.
        let roof = site
            .parts
            .iter()
            .filter(|p| p.kind == super::super::Kind::Tunnel)
            .max_by(|a, b| a.solid.top().total_cmp(&b.solid.top()))
            .expect("roof");
        let super::super::Solid::Box {
            centre,
            half,
            yaw_rad,
        } = roof.solid
        else {
            panic!("a box");
        };
        let (s, co) = yaw_rad.sin_cos();
        let (mut on_roof, mut inside) = (0, 0);
        for q in &map.points {
            let p = to_world(*q);
            let d = [p[0] - centre[0], p[1] - centre[1]];
            let (lx, ly) = (co * d[0] + s * d[1], -s * d[0] + co * d[1]);
            // Oblique views see 2.5 m into the mouths (tan 0.5 rad × 4.5 m): look deeper in.
            if lx.abs() < half[0] - 3.0 && ly.abs() < 2.5 {
                if p[2] > centre[2] {
                    on_roof += 1;
                } else if p[2] < centre[2] - 0.4 {
                    inside += 1;
                }
            }
        }
        assert!(on_roof > 100, "{on_roof} points on the roof");
        assert_eq!(inside, 0, "points inside the tunnel");
    }

    #[test]
    fn the_frame_is_seeded_with_a_bounded_scale_error() {
        let site = Site::generate(SiteKind::Indoor, 1);
        let c = UavConfig {
            spacing_m: 1.0,
            ..UavConfig::default()
        };
        let a = reconstruct(&site, &c, 7);
        let b = reconstruct(&site, &c, 7);
        let d = reconstruct(&site, &c, 8);
        assert_eq!(a.points, b.points);
        assert_ne!(a.frame, d.frame);
        for m in [&a, &d] {
            assert!((m.frame.scale - 1.0).abs() <= c.scale_error_max);
        }
    }
}
