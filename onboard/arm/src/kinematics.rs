//! The arm's kinematic chain from Denavit-Hartenberg parameters (standard convention:
//! T_i = Rz(θ_i + offset_i) · Tz(d_i) · Tx(a_i) · Rx(α_i)), forward kinematics and the
//! geometric Jacobian in the base frame.

use nalgebra::{Isometry3, Matrix6, Point3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::JOINTS;

/// One joint's DH parameters.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Dh {
    /// Link length a, m.
    pub a: f64,
    /// Link twist α, rad.
    pub alpha: f64,
    /// Link offset d, m.
    pub d: f64,
    /// Joint angle offset added to the joint position, rad.
    pub theta_offset: f64,
}

impl Dh {
    /// The joint's transform at joint position `q`.
    pub fn transform(&self, q: f64) -> Isometry3<f64> {
        let rz = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), q + self.theta_offset);
        let rx = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), self.alpha);
        let t = rz * Vector3::new(self.a, 0.0, self.d);
        Isometry3::from_parts(Translation3::from(t), rz * rx)
    }
}

/// The chain: base to tool flange, plus a fixed tool transform (the sensor and tip).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chain {
    /// DH parameters, base to flange.
    pub dh: [Dh; JOINTS],
    /// Flange to tool tip (the contact point), in the flange frame.
    pub tool: Isometry3<f64>,
}

impl Chain {
    /// A chain with the tool tip `tool_z_m` along the flange's z axis.
    pub fn new(dh: [Dh; JOINTS], tool_z_m: f64) -> Self {
        Self {
            dh,
            tool: Isometry3::translation(0.0, 0.0, tool_z_m),
        }
    }

    /// The Jaco2-like 6-DOF arm of our robot files: Kinova's classic DH table of the
    /// spherical-wrist Jaco2 (j2s6s300: D1 0.2755 m, D2 0.41 m, e2 0.0098 m, D3 + D4 0.3111 m,
    /// D5 + D6 0.2638 m; angle offsets −π/2, π/2, −π, π/2 on joints 2, 3, 5, 6), and a 5 cm
    /// tool (our sensor and probe).
    pub fn jaco2_like() -> Self {
        use core::f64::consts::{FRAC_PI_2, PI};
        let dh = |a, alpha, d, theta_offset| Dh {
            a,
            alpha,
            d,
            theta_offset,
        };
        Self::new(
            [
                dh(0.0, FRAC_PI_2, 0.2755, 0.0),
                dh(0.41, PI, 0.0, -FRAC_PI_2),
                dh(0.0, FRAC_PI_2, -0.0098, FRAC_PI_2),
                dh(0.0, FRAC_PI_2, -0.3111, 0.0),
                dh(0.0, FRAC_PI_2, 0.0, -PI),
                dh(0.0, PI, -0.2638, FRAC_PI_2),
            ],
            0.05,
        )
    }

    /// Every joint frame (frame i after joint i) and the tool frame, in the base frame.
    pub fn frames(&self, q: &[f64; JOINTS]) -> ([Isometry3<f64>; JOINTS], Isometry3<f64>) {
        let mut t = Isometry3::identity();
        let mut out = [Isometry3::identity(); JOINTS];
        for (k, (dh, qk)) in self.dh.iter().zip(q).enumerate() {
            t *= dh.transform(*qk);
            out[k] = t;
        }
        (out, t * self.tool)
    }

    /// Forward kinematics: the tool pose in the base frame.
    pub fn forward(&self, q: &[f64; JOINTS]) -> Isometry3<f64> {
        self.frames(q).1
    }

    /// The tool pose and the geometric Jacobian (rows: linear velocity of the tool tip, then
    /// angular velocity, base frame).
    pub fn jacobian(&self, q: &[f64; JOINTS]) -> (Isometry3<f64>, Matrix6<f64>) {
        let (frames, tool) = self.frames(q);
        let pe = tool.translation.vector;
        let mut j = Matrix6::zeros();
        for k in 0..JOINTS {
            // Joint k turns about the z axis of frame k-1 (the base frame for the first).
            let (z, p) = if k == 0 {
                (Vector3::z(), Vector3::zeros())
            } else {
                let f = &frames[k - 1];
                (f.rotation * Vector3::z(), f.translation.vector)
            };
            let lin = z.cross(&(pe - p));
            for r in 0..3 {
                j[(r, k)] = lin[r];
                j[(r + 3, k)] = z[r];
            }
        }
        (tool, j)
    }

    /// The tool tip's position, m.
    pub fn tip(&self, q: &[f64; JOINTS]) -> Point3<f64> {
        Point3::from(self.forward(q).translation.vector)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobian_matches_finite_differences() {
        let c = Chain::jaco2_like();
        let q = [-1.5, 1.6, 1.9, 3.0, 2.8, 0.1];
        let (_, j) = c.jacobian(&q);
        let h = 1e-6;
        for k in 0..JOINTS {
            let mut qp = q;
            qp[k] += h;
            let mut qm = q;
            qm[k] -= h;
            let d = (c.tip(&qp) - c.tip(&qm)) / (2.0 * h);
            for r in 0..3 {
                assert!((d[r] - j[(r, k)]).abs() < 1e-6, "joint {k} row {r}");
            }
            let rp = c.forward(&qp).rotation;
            let rm = c.forward(&qm).rotation;
            let w = (rp * rm.inverse()).scaled_axis() / (2.0 * h);
            for r in 0..3 {
                assert!(
                    (w[r] - j[(r + 3, k)]).abs() < 1e-5,
                    "joint {k} row {}",
                    r + 3
                );
            }
        }
    }

    #[test]
    fn zero_dh_chain_is_the_tool_offset() {
        let c = Chain::new([Dh::default(); JOINTS], 0.1);
        let p = c.tip(&[0.0; JOINTS]);
        assert!((p.z - 0.1).abs() < 1e-12 && p.x.abs() < 1e-12);
    }
}
