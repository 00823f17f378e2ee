//! The renderer: a pinhole camera ray-cast against the ground plane and the instances' solids,
//! giving per pixel the class, the instance and the depth.
//!
//! Each solid is only tested for the pixels inside its projected bounding box, so a frame costs
//! about the visible objects' image area, not pixels × objects.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use super::world::SemanticWorld;
use super::{SemanticClass, Solid};

/// A pinhole camera (no distortion: the segmenter's frames are rectified) with a range limit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraModel {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Focal lengths, pixels.
    pub fx: f64,
    /// Focal lengths, pixels.
    pub fy: f64,
    /// Principal point, pixels.
    pub cx: f64,
    /// Principal point, pixels.
    pub cy: f64,
    /// Farthest return of the depth channel, metres; farther pixels are void.
    pub max_range_m: f64,
}

impl CameraModel {
    /// Square pixels, centred principal point, the given horizontal field of view.
    pub fn with_fov(width: u32, height: u32, hfov_deg: f64, max_range_m: f64) -> Self {
        let f = (width as f64 / 2.0) / (hfov_deg.to_radians() / 2.0).tan();
        Self {
            width,
            height,
            fx: f,
            fy: f,
            cx: width as f64 / 2.0,
            cy: height as f64 / 2.0,
            max_range_m,
        }
    }

    /// Ray of pixel (u, v)'s centre in the camera frame, scaled to unit optical depth (z = 1), so
    /// that the ray parameter of a hit is its depth.
    pub fn ray(&self, u: u32, v: u32) -> Vector3<f64> {
        Vector3::new(
            (u as f64 + 0.5 - self.cx) / self.fx,
            (v as f64 + 0.5 - self.cy) / self.fy,
            1.0,
        )
    }

    fn pixels(&self) -> usize {
        self.width as usize * self.height as usize
    }
}

/// Where a camera sits on its body: the camera's pose in the body frame (x forward, z up).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mount(pub Isometry3<f64>);

impl Mount {
    /// Looking forward from `height_m` above the body origin, tilted down by `pitch_down_deg`
    /// (0: level, the ground robot's camera; 90: straight down).
    pub fn forward(height_m: f64, pitch_down_deg: f64) -> Self {
        // Level optical axes in the body: x right = -y, y down = -z, z forward = +x.
        let level = UnitQuaternion::from_matrix(&nalgebra::Matrix3::new(
            0.0, 0.0, 1.0, //
            -1.0, 0.0, 0.0, //
            0.0, -1.0, 0.0,
        ));
        // Pitching down is a rotation about the body's y (left) axis by +angle.
        let pitch =
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), pitch_down_deg.to_radians());
        Self(Isometry3::from_parts(
            Translation3::new(0.0, 0.0, height_m),
            pitch * level,
        ))
    }

    /// Straight down from the body origin, the image's top towards the body's front.
    pub fn down() -> Self {
        Self::forward(0.0, 90.0)
    }

    /// The camera's pose in the world for a body pose.
    pub fn camera_pose(&self, body: &Isometry3<f64>) -> Isometry3<f64> {
        body * self.0
    }
}

/// A segmented frame with depth, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentedFrame {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Class id per pixel ([`SemanticClass`] as u8; 0 void).
    pub class: Vec<u8>,
    /// Instance id per pixel ([`super::Instance::id`]; 0 for the ground and void).
    pub instance: Vec<u32>,
    /// Depth along the optical axis per pixel, metres; 0 where there is no return.
    pub depth: Vec<f32>,
}

impl SegmentedFrame {
    /// A void frame of the camera's size.
    pub fn new(camera: &CameraModel) -> Self {
        let n = camera.pixels();
        Self {
            width: camera.width,
            height: camera.height,
            class: vec![0; n],
            instance: vec![0; n],
            depth: vec![0.0; n],
        }
    }
}

impl SemanticWorld {
    /// Renders the world from a camera at `pose` (the camera's pose in the world, optical
    /// convention) into `frame`, resized to the camera if needed.
    pub fn render(&self, camera: &CameraModel, pose: &Isometry3<f64>, frame: &mut SegmentedFrame) {
        let n = camera.pixels();
        frame.width = camera.width;
        frame.height = camera.height;
        frame.class.clear();
        frame.class.resize(n, SemanticClass::Void.id());
        frame.instance.clear();
        frame.instance.resize(n, 0);
        frame.depth.clear();
        frame.depth.resize(n, f32::INFINITY);

        let origin = Point3::from(pose.translation.vector);
        let rot = pose.rotation;
        let w = camera.width as usize;
        let mut rays = Vec::with_capacity(n);
        for v in 0..camera.height {
            for u in 0..camera.width {
                rays.push(rot * camera.ray(u, v));
            }
        }
        // The ground plane z = 0.
        for (k, d) in rays.iter().enumerate() {
            if d.z < 0.0 {
                let t = -origin.z / d.z;
                let hit = origin + d * t;
                frame.depth[k] = t as f32;
                frame.class[k] = self.ground_class(hit.x, hit.y).id();
            }
        }
        let inv = pose.inverse();
        for inst in self.instances() {
            for solid in &inst.solids {
                let Some([u0, v0, u1, v1]) = screen_rect(camera, &inv, solid) else {
                    continue;
                };
                for v in v0..v1 {
                    for u in u0..u1 {
                        let k = v * w + u;
                        if let Some(t) = solid.intersect(&origin, &rays[k])
                            && (t as f32) < frame.depth[k]
                        {
                            frame.depth[k] = t as f32;
                            frame.class[k] = inst.class.id();
                            frame.instance[k] = inst.id;
                        }
                    }
                }
            }
        }
        // The range limit applies to the distance along the ray, not the depth.
        for (k, d) in rays.iter().enumerate() {
            let depth = frame.depth[k];
            let range = depth as f64 * (d.norm());
            if !depth.is_finite() || range > camera.max_range_m {
                frame.depth[k] = 0.0;
                frame.class[k] = SemanticClass::Void.id();
                frame.instance[k] = 0;
            }
        }
    }
}

/// Pixel rectangle `[u0, v0, u1, v1)` that may see the solid, or None if it is behind the camera
/// or out of range.
fn screen_rect(camera: &CameraModel, inv: &Isometry3<f64>, solid: &Solid) -> Option<[usize; 4]> {
    const NEAR: f64 = 0.05;
    let (lo, hi) = solid.bounds();
    let (w, h) = (camera.width as f64, camera.height as f64);
    let mut any_near = false;
    let mut all_behind = true;
    let (mut u0, mut v0, mut u1, mut v1) = (
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    for corner in 0..8 {
        let p = Point3::new(
            if corner & 1 == 0 { lo[0] } else { hi[0] },
            if corner & 2 == 0 { lo[1] } else { hi[1] },
            if corner & 4 == 0 { lo[2] } else { hi[2] },
        );
        let c = inv * p;
        if c.z > NEAR {
            all_behind = false;
            let (u, v) = (
                camera.fx * c.x / c.z + camera.cx,
                camera.fy * c.y / c.z + camera.cy,
            );
            u0 = u0.min(u);
            v0 = v0.min(v);
            u1 = u1.max(u);
            v1 = v1.max(v);
        } else {
            any_near = true;
        }
    }
    // Cull on the bounding sphere: a box the camera stands beside is nearer than its corners.
    let centre = inv * solid.centre();
    let radius = {
        let d = Vector3::new(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]);
        d.norm() / 2.0
    };
    if all_behind || centre.coords.norm() - radius > camera.max_range_m {
        return None;
    }
    if any_near {
        // Straddles the camera plane: projections are unreliable, test the whole image.
        return Some([0, 0, camera.width as usize, camera.height as usize]);
    }
    let clamp = |x: f64, m: f64| x.clamp(0.0, m) as usize;
    let r = [
        clamp(u0.floor(), w),
        clamp(v0.floor(), h),
        clamp(u1.ceil() + 1.0, w),
        clamp(v1.ceil() + 1.0, h),
    ];
    (r[0] < r[2] && r[1] < r[3]).then_some(r)
}

#[cfg(test)]
mod tests {
    use super::super::WorldConfig;
    use super::*;

    fn world() -> SemanticWorld {
        SemanticWorld::generate(3, &WorldConfig::default())
    }

    #[test]
    fn mounts_look_where_they_say() {
        let fwd = Mount::forward(1.5, 0.0);
        let z_axis = fwd.0.rotation * Vector3::z();
        assert!(
            (z_axis - Vector3::x()).norm() < 1e-12,
            "forward looks along body x"
        );
        let down = Mount::down();
        let z_axis = down.0.rotation * Vector3::z();
        assert!(
            (z_axis + Vector3::z()).norm() < 1e-12,
            "down looks along -z"
        );
        let y_axis = down.0.rotation * Vector3::y();
        assert!(
            (y_axis + Vector3::x()).norm() < 1e-12,
            "image down is body backwards"
        );
    }

    #[test]
    fn aerial_view_sees_streets_and_roofs_with_consistent_depth() {
        let w = world();
        let cam = CameraModel::with_fov(160, 120, 90.0, 200.0);
        let x = w.streets_x()[1];
        let y = (w.streets_y()[1] + w.streets_y()[2]) / 2.0;
        let body = Isometry3::translation(x, y, 40.0);
        let pose = Mount::down().camera_pose(&body);
        let mut f = SegmentedFrame::new(&cam);
        w.render(&cam, &pose, &mut f);
        let centre = (60 * 160 + 80) as usize;
        assert_eq!(f.class[centre], SemanticClass::Street.id(), "over a street");
        assert!((f.depth[centre] - 40.0).abs() < 0.1);
        assert!(f.class.contains(&SemanticClass::Building.id()));
        // Every labelled pixel back-projects onto the labelled instance's bounds.
        for v in 0..cam.height {
            for u in 0..cam.width {
                let k = (v * cam.width + u) as usize;
                if let Some(inst) = w.instance(f.instance[k]) {
                    let p = pose * Point3::from(cam.ray(u, v) * f.depth[k] as f64);
                    let (lo, hi) = inst.bounds();
                    for a in 0..3 {
                        assert!(
                            p[a] > lo[a] - 1e-3 && p[a] < hi[a] + 1e-3,
                            "{p} off {inst:?}"
                        );
                    }
                    assert_eq!(f.class[k], inst.class.id());
                }
            }
        }
    }

    #[test]
    fn oblique_view_sees_roofs_and_the_ground_ahead() {
        let w = world();
        let cam = CameraModel::with_fov(160, 120, 90.0, 300.0);
        let body = Isometry3::translation(w.streets_x()[1], w.streets_y()[1], 40.0);
        // AirSim-like oblique aerial view: 45° down.
        let pose = Mount::forward(0.0, 45.0).camera_pose(&body);
        let mut f = SegmentedFrame::new(&cam);
        w.render(&cam, &pose, &mut f);
        let centre = (60 * 160 + 80) as usize;
        // The optical axis meets the ground about 40·√2 m ahead, unless something is in the way.
        assert!(f.depth[centre] > 0.0 && f.depth[centre] <= 40.0 * 2f64.sqrt() as f32 + 0.1);
        assert!(f.class.contains(&SemanticClass::Building.id()));
        assert!(f.class.contains(&SemanticClass::Street.id()));
    }

    #[test]
    fn ground_view_sees_sky_and_street_and_respects_range() {
        let w = world();
        let cam = CameraModel::with_fov(160, 120, 90.0, 60.0);
        let body = Isometry3::translation(w.streets_x()[1], w.streets_y()[0] + 20.0, 0.0)
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2);
        let pose = Mount::forward(1.5, 0.0).camera_pose(&body);
        let mut f = SegmentedFrame::new(&cam);
        w.render(&cam, &pose, &mut f);
        assert_eq!(f.class[80], SemanticClass::Void.id(), "top row centre: sky");
        let bottom = (119 * 160 + 80) as usize;
        assert_eq!(f.class[bottom], SemanticClass::Street.id());
        for (k, d) in f.depth.iter().enumerate() {
            let (u, v) = (k as u32 % 160, k as u32 / 160);
            assert!(*d as f64 * cam.ray(u, v).norm() <= 60.0 + 1e-3);
            assert_eq!(*d == 0.0, f.class[k] == 0);
        }
    }
}
