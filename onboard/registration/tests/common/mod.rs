//! A synthetic structured scene (a ground plane with boxes, cylinders and a ramp), sampled to
//! points, and the errors of annex F eqs. 2-3.
#![allow(dead_code)]

use nalgebra::{Isometry3, Matrix4, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use registration::{PointCloud, RegistrationOptions};

/// One solid of the scene.
#[derive(Debug, Clone, Copy)]
pub enum Solid {
    /// Centre of the footprint, half sizes, yaw.
    Box {
        c: [f32; 2],
        half: [f32; 3],
        yaw: f32,
    },
    /// Centre, radius, height.
    Cylinder { c: [f32; 2], r: f32, h: f32 },
}

/// The scene: a `side` × `side` ground and solids drawn from `seed`.
#[derive(Debug, Clone)]
pub struct Scene {
    pub side: f32,
    pub solids: Vec<Solid>,
}

impl Scene {
    pub fn new(side: f32, boxes: usize, cylinders: usize, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let h = side / 2.0 - 1.5;
        let mut solids = Vec::new();
        for _ in 0..boxes {
            solids.push(Solid::Box {
                c: [rng.random_range(-h..h), rng.random_range(-h..h)],
                half: [
                    rng.random_range(0.4..1.5),
                    rng.random_range(0.4..1.5),
                    rng.random_range(0.3..1.5),
                ],
                yaw: rng.random_range(0.0..std::f32::consts::PI),
            });
        }
        for _ in 0..cylinders {
            solids.push(Solid::Cylinder {
                c: [rng.random_range(-h..h), rng.random_range(-h..h)],
                r: rng.random_range(0.2..0.7),
                h: rng.random_range(1.0..3.0),
            });
        }
        Self { side, solids }
    }

    /// Random points on every surface, `density` per m², each moved by Gaussian-ish noise of
    /// `noise_m` (the sum of uniform draws), kept where `keep` says.
    pub fn sample(
        &self,
        density: f32,
        noise_m: f32,
        seed: u64,
        keep: impl Fn(&[f32; 3]) -> bool,
    ) -> Vec<[f32; 3]> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut out = Vec::new();
        let mut push = |p: Vector3<f32>, rng: &mut ChaCha8Rng| {
            let jitter = |rng: &mut ChaCha8Rng| {
                (0..3).map(|_| rng.random_range(-1.0f32..1.0)).sum::<f32>() * noise_m / 1.7
            };
            let q = [p.x + jitter(rng), p.y + jitter(rng), p.z + jitter(rng)];
            if keep(&q) {
                out.push(q);
            }
        };
        let n = (self.side * self.side * density) as usize;
        let h = self.side / 2.0;
        for _ in 0..n {
            let p = Vector3::new(rng.random_range(-h..h), rng.random_range(-h..h), 0.0);
            if !self.inside_footprint(p.x, p.y) {
                push(p, &mut rng);
            }
        }
        for s in &self.solids {
            match *s {
                Solid::Box { c, half, yaw } => {
                    let rot = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw);
                    let centre = Vector3::new(c[0], c[1], half[2]);
                    // Four walls and the roof.
                    let faces: [(usize, f32); 5] =
                        [(0, 1.0), (0, -1.0), (1, 1.0), (1, -1.0), (2, 1.0)];
                    for (axis, sign) in faces {
                        let (u, v) = match axis {
                            0 => (1, 2),
                            1 => (0, 2),
                            _ => (0, 1),
                        };
                        let area = 4.0 * half[u] * half[v];
                        for _ in 0..(area * density) as usize {
                            let mut l = Vector3::zeros();
                            l[axis] = sign * half[axis];
                            l[u] = rng.random_range(-half[u]..half[u]);
                            l[v] = rng.random_range(-half[v]..half[v]);
                            push(centre + rot * l, &mut rng);
                        }
                    }
                }
                Solid::Cylinder { c, r, h } => {
                    let area = std::f32::consts::TAU * r * h;
                    for _ in 0..(area * density) as usize {
                        let a = rng.random_range(0.0..std::f32::consts::TAU);
                        let z = rng.random_range(0.0..h);
                        push(
                            Vector3::new(c[0] + r * a.cos(), c[1] + r * a.sin(), z),
                            &mut rng,
                        );
                    }
                    for _ in 0..(std::f32::consts::PI * r * r * density) as usize {
                        let a = rng.random_range(0.0..std::f32::consts::TAU);
                        let d = r * rng.random_range(0.0f32..1.0).sqrt();
                        push(
                            Vector3::new(c[0] + d * a.cos(), c[1] + d * a.sin(), h),
                            &mut rng,
                        );
                    }
                }
            }
        }
        out
    }

    fn inside_footprint(&self, x: f32, y: f32) -> bool {
        self.solids.iter().any(|s| match *s {
            Solid::Box { c, half, yaw } => {
                let rot = Rotation3::from_axis_angle(&Vector3::z_axis(), -yaw);
                let l = rot * Vector3::new(x - c[0], y - c[1], 0.0);
                l.x.abs() < half[0] && l.y.abs() < half[1]
            }
            Solid::Cylinder { c, r, .. } => (x - c[0]).powi(2) + (y - c[1]).powi(2) < r * r,
        })
    }
}

/// The true transform of the tests (source into target): 35° of yaw, a few degrees of roll and
/// pitch, metres of translation.
pub fn true_transform() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(3.0, -2.0, 0.5),
        UnitQuaternion::from_euler_angles(0.03, -0.04, 0.61),
    )
}

/// A registration problem: the target is the scene sampled once; the source another sampling
/// of the part x < 3 m (partial overlap), with noise, carried by the inverse of the true
/// transform.
pub fn problem(seed: u64) -> (PointCloud, PointCloud, Isometry3<f64>) {
    let scene = Scene::new(24.0, 14, 6, seed);
    let target = PointCloud::from_points(&scene.sample(30.0, 0.02, seed + 1, |_| true));
    let source_pts = scene.sample(30.0, 0.02, seed + 2, |p| p[0] < 3.0);
    let t = true_transform();
    let inv: Matrix4<f32> = t.inverse().to_homogeneous().cast();
    let source = PointCloud::from_points(&source_pts).transformed(&inv);
    (source, target, t)
}

/// Parameters for the 24 m synthetic scene (smaller objects than a disaster site: radii below
/// annex F's 2 m).
pub fn options(method: registration::Method) -> RegistrationOptions {
    let mut o = RegistrationOptions {
        method,
        seed: 7,
        voxel_m: 0.2,
        normal_radius_m: 0.5,
        orient_radius_m: 1.5,
        feature_radius_m: 1.5,
        ..RegistrationOptions::default()
    };
    o.iss.salient_radius_m = 0.8;
    o.iss.non_max_radius_m = 0.6;
    o.ransac.inlier_m = 0.4;
    o.fgr.inlier_m = 0.4;
    o.icp.max_correspondence_m = 0.6;
    o
}

/// Annex F eqs. 2-3: translational error, m, and rotational error, degrees, of `estimate`
/// against `truth`.
pub fn errors(estimate: &Matrix4<f64>, truth: &Isometry3<f64>) -> (f64, f64) {
    let delta = truth.to_homogeneous().try_inverse().expect("rigid") * estimate;
    let e_t = Vector3::new(delta[(0, 3)], delta[(1, 3)], delta[(2, 3)]).norm();
    let trace = delta[(0, 0)] + delta[(1, 1)] + delta[(2, 2)];
    let e_r = ((trace - 1.0) / 2.0).clamp(-1.0, 1.0).acos().to_degrees();
    (e_t, e_r)
}
