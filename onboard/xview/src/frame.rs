//! The input of X-View: a semantically segmented frame with depth, and where its camera sits.

use nalgebra::{Isometry3, Vector3};

use crate::XViewError;

/// Pinhole intrinsics of a rectified camera, pixels; pixel (u, v)'s centre is at (u + ½, v + ½).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    /// Focal length along u.
    pub fx: f64,
    /// Focal length along v.
    pub fy: f64,
    /// Principal point u.
    pub cx: f64,
    /// Principal point v.
    pub cy: f64,
}

impl Intrinsics {
    /// Back-projection of pixel (u, v) at optical depth `depth`, camera frame (x right, y down).
    pub fn back_project(&self, u: u32, v: u32, depth: f64) -> Vector3<f64> {
        Vector3::new(
            (u as f64 + 0.5 - self.cx) / self.fx * depth,
            (v as f64 + 0.5 - self.cy) / self.fy * depth,
            depth,
        )
    }
}

/// A segmented frame: per pixel a class id and an optical depth, row-major. X-View reads only
/// classes, never instances (annex G §III-A: instances are optional).
#[derive(Debug, Clone, PartialEq)]
pub struct SemanticFrame {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Class id per pixel.
    pub class: Vec<u8>,
    /// Depth along the optical axis per pixel, metres; 0 or non-finite: no return.
    pub depth: Vec<f32>,
    /// The camera's intrinsics.
    pub intrinsics: Intrinsics,
    /// The camera's pose in the robot's body frame (optical convention: z along the view).
    pub mount: Isometry3<f64>,
}

impl SemanticFrame {
    /// Checks that both channels have width × height entries.
    pub fn validate(&self) -> Result<(), XViewError> {
        let n = self.width as usize * self.height as usize;
        if self.class.len() != n || self.depth.len() != n {
            return Err(XViewError::FrameSize {
                width: self.width,
                height: self.height,
                class_len: self.class.len(),
                depth_len: self.depth.len(),
            });
        }
        Ok(())
    }
}
