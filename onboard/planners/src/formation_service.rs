//! The formation planner's service (annex A): answers formation plan requests with CBP-RRT on
//! the mission's obstacles, shortcut, rounded, timed and smoothed ([`formation::smoothing`],
//! [`formation::timing`]), and answers liveness pings on its own ping and pong services.

use std::time::Instant;

use formation::smoothing::{SHORTCUT_MARGIN_M, SMOOTH_WINDOW_S, round_corners, shortcut, smooth};
use formation::timing::{TIMED_STEP_S, max_slot_speed, time_path};
use formation::{PlanConfig, Pose, World};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use ipc::catalogue;
use ipc::node::IpcError;
use ipc::{
    FormationPlan, FormationPlanRequest, FormationState, IpcNode, MAX_FORMATION_STATES, Transport,
    formation_status,
};

use crate::endpoints::Liveness;
use crate::serve::Service;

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
        *slot = FormationState {
            t_s: s.t_s,
            x: s.pose.x,
            y: s.pose.y,
            theta: s.pose.theta,
        };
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

/// The formation planner's service: the planning problem and its endpoints, served by
/// [`crate::serve::serve`].
pub struct FormationService {
    base: World,
    cfg: PlanConfig,
    requests: Subscriber<Transport, FormationPlanRequest, ()>,
    plans: Publisher<Transport, FormationPlan, ()>,
    liveness: Liveness,
    plan_seq: u64,
}

impl FormationService {
    /// Opens `robot`'s formation planning services in `namespace` to plan among `base`'s
    /// obstacles with `cfg`.
    pub fn open(
        node: &IpcNode,
        namespace: &str,
        robot: &str,
        base: World,
        cfg: PlanConfig,
    ) -> Result<Self, IpcError> {
        let (ns, rb) = (namespace, robot);
        Ok(Self {
            requests: catalogue::FORMATION_PLAN_REQUEST.subscriber(node, ns, rb)?,
            liveness: Liveness::open(
                node,
                ns,
                rb,
                &catalogue::FORMATION_PING,
                &catalogue::FORMATION_PONG,
            )?,
            plans: catalogue::FORMATION_PLAN.publisher(node, ns, rb)?,
            base,
            cfg,
            plan_seq: 0,
        })
    }

    /// Sends a plan. Loaned and written in place: the plan is 64 KiB, too big to copy through
    /// the stack twice for nothing.
    fn send(&self, plan: Box<FormationPlan>) {
        let seq = plan.plan_seq;
        match self.plans.loan_uninit() {
            Ok(sample) => {
                let sample = sample.write_payload(*plan);
                if sample.send().is_err() {
                    log::warn!("formation plan {seq} not delivered");
                }
            }
            Err(e) => log::warn!("formation plan {seq}: cannot loan a sample: {e:?}"),
        }
    }
}

impl Service for FormationService {
    fn poll(&mut self) -> bool {
        // No map: pongs carry epoch 0.
        let mut busy = self.liveness.answer_pings(0);
        while let Ok(Some(r)) = self.requests.receive() {
            busy = true;
            let req = *r;
            self.plan_seq += 1;
            let plan = answer(&self.base, &self.cfg, &req, self.plan_seq);
            self.send(plan);
        }
        busy
    }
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
}
