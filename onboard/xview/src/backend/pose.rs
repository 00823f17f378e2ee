//! The back-end's 4-DoF pose (x, y, z, yaw): gravity is known to both robots, so roll and pitch
//! are not estimated.

use nalgebra::{Isometry3, Matrix3, Point3, Vector3};

/// Translation and yaw about z.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose4 {
    /// Translation, metres.
    pub t: Vector3<f64>,
    /// Yaw, radians.
    pub yaw: f64,
}

impl Pose4 {
    /// The identity.
    pub fn identity() -> Self {
        Self {
            t: Vector3::zeros(),
            yaw: 0.0,
        }
    }

    /// The rotation about z.
    pub fn rotation(&self) -> Matrix3<f64> {
        rot(self.yaw)
    }

    /// Maps a point.
    pub fn apply(&self, p: &Point3<f64>) -> Point3<f64> {
        Point3::from(self.rotation() * p.coords + self.t)
    }

    /// self ∘ other.
    pub fn compose(&self, other: &Pose4) -> Pose4 {
        Pose4 {
            t: self.rotation() * other.t + self.t,
            yaw: wrap(self.yaw + other.yaw),
        }
    }

    /// Translation and yaw of an isometry (its roll and pitch are dropped).
    pub fn from_isometry(pose: &Isometry3<f64>) -> Self {
        Self {
            t: pose.translation.vector,
            yaw: crate::graph::yaw(pose),
        }
    }

    /// As an isometry.
    pub fn to_isometry(&self) -> Isometry3<f64> {
        Isometry3::new(self.t, Vector3::z() * self.yaw)
    }
}

/// Rotation by `yaw` about z.
pub fn rot(yaw: f64) -> Matrix3<f64> {
    let (s, c) = yaw.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Derivative of rot(yaw)ᵀ with respect to yaw.
pub fn drot_t(yaw: f64) -> Matrix3<f64> {
    let (s, c) = yaw.sin_cos();
    Matrix3::new(-s, c, 0.0, -c, -s, 0.0, 0.0, 0.0, 0.0)
}

/// An angle in (-π, π].
pub fn wrap(a: f64) -> f64 {
    let w = (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    if w <= -std::f64::consts::PI {
        w + std::f64::consts::TAU
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compose_matches_isometries_and_derivative_is_numeric() {
        let a = Pose4 {
            t: Vector3::new(1.0, 2.0, 3.0),
            yaw: 0.7,
        };
        let b = Pose4 {
            t: Vector3::new(-2.0, 0.5, 1.0),
            yaw: 2.9,
        };
        let ab = a.compose(&b).to_isometry();
        let iso = a.to_isometry() * b.to_isometry();
        assert!((ab.to_homogeneous() - iso.to_homogeneous()).norm() < 1e-9);
        let h = 1e-6;
        let numeric = (rot(0.4 + h).transpose() - rot(0.4 - h).transpose()) / (2.0 * h);
        assert!((numeric - drot_t(0.4)).norm() < 1e-6);
        assert!((wrap(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
    }
}
