//! Jerk-limited setpoints from a timed formation plan, made with Ruckig (the thread that runs
//! this beside the loop: [`super::feed`]).
//!
//! # Why a thread, and not Ruckig in the cycle
//!
//! The crates.io `ruckig` 0.19 bindings (the official C++ library behind `cxx`) copy every
//! vector across the language boundary: measured with the counting allocator
//! (`tests/no_alloc.rs`), `Ruckig::update` allocates 3 times per call on the Rust side,
//! `OutputParameter::pass_to_input` 12 times, and `Trajectory::at_time` 3 times — and the C++
//! side of `at_time` builds three more `std::vector`s through `operator new`, which a Rust
//! counting allocator does not even see. So neither online updates nor sampling a precomputed
//! trajectory may happen inside a cycle (DESIGN.md: no heap after start-up).
//!
//! The plan is open-loop: the slots' motion depends only on the plan, not on where the robots
//! are (the trackers in the loop close the loop on position and velocity). So a trajectory thread
//! can compute the setpoints ahead of time and stream them: it receives the plan, runs Ruckig
//! segment by segment, samples each segment at the control period and pushes one fixed-size
//! [`SetpointFrame`] per period into a `heapless::spsc` queue. The loop pops one frame per
//! cycle: a copy, no allocation, no lock, no system call but the wake-up of the producer
//! (`unpark`, a futex wake). The thread stays at most [`FEED_CAPACITY`] periods ahead and
//! parks when the queue is full.
//!
//! # The segments
//!
//! Robot i's slot at knot k (the plan's states, 0.2 s apart) is s_ik = p_vs,k + R(θ_vs,k) d_i.
//! Each 0.2 s segment is one Ruckig `calculate` over 2M + 1 degrees of freedom: x and y of
//! every robot, and a clock. The clock runs from t_k to t_k+1 with its velocity pinned at its
//! limit of 1 s/s, so its time-optimal duration is exactly the knot spacing; with
//! `Synchronization::Time` every robot then arrives at its next knot state (position s_i,k+1,
//! central-difference velocity and acceleration) at the same instant, exactly on the plan's
//! schedule whenever the limits allow it. When they do not (a sharp corner), Ruckig stretches the
//! whole segment, all robots together, so the formation keeps its shape and falls behind the
//! schedule instead; the lag is reported (`schedule_lag_s` of the frames).

use ipc::FormationPlan;
use ruckig::{InputParameter, Ruckig, Synchronization, Trajectory};

use super::{MAX_ROBOTS, Setpoint, SetpointFrame};

/// Limits of each robot's setpoints (per axis, as Ruckig takes them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SetpointLimits {
    /// Speed, m/s.
    pub max_velocity_mps: f64,
    /// Acceleration, m/s².
    pub max_acceleration_mps2: f64,
    /// Jerk, m/s³.
    pub max_jerk_mps3: f64,
}

/// The virtual-structure knots of the accepted plan (for metrics and pictures outside the loop).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TimedPath {
    /// Knot times, s from the start of the motion.
    pub t_s: Vec<f64>,
    /// Virtual-structure poses (x, y, θ) at the knots.
    pub poses: Vec<[f64; 3]>,
}

impl TimedPath {
    /// The plan's states, θ unwrapped so that interpolation never turns the long way.
    pub fn from_plan(plan: &FormationPlan) -> Self {
        let mut p = Self::default();
        let mut last_theta: Option<f64> = None;
        for s in plan.path() {
            let theta = match last_theta {
                Some(prev) => prev + hal::angle::wrap(s.theta - prev),
                None => s.theta,
            };
            last_theta = Some(theta);
            p.t_s.push(s.t_s);
            p.poses.push([s.x, s.y, theta]);
        }
        p
    }

    /// Duration, s.
    pub fn duration_s(&self) -> f64 {
        self.t_s.last().copied().unwrap_or(0.0)
    }

    /// The virtual-structure pose at `t` (linear between knots, held after the end).
    pub fn pose_at(&self, t: f64) -> Option<[f64; 3]> {
        let n = self.t_s.len();
        let (first, last) = (self.poses.first()?, self.poses.last()?);
        if t <= self.t_s[0] {
            return Some(*first);
        }
        if t >= self.t_s[n - 1] {
            return Some(*last);
        }
        let k = self.t_s.partition_point(|&tk| tk <= t).clamp(1, n - 1);
        let (t0, t1) = (self.t_s[k - 1], self.t_s[k]);
        let u = if t1 > t0 { (t - t0) / (t1 - t0) } else { 1.0 };
        let (a, b) = (self.poses[k - 1], self.poses[k]);
        Some([
            a[0] + u * (b[0] - a[0]),
            a[1] + u * (b[1] - a[1]),
            a[2] + u * (b[2] - a[2]),
        ])
    }

    /// Robot `d`'s slot p_vs(t) + R(θ_vs(t)) d at `t`.
    pub fn slot_at(&self, t: f64, d: [f64; 2]) -> Option<[f64; 2]> {
        self.pose_at(t).map(|p| slot(p, d))
    }
}

/// p_vs + R(θ) d.
pub fn slot(pose: [f64; 3], d: [f64; 2]) -> [f64; 2] {
    let (s, c) = pose[2].sin_cos();
    [pose[0] + c * d[0] - s * d[1], pose[1] + s * d[0] + c * d[1]]
}

/// The knot states every robot's trajectory passes through: position, velocity, acceleration.
#[derive(Debug, Clone, PartialEq)]
pub struct Knots {
    /// Knot times, s.
    pub t_s: Vec<f64>,
    /// Per knot, per robot.
    pub states: Vec<Vec<Setpoint>>,
}

/// Slot states at the knots: central differences for velocity and acceleration (zero at both
/// ends: the formation starts and stops at rest), clamped within `limits` so that Ruckig's
/// targets are always admissible.
pub fn knots(path: &TimedPath, offsets: &[[f64; 2]], limits: &SetpointLimits) -> Knots {
    let n = path.t_s.len();
    let pos: Vec<Vec<[f64; 2]>> = path
        .poses
        .iter()
        .map(|&p| offsets.iter().map(|&d| slot(p, d)).collect())
        .collect();
    // Keep headroom below the limits: the tracker needs some to catch up after disturbances.
    let (vmax, amax) = (
        0.95 * limits.max_velocity_mps,
        0.5 * limits.max_acceleration_mps2,
    );
    let mut states = Vec::with_capacity(n);
    for k in 0..n {
        let row = (0..offsets.len())
            .map(|i| {
                let p = pos[k][i];
                if k == 0 || k + 1 >= n {
                    return Setpoint {
                        p,
                        ..Setpoint::default()
                    };
                }
                let (a, b) = (pos[k - 1][i], pos[k + 1][i]);
                let (h0, h1) = (path.t_s[k] - path.t_s[k - 1], path.t_s[k + 1] - path.t_s[k]);
                let mut v = [0.0; 2];
                let mut acc = [0.0; 2];
                for ax in 0..2 {
                    v[ax] = ((b[ax] - a[ax]) / (h0 + h1)).clamp(-vmax, vmax);
                    let d1 = (b[ax] - p[ax]) / h1;
                    let d0 = (p[ax] - a[ax]) / h0;
                    acc[ax] = (2.0 * (d1 - d0) / (h0 + h1)).clamp(-amax, amax);
                }
                Setpoint { p, v, a: acc }
            })
            .collect();
        states.push(row);
    }
    Knots {
        t_s: path.t_s.clone(),
        states,
    }
}

/// Runs Ruckig over the knots and calls `emit` with one frame per control period, in order.
/// `emit` returns false to stop early. Errors name the segment and Ruckig's result.
pub fn generate(
    knots: &Knots,
    period_s: f64,
    limits: &SetpointLimits,
    mut emit: impl FnMut(SetpointFrame) -> bool,
) -> Result<u64, String> {
    let m = knots.states.first().map_or(0, Vec::len).min(MAX_ROBOTS);
    let dofs = 2 * m + 1;
    let clock = 2 * m;
    let mut otg = Ruckig::new_direct_and_offline(dofs);
    let mut traj = Trajectory::new_direct(dofs);
    let mut input = InputParameter::new(dofs);
    input.synchronization = Synchronization::Time;
    input.max_velocity = vec![limits.max_velocity_mps; dofs];
    input.max_acceleration = vec![limits.max_acceleration_mps2; dofs];
    input.max_jerk = vec![limits.max_jerk_mps3; dofs];
    // The clock: 1 s of plan time per second at its velocity limit, and limits high enough that
    // it can slow down and catch up again within any stretched segment.
    input.max_velocity[clock] = 1.0;
    input.max_acceleration[clock] = 1e3;
    input.max_jerk[clock] = 1e5;
    let mut frame_index = 0u64;
    let mut seg_start = 0.0; // trajectory time at which this segment starts, s
    let mut lag = 0.0;
    let to_frame = |index: u64, pos: &[f64], vel: &[f64], acc: &[f64], t: f64, last: bool| {
        let mut f = SetpointFrame {
            index,
            path_time_s: pos[clock],
            schedule_lag_s: t - pos[clock],
            last,
            ..SetpointFrame::default()
        };
        for (i, s) in f.setpoints.iter_mut().take(m).enumerate() {
            *s = Setpoint {
                p: [pos[2 * i], pos[2 * i + 1]],
                v: [vel[2 * i], vel[2 * i + 1]],
                a: [acc[2 * i], acc[2 * i + 1]],
            };
        }
        f
    };
    for k in 0..knots.t_s.len().saturating_sub(1) {
        let (from, to) = (&knots.states[k], &knots.states[k + 1]);
        for i in 0..m {
            for ax in 0..2 {
                let d = 2 * i + ax;
                input.current_position[d] = from[i].p[ax];
                input.current_velocity[d] = from[i].v[ax];
                input.current_acceleration[d] = from[i].a[ax];
                input.target_position[d] = to[i].p[ax];
                input.target_velocity[d] = to[i].v[ax];
                input.target_acceleration[d] = to[i].a[ax];
            }
        }
        input.current_position[clock] = knots.t_s[k];
        input.target_position[clock] = knots.t_s[k + 1];
        input.current_velocity[clock] = 1.0;
        input.target_velocity[clock] = 1.0;
        // Behind the schedule, the clock may run up to 10 % fast until the lag is made up.
        let span = knots.t_s[k + 1] - knots.t_s[k];
        input.max_velocity[clock] = 1.0 + (lag / span).clamp(0.0, 0.1);
        input.current_acceleration[clock] = 0.0;
        input.target_acceleration[clock] = 0.0;
        let r = otg.calculate(&mut input, &mut traj);
        if !matches!(r, ruckig::Result::Working | ruckig::Result::Finished) {
            return Err(format!(
                "Ruckig failed on segment {k} ({:.2} s to {:.2} s of the plan): {r:?}",
                knots.t_s[k],
                knots.t_s[k + 1]
            ));
        }
        let duration = traj.get_duration();
        if duration > knots.t_s[k + 1] - knots.t_s[k] + 1e-9 {
            log::debug!("segment {k} stretched to {duration:.4} s");
        }
        let seg_end = seg_start + duration;
        lag = (lag + duration - span).max(0.0);
        // Every frame whose time falls within this segment.
        loop {
            let t = frame_index as f64 * period_s;
            if t >= seg_end - 1e-12 {
                break;
            }
            let (p, v, a) = traj.at_time(t - seg_start);
            if !emit(to_frame(frame_index, &p, &v, &a, t, false)) {
                return Ok(frame_index);
            }
            frame_index += 1;
        }
        seg_start = seg_end;
    }
    // The final state, at rest, flagged as the last frame.
    let end = knots.states.last().map(|r| r.as_slice()).unwrap_or(&[]);
    let mut f = SetpointFrame {
        index: frame_index,
        path_time_s: knots.t_s.last().copied().unwrap_or(0.0),
        schedule_lag_s: lag,
        last: true,
        ..SetpointFrame::default()
    };
    for (s, e) in f.setpoints.iter_mut().zip(end) {
        *s = Setpoint {
            p: e.p,
            ..Setpoint::default()
        };
    }
    emit(f);
    Ok(frame_index + 1)
}
