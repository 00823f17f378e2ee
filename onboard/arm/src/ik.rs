//! One damped-least-squares differential IK step (Wampler; Buss's survey, eq. 11):
//! Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e, with e the tool's position and orientation error, then the
//! joint velocity limits (the whole step scaled, so the direction is kept) and the joint
//! position limits. 6×6 static matrices, no allocation.

use nalgebra::{Isometry3, Matrix6, Vector6};

use crate::JOINTS;
use crate::kinematics::Chain;

/// Joint limits.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct JointLimits {
    /// Lowest joint position, rad.
    pub min_rad: [f64; JOINTS],
    /// Highest joint position, rad.
    pub max_rad: [f64; JOINTS],
    /// Largest joint speed, rad/s.
    pub max_velocity_radps: [f64; JOINTS],
}

/// What an IK step did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IkStep {
    /// The new joint positions.
    pub q: [f64; JOINTS],
    /// Norm of the position error before the step, m.
    pub position_error_m: f64,
    /// Norm of the orientation error before the step, rad.
    pub orientation_error_rad: f64,
    /// The velocity limits scaled the step down.
    pub velocity_limited: bool,
    /// A position limit clamped a joint.
    pub position_limited: bool,
    /// The damped system could not be solved (non-finite input): `q` is unchanged.
    pub failed: bool,
}

/// The 6-vector error of `target` against `current` (position, then the rotation vector).
pub fn pose_error(current: &Isometry3<f64>, target: &Isometry3<f64>) -> Vector6<f64> {
    let dp = target.translation.vector - current.translation.vector;
    let dr = (target.rotation * current.rotation.inverse()).scaled_axis();
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

/// One DLS step from `q` towards `target` within `dt` seconds.
pub fn dls_step(
    chain: &Chain,
    q: &[f64; JOINTS],
    target: &Isometry3<f64>,
    damping: f64,
    limits: &JointLimits,
    dt: f64,
) -> IkStep {
    let (tool, j) = chain.jacobian(q);
    let e = pose_error(&tool, target);
    let mut out = IkStep {
        q: *q,
        position_error_m: e.fixed_rows::<3>(0).norm(),
        orientation_error_rad: e.fixed_rows::<3>(3).norm(),
        velocity_limited: false,
        position_limited: false,
        failed: false,
    };
    let a = j * j.transpose() + Matrix6::identity() * (damping * damping);
    let Some(chol) = a.cholesky() else {
        out.failed = true;
        return out;
    };
    let dq = j.transpose() * chol.solve(&e);
    if !dq.iter().all(|x| x.is_finite()) {
        out.failed = true;
        return out;
    }
    let mut scale: f64 = 1.0;
    for k in 0..JOINTS {
        let max = limits.max_velocity_radps[k] * dt;
        if dq[k].abs() > max {
            scale = scale.min(max / dq[k].abs());
        }
    }
    out.velocity_limited = scale < 1.0;
    for k in 0..JOINTS {
        let v = q[k] + dq[k] * scale;
        let c = v.clamp(limits.min_rad[k], limits.max_rad[k]);
        out.position_limited |= c != v;
        out.q[k] = c;
    }
    out
}

/// Iterates DLS steps until the tool is within `tol_m` and `tol_rad` of `target` (start-up
/// only: a bounded number of steps, no time limit per step).
pub fn solve(
    chain: &Chain,
    q0: &[f64; JOINTS],
    target: &Isometry3<f64>,
    limits: &JointLimits,
    tol_m: f64,
    tol_rad: f64,
) -> Option<[f64; JOINTS]> {
    let mut q = *q0;
    let free = JointLimits {
        max_velocity_radps: [1e9; JOINTS],
        ..*limits
    };
    for _ in 0..500 {
        let s = dls_step(chain, &q, target, 0.01, &free, 1.0);
        if s.failed {
            return None;
        }
        if s.position_error_m < tol_m && s.orientation_error_rad < tol_rad {
            return Some(q);
        }
        q = s.q;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> JointLimits {
        JointLimits {
            min_rad: [-10.0; JOINTS],
            max_rad: [10.0; JOINTS],
            max_velocity_radps: [1.0; JOINTS],
        }
    }

    #[test]
    fn converges_to_a_reachable_pose() {
        let c = Chain::jaco2_like();
        let q_true = [-1.5, 1.4, 1.7, 3.1, 2.8, 0.0];
        let target = c.forward(&q_true);
        let q0 = [
            -1.5512,
            1.6712,
            1.9713,
            core::f64::consts::PI,
            2.8415,
            -0.0196,
        ];
        let q = solve(&c, &q0, &target, &limits(), 1e-6, 1e-6).expect("converges");
        let e = pose_error(&c.forward(&q), &target);
        assert!(e.norm() < 1e-5);
    }

    #[test]
    fn velocity_limit_scales_the_whole_step() {
        let c = Chain::jaco2_like();
        let q0 = [
            -1.5512,
            1.6712,
            1.9713,
            core::f64::consts::PI,
            2.8415,
            -0.0196,
        ];
        let far = c.forward(&[-1.0, 2.0, 2.5, 2.5, 2.0, 0.5]);
        let s = dls_step(&c, &q0, &far, 0.05, &limits(), 0.004);
        assert!(s.velocity_limited);
        for (a, b) in s.q.iter().zip(&q0) {
            assert!((a - b).abs() <= 0.004 + 1e-12);
        }
    }

    #[test]
    fn position_limits_clamp() {
        let c = Chain::jaco2_like();
        let mut l = limits();
        let q0 = [
            -1.5512,
            1.6712,
            1.9713,
            core::f64::consts::PI,
            2.8415,
            -0.0196,
        ];
        l.min_rad = q0;
        l.max_rad = q0;
        let s = dls_step(&c, &q0, &c.forward(&[0.5; JOINTS]), 0.05, &l, 1.0);
        assert_eq!(s.q, q0);
        assert!(s.position_limited);
    }
}
