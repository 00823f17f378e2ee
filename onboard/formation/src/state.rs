//! The virtual-structure state q = [p_vs, θ_vs, p_1 … p_M] of annex A §III-B and helpers on it.

use crate::geom::{Point, Pose, rotate};
use serde::{Deserialize, Serialize};

/// Index of θ_vs in q.
pub const THETA: usize = 2;

/// Index of robot `i`'s x coordinate in q.
pub const fn robot_index(i: usize) -> usize {
    3 + 2 * i
}

/// Length of q for `m` robots (3 + 2M, annex A §III-B).
pub const fn state_len(m: usize) -> usize {
    3 + 2 * m
}

/// Number of robots in a state vector of length `n`.
pub const fn robot_count(n: usize) -> usize {
    n.saturating_sub(3) / 2
}

/// One formation state: the virtual structure's pose and every robot's position.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// q = [x_vs, y_vs, θ_vs, x_1, y_1, …, x_M, y_M] (m, m, rad, m …).
    pub q: Vec<f64>,
}

impl State {
    /// Wraps a raw q vector.
    pub fn from_q(q: Vec<f64>) -> Self {
        Self { q }
    }

    /// The state with every robot exactly at its slot p_vs + R(θ) d_i.
    pub fn in_formation(pose: Pose, formation: &[Point]) -> Self {
        let mut q = vec![0.0; state_len(formation.len())];
        write_in_formation(&mut q, pose, formation);
        Self { q }
    }

    /// The virtual structure's pose.
    pub fn pose(&self) -> Pose {
        pose_of(&self.q)
    }

    /// Number of robots.
    pub fn robots(&self) -> usize {
        robot_count(self.q.len())
    }

    /// Position of robot `i`, or `None` when there is no such robot.
    pub fn robot(&self, i: usize) -> Option<[f64; 2]> {
        let k = robot_index(i);
        Some([*self.q.get(k)?, *self.q.get(k + 1)?])
    }
}

/// The virtual-structure pose held in q (q must have at least 3 entries).
pub(crate) fn pose_of(q: &[f64]) -> Pose {
    Pose::new(q[0], q[1], q[THETA])
}

/// Robot `i`'s position in q.
pub(crate) fn robot_of(q: &[f64], i: usize) -> [f64; 2] {
    let k = robot_index(i);
    [q[k], q[k + 1]]
}

/// Slot of robot `i` for a virtual-structure pose: p_vs + R(θ) d_i (annex A eq. 15).
pub fn slot(pose: &Pose, d: &Point) -> [f64; 2] {
    let r = rotate(pose.theta, d.xy());
    [pose.x + r[0], pose.y + r[1]]
}

/// Writes into q the pose and the robots exactly at their slots; q has length 3 + 2M.
pub(crate) fn write_in_formation(q: &mut [f64], pose: Pose, formation: &[Point]) {
    q[0] = pose.x;
    q[1] = pose.y;
    q[THETA] = pose.theta;
    for (i, d) in formation.iter().enumerate() {
        let s = slot(&pose, d);
        let k = robot_index(i);
        q[k] = s[0];
        q[k + 1] = s[1];
    }
}

/// Formation error e_i = p_i − p_vs − R(θ) d_i of robot `i` (annex A eq. 15, before squaring).
pub(crate) fn formation_error(q: &[f64], formation: &[Point], i: usize) -> [f64; 2] {
    let s = slot(&pose_of(q), &formation[i]);
    let p = robot_of(q, i);
    [p[0] - s[0], p[1] - s[1]]
}

/// Largest ‖e_i‖ over the robots, m.
pub(crate) fn max_formation_error(q: &[f64], formation: &[Point]) -> f64 {
    (0..formation.len())
        .map(|i| {
            let e = formation_error(q, formation, i);
            e[0].hypot(e[1])
        })
        .fold(0.0, f64::max)
}
