//! Planar geometry shared by the planners: poses, angle wrapping and the (x, y, θ) metric.

use serde::{Deserialize, Serialize};

/// A planar pose: position in metres and heading in radians (world frame, REP-103).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pose {
    /// x position, m.
    pub x: f64,
    /// y position, m.
    pub y: f64,
    /// Heading, rad.
    pub theta: f64,
}

impl Pose {
    /// A pose from its parts.
    pub const fn new(x: f64, y: f64, theta: f64) -> Self {
        Self { x, y, theta }
    }

    /// Position as an array.
    pub fn xy(&self) -> [f64; 2] {
        [self.x, self.y]
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.theta.is_finite()
    }
}

/// A planar point or offset, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Point {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
}

impl Point {
    /// A point from its parts.
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }

    /// As an array.
    pub fn xy(&self) -> [f64; 2] {
        [self.x, self.y]
    }

    /// Distance from the origin, m.
    pub fn norm(&self) -> f64 {
        self.x.hypot(self.y)
    }
}

/// Distance between two virtual-structure poses: the Euclidean norm of (Δx, Δy, Δθ) with Δθ
/// wrapped to (-π, π], so 1 rad weighs as 1 m (annex A §IV: "the norm of the difference of the
/// target state and the virtual structure state").
pub fn pose_distance(a: &Pose, b: &Pose) -> f64 {
    let dx = a.x - b.x;
    let dy = a.y - b.y;
    let dt = hal::angle::wrap(a.theta - b.theta);
    (dx * dx + dy * dy + dt * dt).sqrt()
}

/// R(θ)·d, the rotation of annex A eq. 15.
pub fn rotate(theta: f64, d: [f64; 2]) -> [f64; 2] {
    let (s, c) = theta.sin_cos();
    [c * d[0] - s * d[1], s * d[0] + c * d[1]]
}

/// R(θ + π/2)·d, the derivative of R(θ)·d with respect to θ (annex A eq. 18).
pub fn rotate_perp(theta: f64, d: [f64; 2]) -> [f64; 2] {
    let (s, c) = theta.sin_cos();
    [-s * d[0] - c * d[1], c * d[0] - s * d[1]]
}

/// Squared Euclidean distance between two points.
pub fn dist2(a: [f64; 2], b: [f64; 2]) -> f64 {
    let dx = a[0] - b[0];
    let dy = a[1] - b[1];
    dx * dx + dy * dy
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn metric_wraps_heading() {
        let a = Pose::new(0.0, 0.0, 3.1);
        let b = Pose::new(0.0, 0.0, -3.1);
        assert!((pose_distance(&a, &b) - (2.0 * PI - 6.2)).abs() < 1e-12);
        let c = Pose::new(3.0, 4.0, 0.0);
        assert!((pose_distance(&Pose::new(0.0, 0.0, 0.0), &c) - 5.0).abs() < 1e-12);
    }

    #[test]
    fn rotate_perp_is_derivative_of_rotate() {
        let d = [1.0, -0.5];
        let th = 0.3;
        let h = 1e-6;
        let a = rotate(th + h, d);
        let b = rotate(th - h, d);
        let p = rotate_perp(th, d);
        for k in 0..2 {
            assert!(((a[k] - b[k]) / (2.0 * h) - p[k]).abs() < 1e-8);
        }
    }
}
