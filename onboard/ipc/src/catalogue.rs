//! The typed catalogue of every iceoryx2 service: its name in robot files, its topic (versioned
//! by layout), its payload type and its buffer size, so that two ends of a service cannot
//! disagree on any of them. Endpoints are opened from a [`Service`] ([`Service::publisher`],
//! [`Service::subscriber`]); robot files name services by [`Service::name`] and the runtime
//! finds them with [`visit`].

use std::marker::PhantomData;

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::ZeroCopySend;
use iceoryx2::service::port_factory::PortFactory as _;
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::messages::*;
use crate::node::{IpcError, IpcNode, Transport, open_port_factory};
use crate::radio_messages::{DoaReport, RadioSample};
use crate::tactile_messages::{PointCloudMsg, RegionQueryMsg, TactilePlan, TouchReportMsg};
use crate::teleop_messages::{CameraFrameMsg, OperatorCommand};
use crate::xview_messages::{SemanticGraphMsg, XviewEstimate, graph_role};
use crate::{FormationMemberState, FormationPlan, FormationPlanRequest};

/// A payload of a service: plain fixed-size data that also serialises (records, replay).
///
/// The correlation methods let a lock-step runner wait for the answers to what a cycle asked,
/// whatever the service: a cycle that publishes a message with a `request_id` waits until the
/// service that [`Service::replied_by`] names has delivered a message that `answers` it.
pub trait Message:
    ZeroCopySend + core::fmt::Debug + Copy + Default + Serialize + DeserializeOwned + Send + 'static
{
    /// The id of the request this message is (a plan request's or a ping's sequence number).
    fn request_id(&self) -> Option<u64> {
        None
    }

    /// The request id this message answers (a plan's request, a pong's ping).
    fn answers(&self) -> Option<u64> {
        None
    }

    /// How much input the sender says it has taken in (a pong's map epoch or sample count).
    fn acknowledges(&self) -> Option<u64> {
        None
    }

    /// Whether a received message goes to the loop (a handshake or acknowledgement pong does
    /// not: it only counts as seen).
    fn delivered(&self) -> bool {
        true
    }

    /// What this message says of the (simulated) link, when it is a link sample: the bridge's
    /// gate decides such a message by its own word, since another subscriber's view of the
    /// link can be a poll behind.
    fn link_up(&self) -> Option<bool> {
        None
    }
}

impl Message for PlanRequest {
    fn request_id(&self) -> Option<u64> {
        Some(self.seq)
    }
}

impl Message for Plan {
    fn answers(&self) -> Option<u64> {
        Some(self.request_seq)
    }
}

impl Message for Ping {
    fn request_id(&self) -> Option<u64> {
        Some(self.seq)
    }
}

impl Message for Pong {
    /// Sequence 0 is the handshake and the acknowledgement, which no ping of the loop uses.
    fn answers(&self) -> Option<u64> {
        (self.seq > 0).then_some(self.seq)
    }

    fn acknowledges(&self) -> Option<u64> {
        Some(self.map_epoch)
    }

    fn delivered(&self) -> bool {
        self.seq > 0
    }
}

impl Message for RobotState {}
impl Message for MapUpdate {}
impl Message for Telemetry {}
impl Message for HilBaseCommand {}
impl Message for HilOdometry {}
impl Message for HilTruth {}
impl Message for CanFrameMsg {}
impl Message for RadioSample {
    fn link_up(&self) -> Option<bool> {
        Some(self.connected())
    }
}
impl Message for DoaReport {}
impl Message for FormationPlanRequest {}
impl Message for FormationPlan {}
impl Message for FormationMemberState {}
impl Message for OperatorCommand {}
impl Message for CameraFrameMsg {}

impl Message for SemanticGraphMsg {
    /// A query asks for an estimate; a database graph asks for nothing.
    fn request_id(&self) -> Option<u64> {
        (self.role == graph_role::QUERY).then_some(self.seq)
    }
}

impl Message for XviewEstimate {
    fn answers(&self) -> Option<u64> {
        Some(self.request_seq)
    }
}

impl Message for PointCloudMsg {
    fn request_id(&self) -> Option<u64> {
        Some(self.seq)
    }
}

impl Message for TouchReportMsg {
    fn request_id(&self) -> Option<u64> {
        Some(self.seq)
    }
}

impl Message for RegionQueryMsg {
    fn request_id(&self) -> Option<u64> {
        Some(self.seq)
    }
}

impl Message for TactilePlan {
    fn answers(&self) -> Option<u64> {
        Some(self.request_seq)
    }
}

/// One service: name, topic, payload type `T` and buffer size.
#[derive(Debug)]
pub struct Service<T> {
    /// Its name in robot files.
    pub name: &'static str,
    /// `<topic>/v<layout version>`; the full name adds namespace and robot.
    pub topic: &'static str,
    /// Samples a subscriber buffers (every endpoint asks for the same).
    pub buffer: usize,
    /// The service whose messages answer this one's requests, if any.
    pub replied_by: Option<&'static str>,
    payload: PhantomData<fn() -> T>,
}

impl<T: Message> Service<T> {
    const fn new(name: &'static str, topic: &'static str, buffer: usize) -> Self {
        Self {
            name,
            topic,
            buffer,
            replied_by: None,
            payload: PhantomData,
        }
    }

    const fn replied_by(mut self, name: &'static str) -> Self {
        self.replied_by = Some(name);
        self
    }

    /// A publisher on this service for `robot` in `namespace`.
    pub fn publisher(
        &self,
        node: &IpcNode,
        namespace: &str,
        robot: &str,
    ) -> Result<Publisher<Transport, T, ()>, IpcError> {
        open_port_factory::<T>(node, namespace, robot, self.topic, self.buffer)?
            .publisher_builder()
            .create()
            .map_err(|e| IpcError::Setup {
                what: format!("publisher on {}", self.topic),
                reason: format!("{e:?}"),
            })
    }

    /// How many publishers this service has now (a runner waits for a process's publisher
    /// before its loop starts, so that connecting to it, which allocates, is not in a cycle).
    pub fn publishers(
        &self,
        node: &IpcNode,
        namespace: &str,
        robot: &str,
    ) -> Result<usize, IpcError> {
        Ok(
            open_port_factory::<T>(node, namespace, robot, self.topic, self.buffer)?
                .dynamic_config()
                .number_of_publishers(),
        )
    }

    /// A subscriber on this service for `robot` in `namespace`.
    pub fn subscriber(
        &self,
        node: &IpcNode,
        namespace: &str,
        robot: &str,
    ) -> Result<Subscriber<Transport, T, ()>, IpcError> {
        open_port_factory::<T>(node, namespace, robot, self.topic, self.buffer)?
            .subscriber_builder()
            .buffer_size(self.buffer)
            .create()
            .map_err(|e| IpcError::Setup {
                what: format!("subscriber on {}", self.topic),
                reason: format!("{e:?}"),
            })
    }
}

/// Buffer of the radio services: a radio planner that is busy refitting its map for a second
/// must not lose the 5 Hz samples of several adapters' worth of cycles.
const RADIO_BUFFER: usize = 64;

/// Robot state, controller -> planners and operator station.
pub const ROBOT_STATE: Service<RobotState> = Service::new("robot_state", "robot_state/v1", 4);
/// Plan requests, controller -> planner.
pub const PLAN_REQUEST: Service<PlanRequest> =
    Service::new("plan_request", "plan_request/v1", 8).replied_by("plan");
/// Plans, planner -> controller.
pub const PLAN: Service<Plan> = Service::new("plan", "plan/v2", 8);
/// Liveness probes, controller -> planner.
pub const PLANNER_PING: Service<Ping> =
    Service::new("planner_ping", "planner_ping/v1", 8).replied_by("planner_pong");
/// Liveness answers and acknowledgements, planner -> controller.
pub const PLANNER_PONG: Service<Pong> = Service::new("planner_pong", "planner_pong/v1", 8);
/// Map updates, mapping -> planner.
pub const MAP_UPDATE: Service<MapUpdate> = Service::new("map_update", "map_update/v1", 8);
/// Loop statistics, controller -> operator station.
pub const TELEMETRY: Service<Telemetry> = Service::new("telemetry", "telemetry/v1", 4);
/// Base commands, controller -> a world in another process.
pub const HIL_BASE_COMMAND: Service<HilBaseCommand> =
    Service::new("hil_base_command", "hil/base_command/v1", 4);
/// Odometry, a world in another process -> controller.
pub const HIL_ODOMETRY: Service<HilOdometry> = Service::new("hil_odometry", "hil/odometry/v1", 4);
/// Ground truth, a world in another process -> mission metrics.
pub const HIL_TRUTH: Service<HilTruth> = Service::new("hil_truth", "hil/truth/v1", 4);
/// Buffer of the CAN bridge: a 100 Hz controller drains one cycle's frames at once; two track
/// drives, six joints and a 1 kHz sensor send about 60 frames in 10 ms, so 256 (our choice)
/// survives a few late cycles.
const CAN_BUFFER: usize = 256;

/// CAN frames, controller -> the simulated bus of a world in another process.
pub const HIL_CAN_TX: Service<CanFrameMsg> =
    Service::new("hil_can_tx", "hil/can_tx/v1", CAN_BUFFER);
/// CAN frames and bus faults, the simulated bus of a world in another process -> controller.
pub const HIL_CAN_RX: Service<CanFrameMsg> =
    Service::new("hil_can_rx", "hil/can_rx/v1", CAN_BUFFER);
/// WiFi samples with poses, controller -> radio planner and operator station.
pub const RADIO_SAMPLE: Service<RadioSample> =
    Service::new("radio_sample", "radio/sample/v1", RADIO_BUFFER);
/// Direction of arrival, controller -> operator station.
pub const DOA: Service<DoaReport> = Service::new("doa", "radio/doa/v1", RADIO_BUFFER);
/// Operator commands, the operator station (through the bridge) -> controller. Eight samples:
/// the station sends at up to 50 Hz and the loop takes the newest each cycle.
pub const OPERATOR_COMMAND: Service<OperatorCommand> =
    Service::new("operator_command", "teleop/operator_command/v1", 8);
/// Camera frames, the camera -> the bridge (which compresses them for the operator station). Not
/// a loop port (58 KiB a frame), so not in `visit` or `NAMES`.
pub const CAMERA_FRAME: Service<CameraFrameMsg> =
    Service::new("camera_frame", "teleop/camera_frame/v1", 2);
/// Formation plan requests, controller -> formation planner.
pub const FORMATION_PLAN_REQUEST: Service<FormationPlanRequest> =
    Service::new("formation_plan_request", "formation/plan_request/v1", 4);
/// Timed formation plans, formation planner -> controller.
pub const FORMATION_PLAN: Service<FormationPlan> =
    Service::new("formation_plan", "formation/plan/v2", 2);
/// A distributed formation's robot state, controller -> its bridge -> the team's coordinator.
pub const FORMATION_MEMBER_STATE: Service<FormationMemberState> =
    Service::new("formation_member_state", "formation/member_state/v1", 8);
/// Liveness probes, controller -> formation planner.
pub const FORMATION_PING: Service<Ping> =
    Service::new("formation_ping", "formation/ping/v1", 8).replied_by("formation_pong");
/// Liveness answers, formation planner -> controller.
pub const FORMATION_PONG: Service<Pong> = Service::new("formation_pong", "formation/pong/v1", 8);
/// Semantic graphs (a database from one robot's view, queries from another's) -> the X-View
/// planner. Two samples: a database and a query may be in flight at once.
pub const XVIEW_GRAPH: Service<SemanticGraphMsg> =
    Service::new("xview_graph", "xview/graph/v1", 2).replied_by("xview_estimate");
/// Pose estimates, the X-View planner -> the querying robot.
pub const XVIEW_ESTIMATE: Service<XviewEstimate> =
    Service::new("xview_estimate", "xview/estimate/v1", 8);
/// Liveness probes -> the X-View planner.
pub const XVIEW_PING: Service<Ping> =
    Service::new("xview_ping", "xview/ping/v1", 8).replied_by("xview_pong");
/// Liveness answers, the X-View planner ->.
pub const XVIEW_PONG: Service<Pong> = Service::new("xview_pong", "xview/pong/v1", 8);

// The tactile planners' services (§1.3.2). Clouds and touches go from the robot's perception
// and its touch sequencer to a planner and plans come back; the control loop carries none of
// them (a cloud is 384 KiB), so they are not in `visit` or `NAMES`, which list the loop's ports.

/// Depth clouds of the reachable surface -> the exploration planner (annex D).
pub const EXPLORE_CLOUD: Service<PointCloudMsg> =
    Service::new("explore_cloud", "explore/cloud/v1", 2).replied_by("explore_plan");
/// One touch's measurements -> the exploration planner.
pub const EXPLORE_TOUCH: Service<TouchReportMsg> =
    Service::new("explore_touch", "explore/touch/v1", 4).replied_by("explore_plan");
/// Regions to classify -> the exploration planner.
pub const EXPLORE_QUERY: Service<RegionQueryMsg> =
    Service::new("explore_query", "explore/query/v1", 4).replied_by("explore_plan");
/// Targets, acknowledgements and labels, the exploration planner ->.
pub const EXPLORE_PLAN: Service<TactilePlan> = Service::new("explore_plan", "explore/plan/v1", 8);
/// Liveness probes -> the exploration planner.
pub const EXPLORE_PING: Service<Ping> =
    Service::new("explore_ping", "explore/ping/v1", 8).replied_by("explore_pong");
/// Liveness answers, the exploration planner ->.
pub const EXPLORE_PONG: Service<Pong> = Service::new("explore_pong", "explore/pong/v1", 8);
/// Depth clouds (the surface, then each dent) -> the β-field planner (annex E).
pub const DEFORM_CLOUD: Service<PointCloudMsg> =
    Service::new("deform_cloud", "deform/cloud/v1", 2).replied_by("deform_plan");
/// One push's measurements -> the β-field planner.
pub const DEFORM_TOUCH: Service<TouchReportMsg> =
    Service::new("deform_touch", "deform/touch/v1", 4);
/// The next push and the β of the last, the β-field planner ->.
pub const DEFORM_PLAN: Service<TactilePlan> = Service::new("deform_plan", "deform/plan/v1", 8);
/// Liveness probes -> the β-field planner.
pub const DEFORM_PING: Service<Ping> =
    Service::new("deform_ping", "deform/ping/v1", 8).replied_by("deform_pong");
/// Liveness answers, the β-field planner ->.
pub const DEFORM_PONG: Service<Pong> = Service::new("deform_pong", "deform/pong/v1", 8);

/// The tactile planners' topics, for the test that they are distinct from the loop's.
pub const TACTILE_TOPICS: [&str; 11] = [
    EXPLORE_CLOUD.topic,
    EXPLORE_TOUCH.topic,
    EXPLORE_QUERY.topic,
    EXPLORE_PLAN.topic,
    EXPLORE_PING.topic,
    EXPLORE_PONG.topic,
    DEFORM_CLOUD.topic,
    DEFORM_TOUCH.topic,
    DEFORM_PLAN.topic,
    DEFORM_PING.topic,
    DEFORM_PONG.topic,
];

/// Something done with a service found by name: the runtime builds typed ports this way.
pub trait ServiceVisitor {
    /// What the visit gives.
    type Output;
    /// Called with the service of payload type `T`.
    fn visit<T: Message>(self, service: &'static Service<T>) -> Self::Output;
}

/// Calls `v` with the service named `name`; `None` when the catalogue has no such service.
pub fn visit<V: ServiceVisitor>(name: &str, v: V) -> Option<V::Output> {
    macro_rules! by_name {
        ($($s:ident),+ $(,)?) => {
            match name {
                $(n if n == $s.name => Some(v.visit(&$s)),)+
                _ => None,
            }
        };
    }
    by_name!(
        ROBOT_STATE,
        PLAN_REQUEST,
        PLAN,
        PLANNER_PING,
        PLANNER_PONG,
        MAP_UPDATE,
        TELEMETRY,
        HIL_BASE_COMMAND,
        HIL_ODOMETRY,
        HIL_TRUTH,
        HIL_CAN_TX,
        HIL_CAN_RX,
        RADIO_SAMPLE,
        DOA,
        OPERATOR_COMMAND,
        FORMATION_PLAN_REQUEST,
        FORMATION_PLAN,
        FORMATION_PING,
        FORMATION_PONG,
        FORMATION_MEMBER_STATE,
        XVIEW_GRAPH,
        XVIEW_ESTIMATE,
        XVIEW_PING,
        XVIEW_PONG,
    )
}

/// Every service's name, for error messages.
pub const NAMES: [&str; 24] = [
    ROBOT_STATE.name,
    PLAN_REQUEST.name,
    PLAN.name,
    PLANNER_PING.name,
    PLANNER_PONG.name,
    MAP_UPDATE.name,
    TELEMETRY.name,
    HIL_BASE_COMMAND.name,
    HIL_ODOMETRY.name,
    HIL_TRUTH.name,
    HIL_CAN_TX.name,
    HIL_CAN_RX.name,
    RADIO_SAMPLE.name,
    DOA.name,
    OPERATOR_COMMAND.name,
    FORMATION_PLAN_REQUEST.name,
    FORMATION_PLAN.name,
    FORMATION_PING.name,
    FORMATION_PONG.name,
    FORMATION_MEMBER_STATE.name,
    XVIEW_GRAPH.name,
    XVIEW_ESTIMATE.name,
    XVIEW_PING.name,
    XVIEW_PONG.name,
];

#[cfg(test)]
mod tests {
    use super::*;
    use crate::node::service_name;

    struct Topic;
    impl ServiceVisitor for Topic {
        type Output = (&'static str, Option<&'static str>);
        fn visit<T: Message>(self, s: &'static Service<T>) -> Self::Output {
            (s.topic, s.replied_by)
        }
    }

    #[test]
    fn every_service_is_found_by_name_with_a_distinct_valid_topic() {
        let mut topics = Vec::new();
        for name in NAMES {
            let (topic, reply) = visit(name, Topic).expect("in the catalogue");
            service_name("test", "ugv1", topic).expect("valid name");
            if let Some(r) = reply {
                assert!(NAMES.contains(&r), "{name} is replied by unknown {r}");
            }
            topics.push(topic);
        }
        for t in TACTILE_TOPICS.into_iter().chain([CAMERA_FRAME.topic]) {
            service_name("test", "ugv1", t).expect("valid name");
            topics.push(t);
        }
        topics.sort();
        topics.dedup();
        assert_eq!(topics.len(), NAMES.len() + TACTILE_TOPICS.len() + 1);
        assert!(visit("no_such_service", Topic).is_none());
    }

    #[test]
    fn pongs_answer_pings_and_acknowledgements_are_not_delivered() {
        let p = Pong {
            seq: 3,
            stamp_ns: 0,
            map_epoch: 7,
        };
        assert_eq!(
            (p.answers(), p.acknowledges(), p.delivered()),
            (Some(3), Some(7), true)
        );
        let ack = Pong { seq: 0, ..p };
        assert_eq!((ack.answers(), ack.delivered()), (None, false));
    }
}
