//! Timing of a virtual-structure path: a speed profile that keeps every slot within a speed and
//! acceleration bound, resampled at the CBP step.
//!
//! CBP-RRT returns the motion as states at most one CBP step (0.2 s at the QP's speed bounds)
//! apart, but the tree's linear connections and the goal approach have no common clock, so a
//! controller could not tell where the virtual structure should be when. [`time_path`] gives the
//! path that clock: a speed profile along the path that keeps every robot's slot
//! p_vs + R(θ_vs) d_i at or below the requested slot speed, accelerates and brakes at the
//! requested rate from and to rest, and slows down for corners (slot direction changes) so that
//! the lateral acceleration stays within the same rate; then the timed path is resampled at
//! 0.2 s steps. A follower reads p_vs(t), θ_vs(t) off it.

use crate::geom::Pose;

/// Spacing of the timed path's states, s (annex A §IV: the CBP step).
pub const TIMED_STEP_S: f64 = 0.2;

/// One state of a timed virtual-structure path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedPose {
    /// Time from the start of the motion, s.
    pub t_s: f64,
    /// The virtual structure's pose (θ continuous: not wrapped between states).
    pub pose: Pose,
}

/// Where the slot with offset `d` is when the virtual structure is at (x, y, θ):
/// p_vs + R(θ) d (annex A eq. 15).
fn slot(x: f64, y: f64, theta: f64, d: &[f64; 2]) -> [f64; 2] {
    let (s, c) = theta.sin_cos();
    [x + c * d[0] - s * d[1], y + s * d[0] + c * d[1]]
}

/// Times a virtual-structure path (see the module documentation) and resamples it every
/// `step_s`; θ comes out unwrapped. Empty when `poses` is.
pub fn time_path(
    poses: &[Pose],
    offsets: &[[f64; 2]],
    max_slot_speed: f64,
    max_slot_accel: f64,
    step_s: f64,
) -> Vec<TimedPose> {
    // Unwrapped poses without repeated points.
    let mut knots: Vec<[f64; 3]> = Vec::with_capacity(poses.len());
    for p in poses {
        let theta = match knots.last() {
            Some(prev) => prev[2] + hal::angle::wrap(p.theta - prev[2]),
            None => p.theta,
        };
        let k = [p.x, p.y, theta];
        if knots.last().is_none_or(|prev| {
            (k[0] - prev[0]).abs() + (k[1] - prev[1]).abs() + (k[2] - prev[2]).abs() > 1e-9
        }) {
            knots.push(k);
        }
    }
    let Some(&first) = knots.first() else {
        return Vec::new();
    };
    let slot_pos: Vec<Vec<[f64; 2]>> = knots
        .iter()
        .map(|k| offsets.iter().map(|d| slot(k[0], k[1], k[2], d)).collect())
        .collect();
    let n = knots.len();
    // Segment length: the farthest any slot moves (so no slot exceeds the speed bound).
    let seg: Vec<f64> = (0..n.saturating_sub(1))
        .map(|k| {
            slot_pos[k]
                .iter()
                .zip(&slot_pos[k + 1])
                .map(|(a, b)| (b[0] - a[0]).hypot(b[1] - a[1]))
                .fold(0.0, f64::max)
                .max(1e-9)
        })
        .collect();
    let mut v = vec![max_slot_speed; n];
    v[0] = 0.0;
    v[n - 1] = 0.0;
    for k in 1..n.saturating_sub(1) {
        // Corner: a slot turning by φ over about the mean segment length L has the lateral
        // acceleration v² φ / L; keep it within the rate.
        let l = 0.5 * (seg[k - 1] + seg[k]);
        let (before, here, after) = (&slot_pos[k - 1], &slot_pos[k], &slot_pos[k + 1]);
        for ((a, b), c) in before.iter().zip(here).zip(after) {
            let (u, w) = ([b[0] - a[0], b[1] - a[1]], [c[0] - b[0], c[1] - b[1]]);
            let (nu, nw) = (u[0].hypot(u[1]), w[0].hypot(w[1]));
            if nu > 1e-6 && nw > 1e-6 {
                let cos = ((u[0] * w[0] + u[1] * w[1]) / (nu * nw)).clamp(-1.0, 1.0);
                let phi = cos.acos();
                if phi > 1e-6 {
                    v[k] = v[k].min((max_slot_accel * l / phi).sqrt());
                }
            }
        }
    }
    for k in 0..n - 1 {
        v[k + 1] = v[k + 1].min((v[k] * v[k] + 2.0 * max_slot_accel * seg[k]).sqrt());
    }
    for k in (0..n - 1).rev() {
        v[k] = v[k].min((v[k + 1] * v[k + 1] + 2.0 * max_slot_accel * seg[k]).sqrt());
    }
    // Knot times: speed changes linearly in time over each segment.
    let mut tau = vec![0.0; n];
    for k in 0..n - 1 {
        tau[k + 1] = tau[k] + 2.0 * seg[k] / (v[k] + v[k + 1]).max(1e-9);
    }
    let total = tau[n - 1];
    let steps = (total / step_s - 1e-9).ceil().max(0.0) as usize;
    let mut out = Vec::with_capacity(steps + 1);
    let mut k = 0;
    for j in 0..=steps {
        let t = (j as f64 * step_s).min(total);
        while k + 2 < n && tau[k + 1] <= t {
            k += 1;
        }
        let pose = if n == 1 {
            first
        } else {
            let dt = (tau[k + 1] - tau[k]).max(1e-12);
            let s = (t - tau[k]).clamp(0.0, dt);
            let accel = (v[k + 1] - v[k]) / dt;
            let u = ((v[k] * s + 0.5 * accel * s * s) / seg[k]).clamp(0.0, 1.0);
            let (a, b) = (knots[k], knots[k + 1]);
            [
                a[0] + u * (b[0] - a[0]),
                a[1] + u * (b[1] - a[1]),
                a[2] + u * (b[2] - a[2]),
            ]
        };
        out.push(TimedPose {
            t_s: j as f64 * step_s,
            pose: Pose::new(pose[0], pose[1], pose[2]),
        });
    }
    out
}

/// The largest speed of any slot between consecutive timed states, m/s.
pub fn max_slot_speed(states: &[TimedPose], offsets: &[[f64; 2]]) -> f64 {
    let at = |s: &TimedPose, d: &[f64; 2]| slot(s.pose.x, s.pose.y, s.pose.theta, d);
    states
        .windows(2)
        .flat_map(|w| {
            offsets.iter().map(move |d| {
                let (a, b) = (at(&w[0], d), at(&w[1], d));
                (b[0] - a[0]).hypot(b[1] - a[1]) / (w[1].t_s - w[0].t_s).max(1e-9)
            })
        })
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn offsets() -> Vec<[f64; 2]> {
        vec![[0.0, 0.0], [1.0, 1.0], [-1.0, -1.0]]
    }

    fn slot_of(s: &TimedPose, d: [f64; 2]) -> [f64; 2] {
        slot(s.pose.x, s.pose.y, s.pose.theta, &d)
    }

    #[test]
    fn timed_path_respects_slot_speed_and_accelerates_from_rest() {
        // A straight 10 m line in 0.1 m steps, then a quarter turn in place.
        let mut poses: Vec<Pose> = (0..=100)
            .map(|k| Pose::new(0.1 * k as f64, 0.0, 0.0))
            .collect();
        poses.extend((1..=20).map(|k| Pose::new(10.0, 0.0, 0.0785 * k as f64)));
        let t = time_path(&poses, &offsets(), 0.5, 0.2, 0.2);
        assert!(t.len() > 2);
        for w in t.windows(2) {
            assert!((w[1].t_s - w[0].t_s - 0.2).abs() < 1e-12);
            for d in offsets() {
                let (a, b) = (slot_of(&w[0], d), slot_of(&w[1], d));
                let speed = (b[0] - a[0]).hypot(b[1] - a[1]) / 0.2;
                // (Segments are timed by their chord; a turning slot's arc is a hair longer.)
                assert!(speed <= 0.5 * 1.001, "slot speed {speed} at {}", w[0].t_s);
            }
        }
        assert!(max_slot_speed(&t, &offsets()) <= 0.5 * 1.001);
        let (first, last) = (t[0].pose, t[t.len() - 1]);
        assert_eq!((first.x, first.y, first.theta), (0.0, 0.0, 0.0));
        assert!((last.pose.x - 10.0).abs() < 1e-9 && (last.pose.theta - 1.57).abs() < 1e-9);
        // From rest at 0.2 m/s²: 0.1 m after 1 s.
        assert!((t[5].pose.x - 0.1).abs() < 1e-6, "{}", t[5].pose.x);
        // The straight part alone takes at least its length at the speed bound.
        assert!(last.t_s > 10.0 / 0.5);
    }

    #[test]
    fn corners_slow_the_slots_down() {
        let corner: Vec<Pose> = (0..=40)
            .map(|k| {
                let s = 0.1 * k as f64;
                if s <= 2.0 {
                    Pose::new(s, 0.0, 0.0)
                } else {
                    Pose::new(2.0, s - 2.0, 0.0)
                }
            })
            .collect();
        let t = time_path(&corner, &[[0.0, 0.0]], 0.5, 0.2, 0.2);
        let speed_near_corner = t
            .windows(2)
            .filter(|w| (w[0].pose.x - 2.0).abs() < 0.05 && w[0].pose.y.abs() < 0.05)
            .map(|w| (w[1].pose.x - w[0].pose.x).hypot(w[1].pose.y - w[0].pose.y) / 0.2)
            .fold(f64::INFINITY, f64::min);
        // v ≤ sqrt(a L / φ) = sqrt(0.2 · 0.1 / (π/2)) ≈ 0.11 m/s at the corner.
        assert!(speed_near_corner < 0.2, "{speed_near_corner}");
        assert!(time_path(&[], &[[0.0, 0.0]], 0.5, 0.2, 0.2).is_empty());
    }
}
