//! Hybrid force/position control near a target (annex D §V-A: the arm touches with a set
//! normal force; annex E §III-D: pushing along the approach vector while the position is held
//! orthogonal to it), as a position-controlled arm does it: an admittance law on the
//! approach axis and position control on the two orthogonal axes, one DLS IK step per cycle.
//!
//! With `a` the approach vector (unit, base frame, pointing into the surface), s = p·a the
//! tool tip's position along it and f the normal force (the surface pushes back along −a):
//! - approach: s* advances at `approach_speed_mps` until f exceeds `contact_n`;
//! - contact: ṡ* = (f_set − f) / (K̂ τ), with K̂ the stiffness estimated online
//!   ([`crate::stiffness`]): the force follows f_set with the time constant τ whatever the
//!   surface, as long as K̂ tracks K;
//! - orthogonal: the tip's set point stays on the line through the target along `a`;
//! - orientation: held at the approach orientation (tool z along `a`).
//!
//! No contact `overtravel_m` beyond the target: the approach gives up and holds.
//!
//! Safe state ([`HybridController::hold`]): stop pushing (back off along −a by the force's
//! share of the estimated stiffness plus `retract_m`) and hold there.

use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::JOINTS;
use crate::ik::{JointLimits, dls_step};
use crate::kinematics::Chain;
use crate::stiffness::StiffnessEstimator;

/// The controller's set-up.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HybridConfig {
    /// Approach vector, base frame (normalised at start).
    pub approach: [f64; 3],
    /// The point to touch, base frame, m.
    pub target: [f64; 3],
    /// Set normal force, N.
    pub force_n: f64,
    /// Normal force that means contact, N.
    pub contact_n: f64,
    /// Approach speed along `approach`, m/s.
    pub approach_speed_mps: f64,
    /// Closed-loop time constant of the force, s.
    pub time_constant_s: f64,
    /// Stiffness the estimate starts from, N/m.
    pub stiffness_prior_npm: f64,
    /// Bounds of the estimate, N/m.
    pub stiffness_min_npm: f64,
    /// Bounds of the estimate, N/m.
    pub stiffness_max_npm: f64,
    /// Largest speed of the set point along `approach` in contact, m/s.
    pub max_force_speed_mps: f64,
    /// Extra back-off in the safe state, m.
    pub retract_m: f64,
    /// DLS damping λ.
    pub damping: f64,
    /// No contact this far beyond the target: the approach gives up and holds, m.
    pub overtravel_m: f64,
}

/// Where the controller is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Phase {
    /// Not started.
    #[default]
    Idle,
    /// Moving along the approach vector towards the surface.
    Approach,
    /// In contact, regulating the normal force.
    Force,
    /// Safe state: backed off and holding.
    Hold,
}

/// One cycle's result.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct HybridOutput {
    /// Joint position targets, rad.
    pub q_cmd: [f64; JOINTS],
    /// Phase after the step.
    pub phase: Phase,
    /// Measured normal force, N.
    pub normal_force_n: f64,
    /// Measured tip position along the approach, m.
    pub s_m: f64,
    /// Set point along the approach, m.
    pub s_cmd_m: f64,
    /// Measured tip distance from the approach line through the target, m.
    pub orthogonal_error_m: f64,
    /// Stiffness estimate, N/m.
    pub stiffness_npm: f64,
    /// The IK step was limited or failed.
    pub ik_limited: bool,
}

/// The controller.
#[derive(Debug, Clone, Copy)]
pub struct HybridController {
    cfg: HybridConfig,
    chain: Chain,
    limits: JointLimits,
    a: Vector3<f64>,
    line: Vector3<f64>,
    rot: UnitQuaternion<f64>,
    phase: Phase,
    s_cmd: f64,
    q_cmd: [f64; JOINTS],
    est: StiffnessEstimator,
}

/// The orientation whose z axis is `a` (x chosen orthogonal to it, deterministically).
pub fn approach_orientation(a: &Vector3<f64>) -> UnitQuaternion<f64> {
    let z = a.normalize();
    let helper = if z.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let y = z.cross(&helper).normalize();
    let x = y.cross(&z);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_basis_unchecked(&[x, y, z]))
}

impl HybridController {
    /// A controller for `chain` within `limits`.
    pub fn new(cfg: HybridConfig, chain: Chain, limits: JointLimits) -> Self {
        let a = Vector3::from(cfg.approach);
        let a = if a.norm() > 0.0 {
            a.normalize()
        } else {
            -Vector3::z()
        };
        let t = Vector3::from(cfg.target);
        Self {
            line: t - a * t.dot(&a),
            rot: approach_orientation(&a),
            a,
            phase: Phase::Idle,
            s_cmd: 0.0,
            q_cmd: [0.0; JOINTS],
            est: StiffnessEstimator::new(
                cfg.stiffness_prior_npm,
                cfg.stiffness_min_npm,
                cfg.stiffness_max_npm,
                0.98,
            ),
            cfg,
            chain,
            limits,
        }
    }

    /// The pose at distance `s` along the approach line (standoff poses, the target).
    pub fn pose_at(&self, s: f64) -> Isometry3<f64> {
        Isometry3::from_parts(Translation3::from(self.line + self.a * s), self.rot)
    }

    /// The target's position along the approach, m.
    pub fn target_s(&self) -> f64 {
        Vector3::from(self.cfg.target).dot(&self.a)
    }

    /// The phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// Starts the approach from where the arm is (`q`: measured joints).
    pub fn start(&mut self, q: &[f64; JOINTS]) {
        self.s_cmd = self.chain.tip(q).coords.dot(&self.a);
        self.q_cmd = *q;
        self.est.reset();
        self.phase = Phase::Approach;
    }

    /// The normal force from the sensor's force in the tool frame, at joints `q`.
    pub fn normal_force(&self, q: &[f64; JOINTS], force_tool: &[f64; 3]) -> f64 {
        let r = self.chain.forward(q).rotation;
        -(r * Vector3::from(*force_tool)).dot(&self.a)
    }

    fn measure(&self, q: &[f64; JOINTS], out: &mut HybridOutput) {
        let p = self.chain.tip(q).coords;
        let s = p.dot(&self.a);
        out.s_m = s;
        out.orthogonal_error_m = (p - self.a * s - self.line).norm();
    }

    /// One cycle of `dt` s: measured joints `q`, the sensor's force in the tool frame (`None`
    /// when it cannot be trusted: the controller then holds).
    pub fn step(
        &mut self,
        q: &[f64; JOINTS],
        force_tool: Option<&[f64; 3]>,
        dt: f64,
    ) -> HybridOutput {
        let mut out = HybridOutput::default();
        self.measure(q, &mut out);
        match (self.phase, force_tool) {
            (Phase::Idle, _) => self.start(q),
            (Phase::Approach | Phase::Force, None) => return self.hold(q, dt),
            (Phase::Approach, Some(f)) => {
                let fnorm = self.normal_force(q, f);
                out.normal_force_n = fnorm;
                if fnorm > self.cfg.contact_n {
                    // The set point jumps back to where the tip is: the lead the drives needed
                    // to follow the approach would otherwise push on.
                    self.s_cmd = out.s_m;
                    self.phase = Phase::Force;
                    self.est.add(out.s_m, fnorm);
                } else if self.s_cmd > self.target_s() + self.cfg.overtravel_m {
                    // Nothing where the surface should be: stop rather than reach on.
                    return self.hold(q, dt);
                } else {
                    self.s_cmd += self.cfg.approach_speed_mps * dt;
                }
            }
            (Phase::Force, Some(f)) => {
                let fnorm = self.normal_force(q, f);
                out.normal_force_n = fnorm;
                if fnorm > 0.5 * self.cfg.contact_n {
                    self.est.add(out.s_m, fnorm);
                }
                let k = self.est.estimate();
                let v = ((self.cfg.force_n - fnorm) / (k * self.cfg.time_constant_s))
                    .clamp(-self.cfg.max_force_speed_mps, self.cfg.max_force_speed_mps);
                self.s_cmd += v * dt;
            }
            (Phase::Hold, f) => {
                if let Some(f) = f {
                    out.normal_force_n = self.normal_force(q, f);
                }
            }
        }
        self.track(&mut out, dt);
        out
    }

    fn track(&mut self, out: &mut HybridOutput, dt: f64) {
        let target = self.pose_at(self.s_cmd);
        let s = dls_step(
            &self.chain,
            &self.q_cmd,
            &target,
            self.cfg.damping,
            &self.limits,
            dt,
        );
        if !s.failed {
            self.q_cmd = s.q;
        }
        out.ik_limited = s.failed || s.velocity_limited || s.position_limited;
        out.q_cmd = self.q_cmd;
        out.phase = self.phase;
        out.s_cmd_m = self.s_cmd;
        out.stiffness_npm = self.est.estimate();
    }

    /// Enters (or stays in) the safe state: backs off along −a once and holds there.
    pub fn hold(&mut self, q: &[f64; JOINTS], dt: f64) -> HybridOutput {
        let mut out = HybridOutput::default();
        self.measure(q, &mut out);
        if self.phase != Phase::Hold {
            let back = if self.phase == Phase::Force {
                self.cfg.force_n / self.est.estimate()
            } else {
                0.0
            };
            self.s_cmd = out.s_m.min(self.s_cmd) - back - self.cfg.retract_m;
            self.phase = Phase::Hold;
        }
        self.track(&mut out, dt);
        out
    }

    /// Leaves the safe state: a new approach from where the arm is commanded to be.
    pub fn resume(&mut self) {
        let q = self.q_cmd;
        self.start(&q);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ctrl() -> (HybridController, [f64; JOINTS]) {
        let c = Chain::jaco2_like();
        let q = [
            -1.5512,
            1.3813,
            1.6992,
            core::f64::consts::PI,
            2.8237,
            -0.0196,
        ];
        let tip = c.tip(&q);
        let cfg = HybridConfig {
            approach: [0.0, 0.0, -1.0],
            target: [tip.x, tip.y, tip.z - 0.03],
            force_n: 5.0,
            contact_n: 0.5,
            approach_speed_mps: 0.01,
            time_constant_s: 0.04,
            stiffness_prior_npm: 3000.0,
            stiffness_min_npm: 100.0,
            stiffness_max_npm: 1e5,
            max_force_speed_mps: 0.05,
            retract_m: 0.005,
            damping: 0.02,
            overtravel_m: 0.03,
        };
        let lim = JointLimits {
            min_rad: [-7.0; JOINTS],
            max_rad: [7.0; JOINTS],
            max_velocity_radps: [1.0; JOINTS],
        };
        (HybridController::new(cfg, c, lim), q)
    }

    /// A perfect arm (the joints are where they are commanded) on a 2000 N/m plane, the sensor
    /// in the tool frame: the force settles at the set point along the approach.
    #[test]
    fn settles_at_the_set_force_on_an_ideal_arm() {
        let (mut h, mut q) = ctrl();
        let plane_z = h.pose_at(h.target_s()).translation.vector.z;
        h.start(&q);
        let mut f_last = 0.0;
        for _ in 0..2000 {
            let t = h.chain.forward(&q);
            let depth = (plane_z - t.translation.vector.z).max(0.0);
            let f_world = Vector3::new(0.0, 0.0, 2000.0 * depth);
            let f_tool = t.rotation.inverse() * f_world;
            let o = h.step(&q, Some(&[f_tool.x, f_tool.y, f_tool.z]), 0.005);
            q = o.q_cmd;
            f_last = o.normal_force_n;
        }
        assert_eq!(h.phase(), Phase::Force);
        assert!((f_last - 5.0).abs() < 0.01, "{f_last}");
        assert!(
            (h.est.estimate() - 2000.0).abs() < 100.0,
            "{}",
            h.est.estimate()
        );
    }

    #[test]
    fn gives_up_without_a_surface_and_holds_without_a_sensor() {
        let (mut h, mut q) = ctrl();
        h.start(&q);
        for _ in 0..2000 {
            q = h.step(&q, Some(&[0.0; 3]), 0.005).q_cmd;
        }
        assert_eq!(h.phase(), Phase::Hold);
        assert!(h.s_cmd <= h.target_s() + 0.03 + 1e-9);
        let (mut h, q) = ctrl();
        h.start(&q);
        assert_eq!(h.step(&q, None, 0.005).phase, Phase::Hold);
    }
}
