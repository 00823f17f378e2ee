//! The depth camera of annex D §V (a PrimeSense 60 cm above the table, its axis at 35° to the
//! table) and annex E §IV-A (80 cm above, 45°): a pinhole camera whose every (decimated)
//! pixel is ray-cast into the [`Scene`]; shadows and occlusion come from the ray casting,
//! reflective patches return nothing, and the arm's stick and hand ([`ArmOccluder`]) are seen
//! (the onboard side removes them with its convex-hull filter, annex E §III-D).
//!
//! Depth noise (axial, along the optical axis), after Nguyen, Izadi and Lovell, "Modeling
//! Kinect sensor noise for improved 3D reconstruction and tracking" (3DIMPVT 2012), for
//! incidence below 60°: σ_z(z) = 1.2 mm + 1.9 mm·(z/m − 0.4)² (our choice of model; its
//! lateral noise and the disparity quantisation are left out). The noise is seeded: one
//! normal draw per returned pixel, in pixel order.

use std::io::Write;
use std::path::Path;

use super::scene::{Hit, HitKind, Scene};
use super::vec::{V3, add, at, cross, dot, norm, scale, sub, unit};
use crate::noise::Gaussian;

/// Axial depth noise σ_z(z) = base + quad · (z − z0)², m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthNoise {
    /// σ at z0, m.
    pub base_m: f64,
    /// Growth, m per m².
    pub quad_m: f64,
    /// Range of the smallest noise, m.
    pub z0_m: f64,
}

impl DepthNoise {
    /// Nguyen et al. 2012's Kinect-class model.
    pub const PRIMESENSE: Self = Self {
        base_m: 1.2e-3,
        quad_m: 1.9e-3,
        z0_m: 0.4,
    };

    /// No noise.
    pub const NONE: Self = Self {
        base_m: 0.0,
        quad_m: 0.0,
        z0_m: 0.0,
    };

    /// σ_z at depth `z_m`, m.
    pub fn sigma_m(&self, z_m: f64) -> f64 {
        self.base_m + self.quad_m * (z_m - self.z0_m).powi(2)
    }
}

/// The camera's intrinsics and limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraConfig {
    /// Image width, px.
    pub width: u32,
    /// Image height, px.
    pub height: u32,
    /// Horizontal field of view, rad.
    pub hfov_rad: f64,
    /// Vertical field of view, rad.
    pub vfov_rad: f64,
    /// Every `decimation`-th pixel in each direction is cast (1: all; 0 is taken as 1).
    pub decimation: u32,
    /// Nearest depth returned, m.
    pub min_depth_m: f64,
    /// Farthest depth returned, m.
    pub max_depth_m: f64,
    /// Depth noise.
    pub noise: DepthNoise,
}

impl Default for CameraConfig {
    /// A PrimeSense Carmine-like camera: 640 × 480, 58° × 45°, 0.35–3.5 m (data sheet
    /// figures), Nguyen's noise, every pixel.
    fn default() -> Self {
        Self {
            width: 640,
            height: 480,
            hfov_rad: 58f64.to_radians(),
            vfov_rad: 45f64.to_radians(),
            decimation: 1,
            min_depth_m: 0.35,
            max_depth_m: 3.5,
            noise: DepthNoise::PRIMESENSE,
        }
    }
}

/// The camera's pose: its optical centre and its axes in the base frame (x right, y down,
/// z forward, as images are).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraPose {
    /// Optical centre, m.
    pub position: [f64; 3],
    /// The camera's x, y, z axes in the base frame.
    pub axes: [[f64; 3]; 3],
}

impl CameraPose {
    /// At `position` looking at `target`, the image's x horizontal; `None` if they coincide,
    /// are not finite, or the view is vertical.
    pub fn look_at(position: [f64; 3], target: [f64; 3]) -> Option<Self> {
        let z = unit(sub(target, position))?;
        let x = unit(cross(z, [0.0, 0.0, 1.0]))?;
        let y = cross(z, x);
        Some(Self {
            position,
            axes: [x, y, z],
        })
    }

    /// Looking at `target` (on the table), `height_m` above it, the optical axis at
    /// `angle_rad` to the table plane, from the side `azimuth_rad` (the direction from the
    /// target to the camera, from +x about z). `None` on a degenerate angle.
    pub fn above(
        target: [f64; 3],
        height_m: f64,
        angle_rad: f64,
        azimuth_rad: f64,
    ) -> Option<Self> {
        if !(angle_rad > 0.0 && angle_rad < std::f64::consts::FRAC_PI_2) {
            return None;
        }
        let back = height_m / angle_rad.tan();
        let (s, c) = azimuth_rad.sin_cos();
        Self::look_at(
            [
                target[0] + back * c,
                target[1] + back * s,
                target[2] + height_m,
            ],
            target,
        )
    }

    /// Annex D §V: 60 cm above the table, 35°, looking at `target` from the −y side (across
    /// the table, facing the arm's base; our choice of side).
    pub fn annex_d(target: [f64; 3]) -> Option<Self> {
        Self::above(
            target,
            0.6,
            35f64.to_radians(),
            -std::f64::consts::FRAC_PI_2,
        )
    }

    /// Annex E §IV-A: 80 cm above the table, 45°, from the −y side.
    pub fn annex_e(target: [f64; 3]) -> Option<Self> {
        Self::above(
            target,
            0.8,
            45f64.to_radians(),
            -std::f64::consts::FRAC_PI_2,
        )
    }
}

/// The arm seen by the camera: a stick of `stick_radius_m` from the tool tip along `axis` for
/// `stick_length_m`, its end at the tip rounded (the sensor's dome, a sphere of the stick's
/// radius), then the hand, a cylinder of `hand_radius_m` for `hand_length_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmOccluder {
    /// The tool tip, m.
    pub tip: [f64; 3],
    /// Unit direction from the tip up the stick to the hand.
    pub axis: [f64; 3],
    /// Stick radius, m.
    pub stick_radius_m: f64,
    /// Stick length, m.
    pub stick_length_m: f64,
    /// Hand radius, m.
    pub hand_radius_m: f64,
    /// Hand length, m.
    pub hand_length_m: f64,
}

impl ArmOccluder {
    /// Annex E §IV-A's rigid 10 cm stick (6 mm radius, our choice) under a Jaco2 hand taken as
    /// a cylinder of 5 cm radius and 15 cm length (our choice), the stick along `axis`.
    pub fn annex_e(tip: [f64; 3], axis: [f64; 3]) -> Self {
        Self {
            tip,
            axis: unit(axis).unwrap_or([0.0, 0.0, 1.0]),
            stick_radius_m: 0.006,
            stick_length_m: 0.10,
            hand_radius_m: 0.05,
            hand_length_m: 0.15,
        }
    }

    /// The ray's first hit on the stick or the hand (`d` made unit here).
    pub fn raycast(&self, o: [f64; 3], d: [f64; 3]) -> Option<Hit> {
        let a = unit(self.axis)?;
        let d = unit(d)?;
        let hand_base = at(self.tip, a, self.stick_length_m);
        let s = ray_cylinder(o, d, self.tip, a, self.stick_length_m, self.stick_radius_m);
        let h = ray_cylinder(o, d, hand_base, a, self.hand_length_m, self.hand_radius_m);
        let dome = super::scene::Solid::Ball {
            centre: self.tip,
            radius: self.stick_radius_m,
        }
        .raycast(o, d);
        let best = [s, h, dome]
            .into_iter()
            .flatten()
            .min_by(|x, y| x.0.total_cmp(&y.0));
        best.map(|(t, n)| Hit {
            t,
            point: at(o, d, t),
            normal: n,
            kind: HitKind::Arm,
            reflective: false,
        })
    }
}

/// Ray against a capped cylinder from `base` along unit `a` for `len`, radius `r`.
fn ray_cylinder(o: V3, d: V3, base: V3, a: V3, len: f64, r: f64) -> Option<(f64, V3)> {
    if !(len > 0.0 && r > 0.0) {
        return None;
    }
    let mut best: Option<(f64, V3)> = None;
    let mut take = |t: f64, n: V3| {
        if t > 1e-9 && best.is_none_or(|(b, _)| t < b) {
            best = Some((t, n));
        }
    };
    // The side: |(p − base) − ((p − base)·a) a| = r.
    let oc = sub(o, base);
    let dp = sub(d, scale(a, dot(d, a)));
    let op = sub(oc, scale(a, dot(oc, a)));
    let qa = dot(dp, dp);
    if qa > 1e-15 {
        let qb = dot(op, dp);
        let qc = dot(op, op) - r * r;
        let disc = qb * qb - qa * qc;
        if disc >= 0.0 {
            let t = (-qb - disc.sqrt()) / qa;
            let s = dot(sub(at(o, d, t), base), a);
            if (0.0..=len).contains(&s)
                && let Some(n) = unit(add(op, scale(dp, t)))
            {
                take(t, n);
            }
        }
    }
    // The caps.
    let da = dot(d, a);
    if da.abs() > 1e-15 {
        for (s, n) in [(0.0, scale(a, -1.0)), (len, a)] {
            let t = (s - dot(oc, a)) / da;
            let p = sub(at(o, d, t), at(base, a, s));
            if norm(p) <= r {
                take(t, n);
            }
        }
    }
    best
}

/// An axis-aligned box points are kept in, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CropBox {
    /// Lower corner.
    pub min: [f64; 3],
    /// Upper corner.
    pub max: [f64; 3],
}

impl CropBox {
    /// Over the scene's table, from 15 cm below its top to 45 cm above (annex D's 0.6 m tall
    /// VRS; the split our choice).
    pub fn over_table(scene: &Scene) -> Self {
        let t = &scene.table;
        Self {
            min: [
                t.centre[0] - t.size[0] / 2.0,
                t.centre[1] - t.size[1] / 2.0,
                t.z - 0.15,
            ],
            max: [
                t.centre[0] + t.size[0] / 2.0,
                t.centre[1] + t.size[1] / 2.0,
                t.z + 0.45,
            ],
        }
    }

    /// Whether `p` is inside.
    pub fn contains(&self, p: [f64; 3]) -> bool {
        (0..3).all(|k| p[k] >= self.min[k] && p[k] <= self.max[k])
    }
}

/// One returned pixel: the noisy point and what the noiseless ray hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Return {
    /// The measured point, base frame, m.
    pub point: [f32; 3],
    /// The true hit.
    pub hit: Hit,
    /// Its depth along the optical axis, m.
    pub depth_m: f64,
}

/// The depth camera.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthCamera {
    /// Intrinsics.
    pub config: CameraConfig,
    /// Pose.
    pub pose: CameraPose,
}

impl DepthCamera {
    /// A camera.
    pub fn new(config: CameraConfig, pose: CameraPose) -> Self {
        Self { config, pose }
    }

    /// The unit ray of pixel (u, v) (its centre), base frame.
    pub fn pixel_ray(&self, u: u32, v: u32) -> [f64; 3] {
        let c = &self.config;
        let fx = f64::from(c.width) / 2.0 / (c.hfov_rad / 2.0).tan();
        let fy = f64::from(c.height) / 2.0 / (c.vfov_rad / 2.0).tan();
        let x = (f64::from(u) + 0.5 - f64::from(c.width) / 2.0) / fx;
        let y = (f64::from(v) + 0.5 - f64::from(c.height) / 2.0) / fy;
        let [ax, ay, az] = self.pose.axes;
        let d = add(add(scale(ax, x), scale(ay, y)), az);
        unit(d).unwrap_or(az)
    }

    /// Every returned pixel with its truth (for tests and scoring).
    pub fn capture_returns(
        &self,
        scene: &Scene,
        arm: Option<&ArmOccluder>,
        crop: Option<&CropBox>,
        seed: u64,
    ) -> Vec<Return> {
        let c = &self.config;
        let step = c.decimation.max(1) as usize;
        let mut noise = Gaussian::new(seed);
        let o = self.pose.position;
        let axis = self.pose.axes[2];
        let mut out = Vec::new();
        for v in (0..c.height).step_by(step) {
            for u in (0..c.width).step_by(step) {
                let d = self.pixel_ray(u, v);
                let mut hit = scene.raycast(o, d);
                if let Some(a) = arm.and_then(|a| a.raycast(o, d))
                    && hit.is_none_or(|h| a.t < h.t)
                {
                    hit = Some(a);
                }
                let Some(h) = hit else { continue };
                if h.reflective {
                    continue;
                }
                let z = h.t * dot(d, axis);
                if !(z >= c.min_depth_m && z <= c.max_depth_m) {
                    continue;
                }
                let zn = z + c.noise.sigma_m(z) * noise.sample();
                let p = at(o, d, h.t * zn / z);
                if crop.is_some_and(|b| !b.contains(p)) {
                    continue;
                }
                out.push(Return {
                    point: p.map(|x| x as f32),
                    hit: h,
                    depth_m: z,
                });
            }
        }
        out
    }

    /// The point cloud, base frame, m: the returned pixels inside `crop`.
    pub fn capture(
        &self,
        scene: &Scene,
        arm: Option<&ArmOccluder>,
        crop: Option<&CropBox>,
        seed: u64,
    ) -> Vec<[f32; 3]> {
        self.capture_returns(scene, arm, crop, seed)
            .into_iter()
            .map(|r| r.point)
            .collect()
    }
}

/// Writes `points` as a binary little-endian PLY (a `vertex` element of float x, y, z), which
/// Open3D, CloudCompare and PCL read.
pub fn write_ply(path: &Path, points: &[[f32; 3]]) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    write!(
        w,
        "ply\nformat binary_little_endian 1.0\ncomment sim_hal tabletop depth camera, arm base frame, m\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nend_header\n",
        points.len()
    )?;
    for p in points {
        for c in p {
            w.write_all(&c.to_le_bytes())?;
        }
    }
    w.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn poses() {
        let target = [0.0, -0.5, 0.15];
        let p = CameraPose::annex_d(target).expect("pose");
        assert!((p.position[2] - 0.75).abs() < 1e-12);
        // The axis is 35° below the horizontal and points at the target.
        assert!((p.axes[2][2] + 35f64.to_radians().sin()).abs() < 1e-12);
        let cam = DepthCamera::new(CameraConfig::default(), p);
        let d = cam.pixel_ray(320, 240);
        assert!((d[2] - p.axes[2][2]).abs() < 2e-3);
        // The image's y points down, x to the right (+x seen from −y).
        assert!(p.axes[1][2] < 0.0 && p.axes[0][0] > 0.99);
        assert!(CameraPose::above(target, 0.6, 0.0, 0.0).is_none());
        assert!(CameraPose::look_at(target, target).is_none());
    }

    #[test]
    fn occluder_cylinder() {
        let a = ArmOccluder::annex_e([0.0, 0.0, 0.0], [0.0, 0.0, 1.0]);
        // A horizontal ray at 5 cm up meets the stick's side at y = -6 mm.
        let h = a
            .raycast([0.0, -1.0, 0.05], [0.0, 1.0, 0.0])
            .expect("stick");
        assert!((h.point[1] + 0.006).abs() < 1e-9);
        // At 20 cm, the hand at y = -5 cm.
        let h = a.raycast([0.0, -1.0, 0.2], [0.0, 1.0, 0.0]).expect("hand");
        assert!((h.point[1] + 0.05).abs() < 1e-9);
        // Down onto the hand's top cap.
        let h = a.raycast([0.03, 0.0, 1.0], [0.0, 0.0, -1.0]).expect("cap");
        assert!((h.point[2] - 0.25).abs() < 1e-9);
        assert!(a.raycast([0.2, -1.0, 0.05], [0.0, 1.0, 0.0]).is_none());
    }

    #[test]
    fn ply_header_and_size() {
        let dir = std::env::temp_dir().join(format!("tabletop_ply_{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let p = dir.join("c.ply");
        write_ply(&p, &[[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]).expect("write");
        let b = std::fs::read(&p).expect("read");
        let text = String::from_utf8_lossy(&b);
        assert!(text.starts_with("ply\nformat binary_little_endian 1.0\n"));
        let end = text.find("end_header\n").expect("header") + "end_header\n".len();
        assert_eq!(b.len() - end, 2 * 12);
        assert_eq!(&b[end..end + 4], &1.0f32.to_le_bytes());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
