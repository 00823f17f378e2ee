//! The down-facing camera: frames are copied into a buffer the caller owns.

use serde::{Deserialize, Serialize};

use crate::clock::Nanos;
use crate::device::Device;
use crate::reading::Reading;

/// Pixel layout of a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum PixelFormat {
    /// 8-bit grey.
    #[default]
    Mono8,
    /// 8-bit red, green, blue.
    Rgb8,
}

/// What was written into the caller's buffer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct FrameInfo {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Bytes per row.
    pub stride: u32,
    /// Pixel layout.
    pub format: PixelFormat,
    /// Frame sequence number.
    pub sequence: u32,
}

impl FrameInfo {
    /// Bytes the frame occupies in the buffer.
    pub const fn len(&self) -> usize {
        self.stride as usize * self.height as usize
    }

    /// True for an empty frame.
    pub const fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A camera. Its safe state is doing nothing (it only observes).
pub trait Camera: Device {
    /// Copies the newest frame into `buf`; a buffer too small gives a failed reading with
    /// `InvalidData`, an unchanged frame a stale one.
    fn capture_into(&mut self, now: Nanos, buf: &mut [u8]) -> Reading<FrameInfo>;
}

/// Colour class of a pickable object (reference §IV-C: red, blue or black objects).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ObjectColour {
    /// Red (hue near 0°, wraps around 360°).
    Red,
    /// Blue.
    Blue,
    /// Black (low value, any hue).
    Black,
}

impl ObjectColour {
    /// Every colour class, in a fixed order.
    pub const ALL: [ObjectColour; 3] = [ObjectColour::Red, ObjectColour::Blue, ObjectColour::Black];
}

/// Intrinsics of a fisheye camera in the equidistant Kannala–Brandt model, as OpenCV's `fisheye`
/// module: for a camera-frame ray (x, y, z), z forward, θ = atan2(√(x²+y²), z),
/// θ_d = θ(1 + k1θ² + k2θ⁴ + k3θ⁶ + k4θ⁸), u = fx·θ_d·x/r + cx, v = fy·θ_d·y/r + cy.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FisheyeIntrinsics {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Focal length along u, pixels per radian of θ_d.
    pub fx: f64,
    /// Focal length along v, pixels per radian of θ_d.
    pub fy: f64,
    /// Principal point u, pixels (pixel centres at integers).
    pub cx: f64,
    /// Principal point v, pixels.
    pub cy: f64,
    /// Distortion coefficients k1..k4.
    pub k: [f64; 4],
}

impl Default for FisheyeIntrinsics {
    /// The simulated down camera: 640×480 with about 150° diagonal field of view (our choice, a
    /// small stand-in for the reference's 3.2 MP fisheye, §V-D) and mild distortion.
    fn default() -> Self {
        Self {
            width: 640,
            height: 480,
            fx: 300.0,
            fy: 300.0,
            cx: 319.5,
            cy: 239.5,
            k: [-0.012, 0.004, -0.001, 0.0],
        }
    }
}

impl FisheyeIntrinsics {
    /// θ_d(θ) of the model.
    fn distort(&self, theta: f64) -> f64 {
        let t2 = theta * theta;
        let [k1, k2, k3, k4] = self.k;
        theta * (1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))))
    }

    /// Pixel (u, v) of a camera-frame ray; `None` for a zero ray or one at or behind the image
    /// plane (θ ≥ 90°), where the polynomial is no longer calibrated. The pixel may lie outside
    /// the image.
    pub fn project(&self, ray: [f64; 3]) -> Option<[f64; 2]> {
        let [x, y, z] = ray;
        let r = libm::sqrt(x * x + y * y);
        if z <= 0.0 || !(r.is_finite() && z.is_finite()) {
            return None;
        }
        let theta = libm::atan2(r, z);
        if r < 1e-12 * z {
            return Some([self.cx, self.cy]);
        }
        let scale = self.distort(theta) / r;
        Some([self.fx * scale * x + self.cx, self.fy * scale * y + self.cy])
    }

    /// Unit camera-frame ray through pixel (u, v): θ from θ_d by Newton's method.
    pub fn unproject(&self, pixel: [f64; 2]) -> [f64; 3] {
        let mx = (pixel[0] - self.cx) / self.fx;
        let my = (pixel[1] - self.cy) / self.fy;
        let theta_d = libm::sqrt(mx * mx + my * my);
        if theta_d < 1e-12 {
            return [0.0, 0.0, 1.0];
        }
        let [k1, k2, k3, k4] = self.k;
        let mut theta = theta_d;
        // Converges in 3-5 steps for the small k of real lenses; 20 bounds the loop.
        for _ in 0..20 {
            let t2 = theta * theta;
            let f = self.distort(theta) - theta_d;
            let df = 1.0 + t2 * (3.0 * k1 + t2 * (5.0 * k2 + t2 * (7.0 * k3 + t2 * 9.0 * k4)));
            let step = f / df;
            theta -= step;
            if libm::fabs(step) < 1e-14 {
                break;
            }
        }
        let s = libm::sin(theta) / theta_d;
        [mx * s, my * s, libm::cos(theta)]
    }
}

/// Where the camera sits on the MAV: reference eq. 1's ᴹR_c and eq. 3's ᴹt_m,c. The camera frame
/// is OpenCV's (x image-right, y image-down, z optical axis); the body frame FLU.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CameraMount {
    /// Rotation taking camera-frame vectors to the body frame (rows are body axes).
    pub rotation_body_from_camera: [[f64; 3]; 3],
    /// Camera centre in the body frame, metres.
    pub offset_body_m: [f64; 3],
}

impl Default for CameraMount {
    /// Down-facing: x_c = −y_b, y_c = −x_b, z_c = −z_b (image up is the nose), 6 cm ahead of and
    /// 4 cm below the base frame (our choice, beside the gripper).
    fn default() -> Self {
        Self {
            rotation_body_from_camera: [[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]],
            offset_body_m: [0.06, 0.0, -0.04],
        }
    }
}

impl CameraMount {
    /// A camera-frame vector in the body frame.
    pub fn to_body(&self, v: [f64; 3]) -> [f64; 3] {
        let m = &self.rotation_body_from_camera;
        [
            m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2],
            m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
            m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2],
        ]
    }

    /// A body-frame vector in the camera frame (the transpose).
    pub fn to_camera(&self, v: [f64; 3]) -> [f64; 3] {
        let m = &self.rotation_body_from_camera;
        [
            m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
            m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
            m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2],
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unproject_inverts_project_across_the_image() {
        let k = FisheyeIntrinsics::default();
        for v in (0..480).step_by(37) {
            for u in (0..640).step_by(41) {
                let px = [u as f64, v as f64];
                let ray = k.unproject(px);
                let n = libm::sqrt(ray[0] * ray[0] + ray[1] * ray[1] + ray[2] * ray[2]);
                assert!(libm::fabs(n - 1.0) < 1e-12, "ray not unit: {n}");
                let back = k.project(ray).expect("a ray in front projects");
                assert!(
                    libm::fabs(back[0] - px[0]) < 1e-9,
                    "u {} vs {}",
                    back[0],
                    px[0]
                );
                assert!(
                    libm::fabs(back[1] - px[1]) < 1e-9,
                    "v {} vs {}",
                    back[1],
                    px[1]
                );
            }
        }
    }

    #[test]
    fn project_follows_the_equidistant_model() {
        let k = FisheyeIntrinsics {
            k: [0.0; 4],
            ..FisheyeIntrinsics::default()
        };
        // 45° to the right: θ_d = π/4, so u = cx + fx·π/4.
        let p = k.project([1.0, 0.0, 1.0]).expect("in front");
        assert!(libm::fabs(p[0] - (319.5 + 300.0 * core::f64::consts::FRAC_PI_4)) < 1e-9);
        assert!(libm::fabs(p[1] - 239.5) < 1e-12);
        assert_eq!(k.project([1.0, 0.0, 0.0]), None);
        assert_eq!(k.project([0.0, 0.0, -1.0]), None);
    }

    #[test]
    fn default_mount_looks_down_with_the_image_top_forward() {
        let m = CameraMount::default();
        assert_eq!(m.to_body([0.0, 0.0, 1.0]), [0.0, 0.0, -1.0]);
        // Image up (−y_c) is the nose (+x_b); image right (+x_c) is the right side (−y_b).
        assert_eq!(m.to_body([0.0, -1.0, 0.0]), [1.0, 0.0, 0.0]);
        assert_eq!(m.to_body([1.0, 0.0, 0.0]), [0.0, -1.0, 0.0]);
        assert_eq!(m.to_camera(m.to_body([0.3, -0.2, 0.9])), [0.3, -0.2, 0.9]);
    }
}
