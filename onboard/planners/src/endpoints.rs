//! The planner side's endpoints, shared by the planner processes: liveness (pings in, pongs
//! out) for every planner, and the plan protocol (requests in, plans out) of the A* and radio
//! planners.

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use ipc::catalogue::{self, Service};
use ipc::node::IpcError;
use ipc::{IpcNode, Ping, Plan, PlanRequest, Pong, Transport};

/// A planner's liveness endpoints for one robot: pings in, pongs out.
pub struct Liveness {
    pings: Subscriber<Transport, Ping, ()>,
    pongs: Publisher<Transport, Pong, ()>,
}

impl Liveness {
    /// Opens them for `robot` in `namespace` on the services `ping` and `pong`.
    pub fn open(
        node: &IpcNode,
        namespace: &str,
        robot: &str,
        ping: &'static Service<Ping>,
        pong: &'static Service<Pong>,
    ) -> Result<Self, IpcError> {
        Ok(Self {
            pings: ping.subscriber(node, namespace, robot)?,
            pongs: pong.publisher(node, namespace, robot)?,
        })
    }

    /// Answers every waiting ping with the planner's `map_epoch`; true if there were any.
    pub fn answer_pings(&self, map_epoch: u64) -> bool {
        let mut any = false;
        while let Ok(Some(p)) = self.pings.receive() {
            any = true;
            self.send_pong(Pong {
                seq: p.seq,
                stamp_ns: p.stamp_ns,
                map_epoch,
            });
        }
        any
    }

    /// Acknowledges input up to `map_epoch` (a pong with sequence 0, which no ping uses).
    pub fn acknowledge(&self, map_epoch: u64) {
        self.send_pong(Pong {
            seq: 0,
            stamp_ns: 0,
            map_epoch,
        });
    }

    fn send_pong(&self, p: Pong) {
        if let Err(e) = self.pongs.send_copy(p) {
            log::warn!("pong not sent: {e:?}");
        }
    }
}

/// A planner's plan-protocol endpoints for one robot.
pub struct PlanEndpoints {
    requests: Subscriber<Transport, PlanRequest, ()>,
    plans: Publisher<Transport, Plan, ()>,
    liveness: Liveness,
}

impl PlanEndpoints {
    /// Opens them for `robot` in `namespace`.
    pub fn open(node: &IpcNode, namespace: &str, robot: &str) -> Result<Self, IpcError> {
        Ok(Self {
            requests: catalogue::PLAN_REQUEST.subscriber(node, namespace, robot)?,
            liveness: Liveness::open(
                node,
                namespace,
                robot,
                &catalogue::PLANNER_PING,
                &catalogue::PLANNER_PONG,
            )?,
            plans: catalogue::PLAN.publisher(node, namespace, robot)?,
        })
    }

    /// The newest waiting request (older ones are superseded by it).
    pub fn latest_request(&self) -> Option<PlanRequest> {
        let mut latest = None;
        while let Ok(Some(r)) = self.requests.receive() {
            latest = Some(*r);
        }
        latest
    }

    /// Answers every waiting ping with the planner's `map_epoch`; true if there were any.
    pub fn answer_pings(&self, map_epoch: u64) -> bool {
        self.liveness.answer_pings(map_epoch)
    }

    /// Acknowledges input up to `map_epoch` (see [`Liveness::acknowledge`]).
    pub fn acknowledge(&self, map_epoch: u64) {
        self.liveness.acknowledge(map_epoch);
    }

    /// Sends a plan; a failure is logged (the controller's timeouts cover a lost plan).
    pub fn send_plan(&self, p: Plan) {
        if let Err(e) = self.plans.send_copy(p) {
            log::warn!("plan {} not sent: {e:?}", p.plan_seq);
        }
    }
}
