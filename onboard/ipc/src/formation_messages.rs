//! Messages of formation carrying: a request for a timed virtual-structure path, and the path.
//!
//! The planner (CBP-RRT, annex A) answers with the virtual structure's pose (x, y, θ) at equally
//! spaced time stamps, so the controller knows p_vs(t) and θ_vs(t) and each robot can track its
//! slot p_vs(t) + R(θ_vs(t)) d_i. Fixed capacity, `#[repr(C)]`, versioned by service name.

use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

use crate::messages::Pose2;

/// The most robots one formation request names.
pub const MAX_FORMATION_ROBOTS: usize = 8;

/// The most time-stamped states one formation plan carries (at 0.2 s steps: 409.6 s of motion).
pub const MAX_FORMATION_STATES: usize = 2048;

/// [`FormationPlan::start_ns`] of a plan whose motion starts when it reaches the loop (the
/// planner's answer; only a coordinator that shares a clock with the robots sets a time).
pub const START_ON_ARRIVAL: u64 = 0;

/// Outcome of a formation plan request.
pub mod formation_status {
    /// A timed path from start to goal.
    pub const OK: u32 = 0;
    /// The planner found no path within its node budget.
    pub const NO_PATH: u32 = 1;
    /// The request is unusable (no robots, too many, non-finite numbers, bad limits).
    pub const BAD_REQUEST: u32 = 2;
    /// Start or goal puts a robot within the clearance of an obstacle.
    pub const BLOCKED: u32 = 3;
    /// The timed path did not fit in [`super::MAX_FORMATION_STATES`].
    pub const TOO_LONG: u32 = 4;
}

/// A request for a formation motion from `start` to `goal` (controller -> formation planner).
///
/// The planner takes the obstacles from the mission it was started with; the request says
/// where, with which formation, and how fast.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, Serialize, Deserialize)]
pub struct FormationPlanRequest {
    /// Request number, increasing (0 is never used).
    pub seq: u64,
    /// Controller time of the request, ns.
    pub stamp_ns: u64,
    /// Virtual-structure start pose.
    pub start: Pose2,
    /// Virtual-structure goal pose.
    pub goal: Pose2,
    /// Largest speed of any robot's slot along the timed path, m/s.
    pub max_slot_speed_mps: f64,
    /// Acceleration of the path's speed profile at start and goal, m/s².
    pub max_slot_accel_mps2: f64,
    /// How many entries of `offsets` are in use.
    pub robots: u32,
    /// Padding.
    pub reserved: u32,
    /// Formation offsets d_i of the robots in the virtual structure's frame, m (x, y).
    pub offsets: [[f64; 2]; MAX_FORMATION_ROBOTS],
}

impl Default for FormationPlanRequest {
    fn default() -> Self {
        Self {
            seq: 0,
            stamp_ns: 0,
            start: Pose2::default(),
            goal: Pose2::default(),
            max_slot_speed_mps: 0.0,
            max_slot_accel_mps2: 0.0,
            robots: 0,
            reserved: 0,
            offsets: [[0.0; 2]; MAX_FORMATION_ROBOTS],
        }
    }
}

impl FormationPlanRequest {
    /// The offsets in use.
    pub fn formation(&self) -> &[[f64; 2]] {
        &self.offsets[..(self.robots as usize).min(MAX_FORMATION_ROBOTS)]
    }
}

/// One state of the timed virtual-structure path.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct FormationState {
    /// Time from the start of the motion, s.
    pub t_s: f64,
    /// Virtual-structure x, m.
    pub x: f64,
    /// Virtual-structure y, m.
    pub y: f64,
    /// Virtual-structure heading θ_vs, rad (continuous: not wrapped between states).
    pub theta: f64,
}

/// The timed path answering a [`FormationPlanRequest`] (formation planner -> controller).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
pub struct FormationPlan {
    /// The request this answers.
    pub request_seq: u64,
    /// Plan number from the planner, increasing.
    pub plan_seq: u64,
    /// Time between consecutive states, s (the CBP step, 0.2 s).
    pub dt_s: f64,
    /// Wall time the planner spent, s (information only).
    pub planning_time_s: f64,
    /// Controller time at which the motion starts (state 0 applies), ns; [`START_ON_ARRIVAL`]:
    /// when the first setpoint frame reaches the loop. A team that shares one mission clock
    /// (the distributed formation) starts every robot's motion at the same instant this way.
    pub start_ns: u64,
    /// [`formation_status`] code.
    pub status: u32,
    /// How many entries of `states` are in use.
    pub len: u32,
    /// The states, from the start (t = 0) to the goal.
    pub states: [FormationState; MAX_FORMATION_STATES],
}

impl Default for FormationPlan {
    fn default() -> Self {
        Self {
            request_seq: 0,
            plan_seq: 0,
            dt_s: 0.0,
            planning_time_s: 0.0,
            start_ns: START_ON_ARRIVAL,
            status: formation_status::NO_PATH,
            len: 0,
            states: [FormationState::default(); MAX_FORMATION_STATES],
        }
    }
}

impl FormationPlan {
    /// The states in use.
    pub fn path(&self) -> &[FormationState] {
        &self.states[..(self.len as usize).min(MAX_FORMATION_STATES)]
    }

    /// Duration of the motion, s (0 when empty).
    pub fn duration_s(&self) -> f64 {
        self.path().last().map_or(0.0, |s| s.t_s)
    }

    /// Whether a plan from outside the computer may reach a controller: a known status, a length
    /// within capacity, finite numbers, and for a usable plan (status OK) at least two states
    /// starting at t = 0 with increasing time stamps and a positive step.
    pub fn is_valid(&self) -> bool {
        let known = matches!(
            self.status,
            formation_status::OK
                | formation_status::NO_PATH
                | formation_status::BAD_REQUEST
                | formation_status::BLOCKED
                | formation_status::TOO_LONG
        );
        if !known || self.len as usize > MAX_FORMATION_STATES || !self.planning_time_s.is_finite() {
            return false;
        }
        if self.status != formation_status::OK {
            return true;
        }
        let states = self.path();
        states.len() >= 2
            && self.dt_s.is_finite()
            && self.dt_s > 0.0
            && states[0].t_s == 0.0
            && states.iter().all(|s| {
                s.t_s.is_finite() && s.x.is_finite() && s.y.is_finite() && s.theta.is_finite()
            })
            && states.windows(2).all(|w| w[1].t_s > w[0].t_s)
    }
}

/// One robot of a distributed formation, as its controller sees itself (robot -> the team's
/// coordinator, over the bridge): its measured position and velocity on the team's mission
/// clock, where its slot setpoint is, and whether it is braking or done.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct FormationMemberState {
    /// Controller time of the measurement, ns (the team's mission clock).
    pub stamp_ns: u64,
    /// Cycle number.
    pub cycle: u64,
    /// Measured position, m.
    pub p: [f64; 2],
    /// Measured velocity, m/s.
    pub v: [f64; 2],
    /// The slot setpoint tracked this cycle, m.
    pub setpoint: [f64; 2],
    /// Index of the setpoint frame held (0 before the motion).
    pub frame_index: u64,
    /// Safe-state reasons of the formation guard ([`crate::SafeReason`] bits); 0 when tracking.
    pub safe_state: u32,
    /// 1 once the motion has started (a frame has been taken).
    pub moving: u32,
    /// 1 once the robot rests on its final slot.
    pub complete: u32,
    /// 1 when the measurement was fresh this cycle.
    pub fresh: u32,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_are_clamped_to_capacity() {
        let mut p = FormationPlan {
            len: u32::MAX,
            ..FormationPlan::default()
        };
        assert_eq!(p.path().len(), MAX_FORMATION_STATES);
        p.len = 2;
        p.states[1].t_s = 0.2;
        assert_eq!(p.duration_s(), 0.2);
        let r = FormationPlanRequest {
            robots: 99,
            ..FormationPlanRequest::default()
        };
        assert_eq!(r.formation().len(), MAX_FORMATION_ROBOTS);
    }

    fn straight(n: usize) -> FormationPlan {
        let mut p = FormationPlan {
            status: formation_status::OK,
            len: n as u32,
            dt_s: 0.2,
            ..FormationPlan::default()
        };
        for (i, s) in p.states[..n].iter_mut().enumerate() {
            *s = FormationState {
                t_s: 0.2 * i as f64,
                x: 0.1 * i as f64,
                y: 0.0,
                theta: 0.0,
            };
        }
        p
    }

    #[test]
    fn plans_from_outside_are_checked() {
        assert!(straight(10).is_valid());
        // An answer without a path is valid (the controller reports the failure).
        assert!(FormationPlan::default().is_valid());
        let bad: [fn(&mut FormationPlan); 7] = [
            |p| p.status = 99,
            |p| p.len = MAX_FORMATION_STATES as u32 + 1,
            |p| p.len = 1,
            |p| p.dt_s = 0.0,
            |p| p.states[3].x = f64::NAN,
            |p| p.states[4].t_s = p.states[3].t_s,
            |p| p.states[0].t_s = 0.1,
        ];
        for (i, f) in bad.iter().enumerate() {
            let mut p = straight(10);
            f(&mut p);
            assert!(!p.is_valid(), "case {i} passed");
        }
        // The start time is the coordinator's: any value is valid.
        let mut p = straight(10);
        p.start_ns = u64::MAX;
        assert!(p.is_valid());
    }

    #[test]
    fn layouts_are_multiples_of_eight_bytes() {
        assert_eq!(std::mem::size_of::<FormationState>(), 32);
        assert_eq!(std::mem::size_of::<FormationPlanRequest>() % 8, 0);
        assert_eq!(
            std::mem::size_of::<FormationPlan>(),
            48 + 32 * MAX_FORMATION_STATES
        );
        assert_eq!(std::mem::size_of::<FormationMemberState>() % 8, 0);
    }
}

crate::messages::bounded_serde!(FormationPlan, FormationPlanRepr,
    states: [FormationState; MAX_FORMATION_STATES],
    request_seq: u64, plan_seq: u64, dt_s: f64, planning_time_s: f64, start_ns: u64, status: u32);
