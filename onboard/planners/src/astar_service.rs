//! The A* planner's service: answers plan requests and pings, takes map updates in, and
//! replans the current request when the map changes under its path.

use iceoryx2::port::subscriber::Subscriber;
use ipc::node::IpcError;
use ipc::{IpcNode, MAX_WAYPOINTS, MapUpdate, Plan, PlanRequest, Point2, Transport, plan_status};
use settings::world::Circle;

use crate::astar::{PlanOutcome, plan_path};
use crate::endpoints::PlanEndpoints;
use crate::grid::OccupancyGrid;
use crate::serve::Service;

/// The planner's state between messages.
pub struct PlannerState {
    grid: OccupancyGrid,
    map_epoch: u64,
    plan_seq: u64,
    current: Option<(PlanRequest, Vec<(f64, f64)>)>,
}

impl PlannerState {
    /// A planner over `grid`.
    pub fn new(grid: OccupancyGrid) -> Self {
        Self {
            grid,
            map_epoch: 0,
            plan_seq: 0,
            current: None,
        }
    }

    /// Answers a request.
    pub fn answer(&mut self, req: &PlanRequest) -> Plan {
        let started = std::time::Instant::now();
        let outcome = plan_path(
            &self.grid,
            (req.start.x, req.start.y),
            (req.goal.x, req.goal.y),
        );
        self.plan_seq += 1;
        let mut plan = Plan {
            request_seq: req.seq,
            plan_seq: self.plan_seq,
            map_epoch: self.map_epoch,
            ..Plan::default()
        };
        match outcome {
            PlanOutcome::Path {
                waypoints,
                start_blocked,
            } => {
                if waypoints.len() > MAX_WAYPOINTS {
                    plan.status = plan_status::TOO_LONG;
                } else {
                    plan.status = if start_blocked {
                        plan_status::START_BLOCKED
                    } else {
                        plan_status::OK
                    };
                    for (slot, p) in plan.waypoints.iter_mut().zip(&waypoints) {
                        *slot = Point2 { x: p.0, y: p.1 };
                    }
                    plan.len = waypoints.len() as u32;
                }
                self.current = Some((*req, waypoints));
            }
            other => {
                log::warn!("request {}: {other:?}", req.seq);
                plan.status = match other {
                    PlanOutcome::GoalBlocked => plan_status::GOAL_BLOCKED,
                    PlanOutcome::StartBlocked => plan_status::START_BLOCKED,
                    _ => plan_status::NO_PATH,
                };
                self.current = None;
            }
        }
        log::info!(
            "request {} -> plan {} ({} waypoints, status {}) in {:.1} ms",
            req.seq,
            plan.plan_seq,
            plan.len,
            plan.status,
            started.elapsed().as_secs_f64() * 1e3
        );
        plan
    }

    /// Takes a map update in; when the current path now crosses an obstacle, returns the notice
    /// that tells the controller to ask again from where it is.
    pub fn apply_map_update(&mut self, update: &MapUpdate) -> Option<Plan> {
        let circles: Vec<Circle> = update.circles
            [..(update.len as usize).min(update.circles.len())]
            .iter()
            .map(|c| Circle {
                x: c.x,
                y: c.y,
                r: c.r,
            })
            .collect();
        self.grid.add_circles(&circles);
        self.map_epoch = self.map_epoch.max(update.epoch);
        log::info!(
            "map epoch {}: {} obstacles added",
            self.map_epoch,
            circles.len()
        );
        let (req, path) = self.current.as_ref()?;
        let blocked = path.windows(2).any(|w| !self.grid.line_free(w[0], w[1]));
        if !blocked {
            return None;
        }
        log::info!(
            "path of request {} blocked by map epoch {}: asking for a new request",
            req.seq,
            self.map_epoch
        );
        self.plan_seq += 1;
        let notice = Plan {
            request_seq: req.seq,
            plan_seq: self.plan_seq,
            map_epoch: self.map_epoch,
            status: plan_status::MAP_CHANGED,
            ..Plan::default()
        };
        self.current = None;
        Some(notice)
    }

    /// The map version.
    pub fn map_epoch(&self) -> u64 {
        self.map_epoch
    }
}

/// The A* planner's service: its state and endpoints, served by [`crate::serve::serve`].
pub struct AstarService {
    state: PlannerState,
    ends: PlanEndpoints,
    maps: Subscriber<Transport, MapUpdate, ()>,
}

impl AstarService {
    /// Opens `robot`'s planning services in `namespace` for `state`.
    pub fn open(
        node: &IpcNode,
        namespace: &str,
        robot: &str,
        state: PlannerState,
    ) -> Result<Self, IpcError> {
        let ends = PlanEndpoints::open(node, namespace, robot)?;
        let maps = ipc::catalogue::MAP_UPDATE.subscriber(node, namespace, robot)?;
        log::info!("planner serving {namespace}/{robot}");
        Ok(Self { state, ends, maps })
    }
}

impl Service for AstarService {
    fn poll(&mut self) -> bool {
        let mut busy = false;
        while let Ok(Some(update)) = self.maps.receive() {
            busy = true;
            if let Some(plan) = self.state.apply_map_update(&update) {
                self.ends.send_plan(plan);
            }
            // Acknowledge after any replan is out, so a lock-step runner that waits for this
            // epoch finds the new plan already delivered.
            self.ends.acknowledge(self.state.map_epoch());
        }
        if let Some(req) = self.ends.latest_request() {
            busy = true;
            self.ends.send_plan(self.state.answer(&req));
        }
        busy |= self.ends.answer_pings(self.state.map_epoch());
        busy
    }
}
