//! Every service name, in one place. A name is `<namespace>/<robot>/<topic>/v<layout version>`.
//!
//! The namespace keeps concurrent runs (parallel tests, several robots in one simulation) apart.

use iceoryx2::prelude::ServiceName;

use crate::node::IpcError;

/// Robot state, controller -> planners: [`crate::RobotState`].
pub const ROBOT_STATE: &str = "robot_state/v1";
/// Plan requests, controller -> planner: [`crate::PlanRequest`].
pub const PLAN_REQUEST: &str = "plan_request/v1";
/// Plans, planner -> controller: [`crate::Plan`].
pub const PLAN: &str = "plan/v1";
/// Liveness probes, controller -> planner: [`crate::Ping`].
pub const PING: &str = "planner_ping/v1";
/// Liveness answers, planner -> controller: [`crate::Pong`].
pub const PONG: &str = "planner_pong/v1";
/// Map updates, mapping -> planner: [`crate::MapUpdate`].
pub const MAP_UPDATE: &str = "map_update/v1";
/// Loop statistics, controller -> operator station: [`crate::Telemetry`].
pub const TELEMETRY: &str = "telemetry/v1";
/// Base commands, controller -> remote world: [`crate::HilBaseCommand`].
pub const HIL_BASE_COMMAND: &str = "hil/base_command/v1";
/// Odometry, remote world -> controller: [`crate::HilOdometry`].
pub const HIL_ODOMETRY: &str = "hil/odometry/v1";
/// Ground truth, remote world -> mission metrics: [`crate::HilTruth`].
pub const HIL_TRUTH: &str = "hil/truth/v1";
/// WiFi samples with poses, controller -> radio planner and operator station: [`crate::RadioSample`].
pub const RADIO_SAMPLE: &str = "radio/sample/v1";
/// Direction of arrival and per-corner RSS, controller -> operator station: [`crate::DoaReport`].
pub const DOA: &str = "radio/doa/v1";
/// Formation plan requests, controller -> formation planner: [`crate::FormationPlanRequest`].
pub const FORMATION_PLAN_REQUEST: &str = "formation/plan_request/v1";
/// Timed formation plans, formation planner -> controller: [`crate::FormationPlan`].
pub const FORMATION_PLAN: &str = "formation/plan/v1";
/// Liveness probes, controller -> formation planner: [`crate::Ping`].
pub const FORMATION_PING: &str = "formation/ping/v1";
/// Liveness answers, formation planner -> controller: [`crate::Pong`].
pub const FORMATION_PONG: &str = "formation/pong/v1";

/// The full name of `topic` for `robot` in `namespace`.
pub fn service_name(namespace: &str, robot: &str, topic: &str) -> Result<ServiceName, IpcError> {
    let full = format!("{namespace}/{robot}/{topic}");
    ServiceName::new(&full).map_err(|e| IpcError::Name {
        name: full,
        reason: format!("{e:?}"),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_topic_makes_a_valid_distinct_name() {
        let topics = [
            ROBOT_STATE,
            PLAN_REQUEST,
            PLAN,
            PING,
            PONG,
            MAP_UPDATE,
            TELEMETRY,
            HIL_BASE_COMMAND,
            HIL_ODOMETRY,
            HIL_TRUTH,
            RADIO_SAMPLE,
            DOA,
            FORMATION_PLAN_REQUEST,
            FORMATION_PLAN,
            FORMATION_PING,
            FORMATION_PONG,
        ];
        let mut names: Vec<String> = topics
            .iter()
            .map(|t| service_name("test", "ugv1", t).expect("valid").to_string())
            .collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), topics.len());
    }
}
