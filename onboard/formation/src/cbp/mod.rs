//! Constraint-based programming (annex A §II-B, §III-B): one QP per time step moves the
//! formation toward a target while keeping its shape and its clearance.

mod functions;
mod qp;
mod run;

pub use qp::{CbpWorkspace, QpError, Step, cbp_step};
pub(crate) use run::run_cbp_flat;
pub use run::{CbpFailure, CbpRun, CbpStop, run_cbp};

use serde::{Deserialize, Serialize};

/// Speed limits of the formation, which bound u_vs and ω_vs in the QP.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpeedLimits {
    /// Largest virtual-structure speed ‖u_vs‖, m/s.
    pub v_max: f64,
    /// Largest virtual-structure turn rate |ω_vs|, rad/s.
    pub omega_max: f64,
}

impl Default for SpeedLimits {
    fn default() -> Self {
        // Chosen by this project's brief (the reference gives none): 0.5 m/s and 0.5 rad/s,
        // a walking pace for ground robots carrying an object together.
        Self {
            v_max: 0.5,
            omega_max: 0.5,
        }
    }
}

/// How the formation equalities f_Bi = 0 enter the QP.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum FormationConstraint {
    /// Annex A eq. 18 as written: one scalar equality ḟ_Bi = −k f_Bi per robot. Its gradient
    /// vanishes when the robot is exactly in its slot, so the row then says 0 = 0 and the robot
    /// only follows after an error has built up; each robot's speed is capped explicitly.
    Squared,
    /// The two components of the eq. 15 residual e_i = p_i − p_vs − R(θ)d_i with ė_i = −k e_i.
    /// This implies eq. 18 with gain 2k (ḟ_Bi = 2 e_iᵀė_i = −2k f_Bi) but never degenerates,
    /// so the robots move rigidly with the virtual structure. The default.
    Components,
}

/// Parameters of the CBP controller; the defaults are annex A §IV where it gives a number.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CbpConfig {
    /// Time step of the controller and of collision checks, s (annex A §IV: 0.2 s).
    pub dt: f64,
    /// Motion time allowed per SELECT_INPUT, s (annex A §IV: 5 s).
    pub horizon_s: f64,
    /// Formation speed limits.
    pub limits: SpeedLimits,
    /// Gain k_i of the formation equalities, 1/s.
    pub k_formation: f64,
    /// Gain k_i of the obstacle inequalities, 1/s.
    pub k_obstacle: f64,
    /// Weight of u_vs in Q, s.
    pub q_vs: f64,
    /// Weight of ω_vs in Q, s.
    pub q_theta: f64,
    /// Weight of each robot velocity u_i in Q, s.
    pub q_robot: f64,
    /// Extra radius added to r_k + clearance inside the QP, m, so solver tolerances never put a
    /// robot below the clearance.
    pub safety_margin: f64,
    /// How f_Bi enters the QP.
    pub formation: FormationConstraint,
    /// The target counts as reached within this (x, y, θ) distance (annex A §IV: 0.01).
    pub reach_tolerance: f64,
    /// A run stops as stalled when the virtual structure moved less than `stall_motion` in the
    /// metric over the last `stall_window` steps.
    pub stall_window: usize,
    /// See `stall_window`.
    pub stall_motion: f64,
    /// A run that moved the virtual structure less than this in the metric fails as no progress.
    pub min_progress: f64,
    /// Whether only obstacles that can matter enter the QP (see [`cbp_step`]); off puts every
    /// obstacle in, which gives the same input at a higher cost (for tests and comparisons).
    pub range_rule: bool,
}

impl Default for CbpConfig {
    fn default() -> Self {
        let dt = 0.2;
        Self {
            dt,
            horizon_s: 5.0,
            limits: SpeedLimits::default(),
            // k = 1/dt: the Euler step then removes a formation error in one step (deadbeat).
            k_formation: 1.0 / dt,
            // k = 1/dt is the largest gain for which the discrete step is provably safe: f_Cik
            // is convex in p_i, so f(p + dt u) ≥ f + dt ḟ ≥ (1 − k dt) f ≥ 0.
            k_obstacle: 1.0 / dt,
            // Q_vs = dt·I makes the unconstrained optimum u = −(p_vs − p_goal)/dt, a step that
            // lands on the target when the speed limit allows; the robots weigh 10× less so
            // that following the formation hardly bends the virtual structure's motion.
            q_vs: dt,
            q_theta: dt,
            q_robot: 0.1 * dt,
            // 1 mm, chosen: far above the 1e-8 solver tolerance, far below any clearance.
            safety_margin: 1e-3,
            formation: FormationConstraint::Components,
            reach_tolerance: 0.01,
            // Chosen: 1 s (5 steps) with less than 1 mm of motion means the formation is
            // pressed against obstacles in a local minimum; more steps would only burn QPs.
            stall_window: 5,
            stall_motion: 1e-3,
            // Chosen equal to the goal tolerance: a node closer than that to its parent adds
            // nothing to the tree.
            min_progress: 0.01,
            range_rule: true,
        }
    }
}

impl CbpConfig {
    /// Number of steps in one horizon.
    pub fn steps(&self) -> usize {
        (self.horizon_s / self.dt - 1e-9).ceil().max(0.0) as usize
    }

    /// Checks the parameters; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("dt", self.dt),
            ("horizon_s", self.horizon_s),
            ("limits.v_max", self.limits.v_max),
            ("limits.omega_max", self.limits.omega_max),
            ("k_formation", self.k_formation),
            ("k_obstacle", self.k_obstacle),
            ("q_vs", self.q_vs),
            ("q_theta", self.q_theta),
            ("q_robot", self.q_robot),
            ("reach_tolerance", self.reach_tolerance),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("cbp.{name} must be finite and > 0, got {v}"));
            }
        }
        for (name, v) in [
            ("safety_margin", self.safety_margin),
            ("stall_motion", self.stall_motion),
            ("min_progress", self.min_progress),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("cbp.{name} must be finite and >= 0, got {v}"));
            }
        }
        if self.k_obstacle * self.dt > 1.0 + 1e-12 {
            return Err(format!(
                "cbp.k_obstacle * dt = {} > 1: the discrete step is then not guaranteed to keep clearance",
                self.k_obstacle * self.dt
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
