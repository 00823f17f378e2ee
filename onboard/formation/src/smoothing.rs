//! Post-processing of a planned virtual-structure path: shortcuts, rounded corners and smoothing
//! in time, each checked against the world's clearance.
//!
//! RRT paths zig-zag between their random nodes and turn sharply where the tree's connections
//! meet; a follower would have to stop at every corner. [`shortcut`] drops the detours,
//! [`round_corners`] rounds what is left, and after [`crate::timing::time_path`] has timed it,
//! [`smooth`] bounds the slots' acceleration and jerk with moving averages in time.

use crate::geom::Pose;
use crate::timing::{TIMED_STEP_S, TimedPose};
use crate::world::World;

/// Width of each of the three moving averages that smooth the timed path, s. Three passes
/// make a cubic B-spline kernel, so the slots' acceleration and jerk stay bounded through
/// corners and speed changes: what lets Ruckig pass every 0.2 s state on time.
pub const SMOOTH_WINDOW_S: f64 = 1.0;

/// Extra clearance the planner and the shortcut keep, m, so that smoothing has room to round
/// corners.
pub const SHORTCUT_MARGIN_M: f64 = 0.15;

/// Slot motion between two poses, m: the centre's distance plus the farthest slot's arc.
fn motion_length(reach: f64, a: &Pose, b: &Pose) -> f64 {
    (b.x - a.x).hypot(b.y - a.y) + reach * (b.theta - a.theta).abs()
}

/// The pose at fraction `u` of the straight (x, y, θ) motion from `a` to `b`.
fn between(a: &Pose, b: &Pose, u: f64) -> Pose {
    Pose::new(
        a.x + u * (b.x - a.x),
        a.y + u * (b.y - a.y),
        a.theta + u * (b.theta - a.theta),
    )
}

/// The distance of the farthest slot from the virtual structure's centre, m.
fn reach(world: &World) -> f64 {
    world.formation.iter().map(|d| d.norm()).fold(0.0, f64::max)
}

/// Whether the formation, rigid in its slots, keeps the world's clearance along the straight
/// (x, y, θ) motion from `a` to `b` (checked every 2 cm of slot motion, a step we chose).
pub fn motion_free(world: &World, a: &Pose, b: &Pose) -> bool {
    let n = (motion_length(reach(world), a, b) / 0.02).ceil().max(1.0) as usize;
    (0..=n).all(|j| {
        world
            .collision_at(&between(a, b, j as f64 / n as f64))
            .is_none()
    })
}

/// Shortcuts the planner's path: from each kept state, jump to the farthest later state that
/// the rigid formation reaches in a straight, collision-free motion (θ unwrapped). RRT paths
/// zig-zag between their random nodes; the shortcut keeps the clearance and drops the detours.
pub fn shortcut(world: &World, poses: &[Pose]) -> Vec<Pose> {
    let mut unwrapped: Vec<Pose> = Vec::with_capacity(poses.len());
    for p in poses {
        let theta = match unwrapped.last() {
            Some(q) => q.theta + hal::angle::wrap(p.theta - q.theta),
            None => p.theta,
        };
        unwrapped.push(Pose::new(p.x, p.y, theta));
    }
    let Some(&first) = unwrapped.first() else {
        return Vec::new();
    };
    let mut out = vec![first];
    let mut i = 0;
    while i + 1 < unwrapped.len() {
        let mut j = unwrapped.len() - 1;
        while j > i + 1 && !motion_free(world, &unwrapped[i], &unwrapped[j]) {
            j -= 1;
        }
        out.push(unwrapped[j]);
        i = j;
    }
    out
}

/// Rounds the corners of a shortcut path: densified to about `spacing_m` of slot motion, then
/// three moving averages over `samples` states (start and goal fixed); `None` when the rounded
/// path would break the clearance.
pub fn round_corners(
    world: &World,
    path: &[Pose],
    spacing_m: f64,
    samples: usize,
) -> Option<Vec<Pose>> {
    let reach = reach(world);
    let mut dense: Vec<Pose> = Vec::new();
    for w in path.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        let n = (motion_length(reach, a, b) / spacing_m).ceil().max(1.0) as usize;
        dense.extend((0..n).map(|j| between(a, b, j as f64 / n as f64)));
    }
    dense.extend(path.last().copied());
    let half = samples / 2;
    if half == 0 || dense.len() < 3 {
        return Some(dense);
    }
    let n = dense.len();
    for _ in 0..3 {
        let prev = dense.clone();
        for (k, out) in dense.iter_mut().enumerate().take(n - 1).skip(1) {
            // A window that shrinks toward the ends keeps start and goal where they are.
            let h = half.min(k).min(n - 1 - k);
            let w = &prev[k - h..=k + h];
            let m = w.len() as f64;
            *out = Pose::new(
                w.iter().map(|p| p.x).sum::<f64>() / m,
                w.iter().map(|p| p.y).sum::<f64>() / m,
                w.iter().map(|p| p.theta).sum::<f64>() / m,
            );
        }
    }
    dense
        .windows(2)
        .all(|w| motion_free(world, &w[0], &w[1]))
        .then_some(dense)
}

/// Smooths timed states ([`TIMED_STEP_S`] apart) with three moving averages of `window_s`
/// (start and end held at rest), keeping the time stamps; `None` when the smoothed motion would
/// break the clearance.
pub fn smooth(world: &World, timed: &[TimedPose], window_s: f64) -> Option<Vec<TimedPose>> {
    let half = ((window_s / TIMED_STEP_S) / 2.0).round() as usize;
    if half == 0 || timed.len() < 3 {
        return Some(timed.to_vec());
    }
    let pad = 3 * half;
    let (first, last) = (timed[0].pose, timed[timed.len() - 1].pose);
    // Rest before the start and after the goal: the filter then starts and stops smoothly.
    let mut seq: Vec<[f64; 3]> = std::iter::repeat_n([first.x, first.y, first.theta], pad)
        .chain(timed.iter().map(|s| [s.pose.x, s.pose.y, s.pose.theta]))
        .chain(std::iter::repeat_n([last.x, last.y, last.theta], pad))
        .collect();
    for _ in 0..3 {
        let n = seq.len();
        let mut next = seq.clone();
        for (k, out) in next.iter_mut().enumerate() {
            let (lo, hi) = (k.saturating_sub(half), (k + half).min(n - 1));
            let mut acc = [0.0; 3];
            for q in &seq[lo..=hi] {
                for ax in 0..3 {
                    acc[ax] += q[ax];
                }
            }
            let w = (hi - lo + 1) as f64;
            *out = [acc[0] / w, acc[1] / w, acc[2] / w];
        }
        seq = next;
    }
    // The smoothed motion settles after the original end: keep states until it has.
    let mut end = pad + timed.len();
    while end < seq.len() {
        let q = seq[end - 1];
        if (q[0] - last.x).abs() + (q[1] - last.y).abs() + (q[2] - last.theta).abs() < 1e-6 {
            break;
        }
        end += 1;
    }
    let out: Vec<TimedPose> = seq[pad..end]
        .iter()
        .enumerate()
        .map(|(k, q)| TimedPose {
            t_s: k as f64 * TIMED_STEP_S,
            pose: Pose::new(q[0], q[1], q[2]),
        })
        .collect();
    let free = out
        .windows(2)
        .all(|w| motion_free(world, &w[0].pose, &w[1].pose));
    free.then_some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Point;
    use crate::timing::time_path;
    use crate::world::Obstacle;

    /// Two robots side by side, one obstacle on the straight line from start to goal.
    fn world() -> World {
        World {
            obstacles: vec![Obstacle {
                x: 5.0,
                y: 0.0,
                r: 0.5,
            }],
            start: Pose::new(0.0, 0.0, 0.0),
            goal: Pose::new(10.0, 0.0, 0.0),
            formation: vec![Point::new(0.0, 0.5), Point::new(0.0, -0.5)],
            clearance: 0.3,
        }
    }

    /// Around the obstacle through (5, 2.5), in a zig-zag of 0.5 m steps.
    fn detour() -> Vec<Pose> {
        let mut p: Vec<Pose> = (0..=10)
            .map(|k| Pose::new(0.5 * k as f64, 0.5 * (k % 2) as f64 + 0.25 * k as f64, 0.0))
            .collect();
        p.extend((1..=10).map(|k| {
            Pose::new(
                5.0 + 0.5 * k as f64,
                0.5 * (k % 2) as f64 + 2.5 - 0.25 * k as f64,
                0.0,
            )
        }));
        p
    }

    #[test]
    fn shortcuts_drop_the_zig_zag_but_keep_the_clearance() {
        let w = world();
        let path = detour();
        assert!(path.windows(2).all(|s| motion_free(&w, &s[0], &s[1])));
        let short = shortcut(&w, &path);
        assert!(short.len() < path.len() / 2, "{} states", short.len());
        assert_eq!(short.first(), path.first());
        assert_eq!(short.last(), path.last());
        assert!(short.windows(2).all(|s| motion_free(&w, &s[0], &s[1])));
        // Straight through the obstacle is not free.
        assert!(!motion_free(&w, &w.start, &w.goal));
        assert!(shortcut(&w, &[]).is_empty());
    }

    #[test]
    fn rounding_and_smoothing_keep_the_ends_and_the_clearance() {
        let w = world();
        let short = shortcut(&w, &detour());
        let rounded = round_corners(&w, &short, 0.1, 9).expect("room to round");
        assert_eq!(rounded.first(), short.first());
        assert_eq!(rounded.last(), short.last());
        let timed = time_path(&rounded, &[[0.0, 0.5], [0.0, -0.5]], 0.5, 0.2, TIMED_STEP_S);
        let smoothed = smooth(&w, &timed, SMOOTH_WINDOW_S).expect("room to smooth");
        // The filter reaches ahead: the first state is a few cm from the start, not on it.
        let (a, b) = (smoothed[0], smoothed[smoothed.len() - 1]);
        assert!(a.t_s == 0.0 && a.pose.x.hypot(a.pose.y) < 0.05, "{a:?}");
        assert!(
            (b.pose.x - 10.0).abs() < 1e-6 && b.pose.y.abs() < 1e-6,
            "{b:?}"
        );
        assert!(
            smoothed
                .windows(2)
                .all(|s| (s[1].t_s - s[0].t_s - TIMED_STEP_S).abs() < 1e-12)
        );
        // A motion that breaks the clearance is refused.
        let tight = World {
            clearance: 2.0,
            ..w.clone()
        };
        assert_eq!(smooth(&tight, &timed, SMOOTH_WINDOW_S), None);
    }
}
