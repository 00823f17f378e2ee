//! `onboard formation-planner MISSION --ns NS` (hidden; started by `onboard sim` for a
//! `formation_carry` mission): serves formation plan requests over iceoryx2 with CBP-RRT
//! (annex A) on the mission's obstacles, and answers liveness pings.
//!
//! CBP-RRT returns the motion as states at most one CBP step (0.2 s at the QP's speed bounds)
//! apart, but the tree's linear connections and the goal approach have no common clock, so the
//! controller could not tell where the virtual structure should be when. The planner therefore
//! times the path before sending it ([`time_path`]): a speed profile along the path that keeps
//! every robot's slot p_vs + R(θ_vs) d_i at or below the requested slot speed, accelerates and
//! brakes at the requested rate from and to rest, and slows down for corners (slot direction
//! changes) so that the lateral acceleration stays within the same rate; then the timed path is
//! resampled at 0.2 s steps. The controller reads p_vs(t), θ_vs(t) off it.

use std::path::Path;
use std::process::ExitCode;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use formation::{Method, PlanConfig, Pose, Variant, World};
use ipc::node::{publisher, subscriber};
use ipc::{
    FormationPlan, FormationPlanRequest, FormationState, MAX_FORMATION_STATES, Ping, Pong,
    formation_status, services,
};
use settings::formation::{FormationMethod, FormationMission, FormationVariant};

use crate::error::CliError;
use crate::{paths, signals};

/// Spacing of the timed path's states, s (annex A §IV: the CBP step).
pub const TIMED_STEP_S: f64 = 0.2;

/// Width of each of the three moving averages that smooth the timed path, s. Three passes
/// make a cubic B-spline kernel, so the slots' acceleration and jerk stay bounded through
/// corners and speed changes: what lets Ruckig pass every 0.2 s state on time.
pub const SMOOTH_WINDOW_S: f64 = 1.0;

/// Extra clearance the planner and the shortcut keep, m, so that smoothing has room to round
/// corners.
pub const SHORTCUT_MARGIN_M: f64 = 0.15;

/// Idle poll period.
const IDLE_SLEEP: Duration = Duration::from_micros(100);

/// The formation planning problem of a mission: obstacles from `world.circles` or the
/// section's world file, start and goal from the mission.
pub fn mission_world(
    mission_path: &Path,
    mission: &settings::MissionConfig,
    f: &FormationMission,
) -> Result<World, CliError> {
    let obstacles = match &f.world_file {
        Some(file) => {
            let p = Path::new(file);
            let p = if p.is_absolute() {
                p.to_path_buf()
            } else {
                mission_path.parent().unwrap_or(Path::new(".")).join(p)
            };
            World::load(&p)
                .map_err(|e| CliError::Usage(format!("formation.world_file: {e}")))?
                .obstacles
        }
        None => mission
            .world
            .circles
            .iter()
            .map(|c| formation::Obstacle {
                x: c.x,
                y: c.y,
                r: c.r,
            })
            .collect(),
    };
    let goal = mission
        .goals
        .first()
        .ok_or_else(|| CliError::Usage("the mission has no goal".into()))?;
    let world = World {
        obstacles,
        start: Pose::new(mission.start.x, mission.start.y, mission.start.yaw),
        goal: Pose::new(goal.x, goal.y, f.goal_yaw_rad),
        formation: f
            .offsets
            .iter()
            .map(|d| formation::Point::new(d[0], d[1]))
            .collect(),
        clearance: f.clearance_m,
    };
    world.validate().map_err(|e| {
        CliError::Usage(format!(
            "{}: key `formation`: the formation cannot plan here: {e}",
            mission_path.display()
        ))
    })?;
    Ok(world)
}

/// The planner configuration of a `[formation]` section.
pub fn plan_config(f: &FormationMission) -> PlanConfig {
    let p = &f.planner;
    let mut cfg = PlanConfig {
        method: match p.method {
            FormationMethod::Cbp => Method::Cbp,
            FormationMethod::Li => Method::Li,
        },
        variant: match p.variant {
            FormationVariant::Rrt => Variant::Rrt,
            FormationVariant::Birrt => Variant::BiRrt,
            FormationVariant::Rrtstar => Variant::RrtStar,
        },
        seed: p.seed,
        max_nodes: p.max_nodes,
        keep_tree: false,
        ..PlanConfig::default()
    };
    cfg.cbp.limits.v_max = p.vs_max_speed_mps;
    cfg.cbp.limits.omega_max = p.vs_max_turn_radps;
    cfg
}

/// Times a virtual-structure path (see the module documentation) and resamples it every
/// `step_s`; θ comes out unwrapped. Empty when `poses` is.
pub fn time_path(
    poses: &[Pose],
    offsets: &[[f64; 2]],
    max_slot_speed: f64,
    max_slot_accel: f64,
    step_s: f64,
) -> Vec<FormationState> {
    // Unwrapped poses without repeated points.
    let mut knots: Vec<[f64; 3]> = Vec::with_capacity(poses.len());
    for p in poses {
        let theta = match knots.last() {
            Some(prev) => prev[2] + formation::geom::wrap_angle(p.theta - prev[2]),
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
    let slots = |k: &[f64; 3]| -> Vec<[f64; 2]> {
        let (s, c) = k[2].sin_cos();
        offsets
            .iter()
            .map(|d| [k[0] + c * d[0] - s * d[1], k[1] + s * d[0] + c * d[1]])
            .collect()
    };
    let slot_pos: Vec<Vec<[f64; 2]>> = knots.iter().map(slots).collect();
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
        out.push(FormationState {
            t_s: j as f64 * step_s,
            x: pose[0],
            y: pose[1],
            theta: pose[2],
        });
    }
    out
}

/// Whether the formation, rigid in its slots, keeps the world's clearance along the straight
/// (x, y, θ) motion from `a` to `b` (checked every 2 cm of slot motion).
fn motion_free(world: &World, a: &Pose, b: &Pose) -> bool {
    let reach = world.formation.iter().map(|d| d.norm()).fold(0.0, f64::max);
    let dist = (b.x - a.x).hypot(b.y - a.y) + reach * (b.theta - a.theta).abs();
    let n = (dist / 0.02).ceil().max(1.0) as usize;
    (0..=n).all(|j| {
        let u = j as f64 / n as f64;
        let p = Pose::new(
            a.x + u * (b.x - a.x),
            a.y + u * (b.y - a.y),
            a.theta + u * (b.theta - a.theta),
        );
        world.collision_at(&p).is_none()
    })
}

/// Shortcuts the planner's path: from each kept state, jump to the farthest later state that
/// the rigid formation reaches in a straight, collision-free motion (θ unwrapped). RRT paths
/// zig-zag between their random nodes; the shortcut keeps the clearance and drops the detours.
pub fn shortcut(world: &World, poses: &[Pose]) -> Vec<Pose> {
    let mut unwrapped: Vec<Pose> = Vec::with_capacity(poses.len());
    for p in poses {
        let theta = match unwrapped.last() {
            Some(q) => q.theta + formation::geom::wrap_angle(p.theta - q.theta),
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
    let reach = world.formation.iter().map(|d| d.norm()).fold(0.0, f64::max);
    let mut dense: Vec<Pose> = Vec::new();
    for w in path.windows(2) {
        let (a, b) = (w[0], w[1]);
        let dist = (b.x - a.x).hypot(b.y - a.y) + reach * (b.theta - a.theta).abs();
        let n = (dist / spacing_m).ceil().max(1.0) as usize;
        for j in 0..n {
            let u = j as f64 / n as f64;
            dense.push(Pose::new(
                a.x + u * (b.x - a.x),
                a.y + u * (b.y - a.y),
                a.theta + u * (b.theta - a.theta),
            ));
        }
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

/// Smooths the timed states with three moving averages of `window_s` (start and end held at
/// rest), keeping the time stamps; `None` when the smoothed motion would break the clearance.
pub fn smooth(
    world: &World,
    timed: &[FormationState],
    window_s: f64,
) -> Option<Vec<FormationState>> {
    let half = ((window_s / TIMED_STEP_S) / 2.0).round() as usize;
    if half == 0 || timed.len() < 3 {
        return Some(timed.to_vec());
    }
    let pad = 3 * half;
    let (first, last) = (timed[0], timed[timed.len() - 1]);
    // Rest before the start and after the goal: the filter then starts and stops smoothly.
    let mut seq: Vec<[f64; 3]> = std::iter::repeat_n([first.x, first.y, first.theta], pad)
        .chain(timed.iter().map(|s| [s.x, s.y, s.theta]))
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
    let out: Vec<FormationState> = seq[pad..end]
        .iter()
        .enumerate()
        .map(|(k, q)| FormationState {
            t_s: k as f64 * TIMED_STEP_S,
            x: q[0],
            y: q[1],
            theta: q[2],
        })
        .collect();
    let free = out.windows(2).all(|w| {
        motion_free(
            world,
            &Pose::new(w[0].x, w[0].y, w[0].theta),
            &Pose::new(w[1].x, w[1].y, w[1].theta),
        )
    });
    free.then_some(out)
}

/// The largest speed of any slot between consecutive timed states, m/s.
pub fn max_slot_speed(states: &[FormationState], offsets: &[[f64; 2]]) -> f64 {
    let slot = |s: &FormationState, d: &[f64; 2]| {
        let (sn, c) = s.theta.sin_cos();
        [s.x + c * d[0] - sn * d[1], s.y + sn * d[0] + c * d[1]]
    };
    states
        .windows(2)
        .flat_map(|w| {
            offsets.iter().map(move |d| {
                let (a, b) = (slot(&w[0], d), slot(&w[1], d));
                (b[0] - a[0]).hypot(b[1] - a[1]) / (w[1].t_s - w[0].t_s).max(1e-9)
            })
        })
        .fold(0.0, f64::max)
}

/// Answers one request: CBP-RRT on `base`'s obstacles from the request's start to its goal,
/// timed.
pub fn answer(
    base: &World,
    cfg: &PlanConfig,
    req: &FormationPlanRequest,
    plan_seq: u64,
) -> Box<FormationPlan> {
    let started = Instant::now();
    let mut plan = Box::new(FormationPlan {
        request_seq: req.seq,
        plan_seq,
        dt_s: TIMED_STEP_S,
        ..FormationPlan::default()
    });
    let offsets = req.formation();
    let finite = [
        req.start.x,
        req.start.y,
        req.start.yaw,
        req.goal.x,
        req.goal.y,
        req.goal.yaw,
    ]
    .iter()
    .chain(offsets.iter().flatten())
    .all(|v| v.is_finite());
    if offsets.is_empty()
        || !finite
        || !(req.max_slot_speed_mps > 0.0 && req.max_slot_accel_mps2 > 0.0)
    {
        plan.status = formation_status::BAD_REQUEST;
        return plan;
    }
    let world = World {
        start: Pose::new(req.start.x, req.start.y, req.start.yaw),
        goal: Pose::new(req.goal.x, req.goal.y, req.goal.yaw),
        formation: offsets
            .iter()
            .map(|d| formation::Point::new(d[0], d[1]))
            .collect(),
        ..base.clone()
    };
    if let Err(e) = world.validate() {
        log::warn!("formation request {}: {e}", req.seq);
        plan.status = formation_status::BLOCKED;
        return plan;
    }
    // Plan, shortcut and round with a margin over the clearance: CBP and shortcuts hug the
    // obstacles they pass, and the smoothing below needs room to cut corners. The smoothed
    // motion is then checked against the clearance itself.
    let roomy = World {
        clearance: world.clearance + SHORTCUT_MARGIN_M,
        ..world.clone()
    };
    // (Without the margin when start or goal leave no room for it.)
    let roomy = if roomy.validate().is_ok() {
        roomy
    } else {
        world.clone()
    };
    let result = match formation::plan(&roomy, cfg) {
        Ok(r) => r,
        Err(e) => {
            log::warn!("formation request {}: {e}", req.seq);
            plan.status = formation_status::BAD_REQUEST;
            return plan;
        }
    };
    if !result.success {
        log::warn!(
            "formation request {}: no path in {} nodes",
            req.seq,
            result.nodes
        );
        plan.status = formation_status::NO_PATH;
        return plan;
    }
    let poses: Vec<Pose> = result.path.iter().map(|s| s.pose()).collect();
    let short = shortcut(&roomy, &poses);
    log::info!(
        "formation request {}: {} states, {} after shortcutting",
        req.seq,
        poses.len(),
        short.len()
    );
    for p in &short {
        log::debug!("  shortcut pose {:.2} {:.2} {:.3}", p.x, p.y, p.theta);
    }
    // Round the corners as much as the clearance allows (a sharp corner would make the slots
    // stop there).
    let rounded = [15, 9, 5]
        .iter()
        .find_map(|&k| round_corners(&roomy, &short, 0.1, k))
        .unwrap_or(short);
    // Time it, then smooth it in time so that the slots' acceleration and jerk stay bounded
    // (what lets Ruckig pass every 0.2 s state on time). Smoothing cuts corners a little; where
    // that would break the clearance, slower motion cuts them less.
    let mut chosen = None;
    'search: for window in [SMOOTH_WINDOW_S, 0.6, 0.4] {
        for factor in [1.0, 0.7, 0.5, 0.35] {
            let timed = time_path(
                &rounded,
                offsets,
                factor * req.max_slot_speed_mps,
                req.max_slot_accel_mps2,
                TIMED_STEP_S,
            );
            // Accepted when it keeps the clearance and, measured on the states actually sent,
            // the slot speed bound of the request.
            if let Some(s) = smooth(&world, &timed, window)
                .filter(|s| max_slot_speed(s, offsets) <= 1.02 * req.max_slot_speed_mps)
            {
                log::info!(
                    "formation request {}: timed at {factor} of the slot speed, smoothed over \
                     {window} s",
                    req.seq
                );
                chosen = Some(s);
                break 'search;
            }
        }
    }
    let Some(timed) = chosen else {
        // Unsmoothed, Ruckig would have to stretch segments and could leave the path near an
        // obstacle: refuse rather than send a motion the robots cannot follow on time.
        log::warn!(
            "formation request {}: no smoothed timing keeps the clearance and the speed bound",
            req.seq
        );
        plan.status = formation_status::NO_PATH;
        return plan;
    };
    if timed.len() > MAX_FORMATION_STATES {
        plan.status = formation_status::TOO_LONG;
        return plan;
    }
    for (slot, s) in plan.states.iter_mut().zip(&timed) {
        *slot = *s;
    }
    plan.len = timed.len() as u32;
    plan.status = formation_status::OK;
    plan.planning_time_s = started.elapsed().as_secs_f64();
    log::info!(
        "formation request {} -> plan {}: {} nodes, path {:.1} m, {} states over {:.1} s, \
         planned in {:.2} s",
        req.seq,
        plan_seq,
        result.nodes,
        result.path_length_m,
        plan.len,
        plan.duration_s(),
        plan.planning_time_s
    );
    plan
}

/// `onboard formation-planner`: serves until SIGTERM.
pub fn main(mission_path: &Path, ns: &str) -> Result<ExitCode, CliError> {
    signals::install();
    let (mission, robot) = settings::load_mission(mission_path)?;
    let f = mission.formation.as_ref().ok_or_else(|| {
        CliError::Usage(format!(
            "{}: key `formation`: missing (the formation planner needs it)",
            mission_path.display()
        ))
    })?;
    let base = mission_world(mission_path, &mission, f)?;
    let cfg = plan_config(f);
    let iox = paths::iceoryx2_config(mission_path);
    let node = ipc::open_node(
        &format!("formation-planner-{}", std::process::id()),
        iox.as_deref(),
    )?;
    let rb = robot.name.as_str();
    let requests =
        subscriber::<FormationPlanRequest>(&node, ns, rb, services::FORMATION_PLAN_REQUEST, 4)?;
    let pings = subscriber::<Ping>(&node, ns, rb, services::FORMATION_PING, 8)?;
    let plans = publisher::<FormationPlan>(&node, ns, rb, services::FORMATION_PLAN, 2)?;
    let pongs = publisher::<Pong>(&node, ns, rb, services::FORMATION_PONG, 8)?;
    let stop = signals::stop_flag();
    let mut plan_seq = 0;
    while !stop.load(Ordering::Relaxed) {
        let mut idle = true;
        while let Ok(Some(p)) = pings.receive() {
            idle = false;
            let _ = pongs.send_copy(Pong {
                seq: p.seq,
                stamp_ns: p.stamp_ns,
                map_epoch: 0,
            });
        }
        while let Ok(Some(r)) = requests.receive() {
            idle = false;
            let req = *r;
            plan_seq += 1;
            let plan = answer(&base, &cfg, &req, plan_seq);
            // Loan and write in place: the plan is 64 KiB, too big to copy through the stack
            // twice for nothing.
            match plans.loan_uninit() {
                Ok(sample) => {
                    let sample = sample.write_payload(*plan);
                    if sample.send().is_err() {
                        log::warn!("formation plan {plan_seq} not delivered");
                    }
                }
                Err(e) => log::warn!("formation plan {plan_seq}: cannot loan a sample: {e:?}"),
            }
        }
        if idle {
            std::thread::sleep(IDLE_SLEEP);
        }
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn offsets() -> Vec<[f64; 2]> {
        vec![[0.0, 0.0], [1.0, 1.0], [-1.0, -1.0]]
    }

    fn slot(s: &FormationState, d: [f64; 2]) -> [f64; 2] {
        let (sn, c) = s.theta.sin_cos();
        [s.x + c * d[0] - sn * d[1], s.y + sn * d[0] + c * d[1]]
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
                let (a, b) = (slot(&w[0], d), slot(&w[1], d));
                let speed = (b[0] - a[0]).hypot(b[1] - a[1]) / 0.2;
                // (Segments are timed by their chord; a turning slot's arc is a hair longer.)
                assert!(speed <= 0.5 * 1.001, "slot speed {speed} at {}", w[0].t_s);
            }
        }
        let (first, last) = (t[0], t[t.len() - 1]);
        assert_eq!((first.x, first.y, first.theta), (0.0, 0.0, 0.0));
        assert!((last.x - 10.0).abs() < 1e-9 && (last.theta - 1.57).abs() < 1e-9);
        // From rest at 0.2 m/s²: 0.1 m after 1 s.
        assert!((t[5].x - 0.1).abs() < 1e-6, "{}", t[5].x);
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
            .filter(|w| (w[0].x - 2.0).abs() < 0.05 && w[0].y.abs() < 0.05)
            .map(|w| (w[1].x - w[0].x).hypot(w[1].y - w[0].y) / 0.2)
            .fold(f64::INFINITY, f64::min);
        // v ≤ sqrt(a L / φ) = sqrt(0.2 · 0.1 / (π/2)) ≈ 0.11 m/s at the corner.
        assert!(speed_near_corner < 0.2, "{speed_near_corner}");
        assert!(time_path(&[], &[[0.0, 0.0]], 0.5, 0.2, 0.2).is_empty());
    }

    #[test]
    fn answers_plan_time_and_refuse() {
        let base = World {
            obstacles: vec![formation::Obstacle {
                x: 4.0,
                y: 0.2,
                r: 0.5,
            }],
            start: Pose::new(0.0, 0.0, 0.0),
            goal: Pose::new(8.0, 0.0, 0.0),
            formation: vec![],
            clearance: 0.5,
        };
        let mut req = FormationPlanRequest {
            seq: 3,
            start: ipc::Pose2 {
                x: 0.0,
                y: 0.0,
                yaw: 0.0,
            },
            goal: ipc::Pose2 {
                x: 8.0,
                y: 0.0,
                yaw: 0.0,
            },
            max_slot_speed_mps: 0.5,
            max_slot_accel_mps2: 0.2,
            robots: 3,
            ..FormationPlanRequest::default()
        };
        for (i, d) in offsets().iter().enumerate() {
            req.offsets[i] = *d;
        }
        let cfg = PlanConfig {
            max_nodes: 5_000,
            keep_tree: false,
            ..PlanConfig::default()
        };
        let p = answer(&base, &cfg, &req, 1);
        assert_eq!(p.status, formation_status::OK);
        assert_eq!(p.request_seq, 3);
        let path = p.path();
        assert!(path.len() > 40);
        let end = path[path.len() - 1];
        assert!((end.x - 8.0).abs() < 0.02 && end.y.abs() < 0.02);
        // Every slot keeps the clearance from the obstacle along the timed path.
        for s in path {
            for d in offsets() {
                let q = slot(s, d);
                assert!((q[0] - 4.0).hypot(q[1] - 0.2) >= 0.5 + 0.5 - 1e-6);
            }
        }
        req.goal.x = 4.0;
        req.goal.y = 0.2;
        assert_eq!(
            answer(&base, &cfg, &req, 2).status,
            formation_status::BLOCKED
        );
        req.robots = 0;
        assert_eq!(
            answer(&base, &cfg, &req, 3).status,
            formation_status::BAD_REQUEST
        );
    }

    fn mission(extra_world: &str, formation_extra: &str) -> settings::MissionConfig {
        let text = format!(
            r#"
name = "t"
robot = "r.toml"
seed = 1
duration_s = 10
tasks = ["formation_carry"]
start = {{ x = -4.0, y = 0.0 }}
goals = [{{ x = 4.0, y = 0.0 }}]
[world]
bounds = {{ min_x = -10, min_y = -10, max_x = 10, max_y = 10 }}
{extra_world}
[formation]
offsets = [[0.0, 0.0], [1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]]
robot_radius_m = 0.3
clearance_m = 0.5
limits = {{ max_velocity_mps = 0.6, max_acceleration_mps2 = 0.5, max_jerk_mps3 = 1.5 }}
{formation_extra}
"#
        );
        settings::parse_toml(Path::new("m.toml"), &text).expect("mission parses")
    }

    #[test]
    fn obstacles_come_from_the_world_file_or_the_mission() {
        let here = Path::new(env!("CARGO_MANIFEST_DIR")).join("m.toml");
        let m = mission(
            "",
            "world_file = \"../formation/worlds/single_obstacle.json\"",
        );
        assert_eq!(m.validate(), Ok(()));
        let f = m.formation.as_ref().expect("formation");
        let w = mission_world(&here, &m, f).expect("world file");
        assert_eq!(w.obstacles.len(), 1);
        assert!((w.obstacles[0].y - 0.1).abs() < 1e-12);
        assert_eq!(w.formation.len(), 5);

        let m = mission("circles = [{ x = 0.0, y = 3.0, r = 0.5 }]", "");
        let f = m.formation.as_ref().expect("formation");
        let w = mission_world(&here, &m, f).expect("inline");
        assert_eq!((w.obstacles.len(), w.obstacles[0].y), (1, 3.0));

        // Both at once: one truth only.
        let m = mission(
            "circles = [{ x = 0.0, y = 3.0, r = 0.5 }]",
            "world_file = \"w.json\"",
        );
        assert_eq!(m.validate().expect_err("both").0, "formation.world_file");
        // A missing world file names itself.
        let m = mission("", "world_file = \"missing.json\"");
        let f = m.formation.as_ref().expect("formation");
        let e = mission_world(&here, &m, f)
            .expect_err("missing")
            .to_string();
        assert!(
            e.contains("formation.world_file") && e.contains("missing.json"),
            "{e}"
        );
    }
}
