//! The messages: fixed-size `#[repr(C)]` payloads.

use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// The most waypoints one plan carries (a 60 m path at 0.1 m cells after shortcutting needs far
/// fewer; 512 leaves room for winding corridors).
pub const MAX_WAYPOINTS: usize = 512;

/// The most circles one map update carries.
pub const MAX_MAP_CIRCLES: usize = 32;

/// A point in the world (map) frame, m.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct Point2 {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
}

/// A planar pose in the world (map) frame.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct Pose2 {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Heading, rad.
    pub yaw: f64,
}

/// Bits of [`RobotState::safe_state`] (the reasons and their names: [`crate::safe`]).
pub mod safe_reason {
    use crate::safe::SafeReason;

    /// Odometry is stale or failed.
    pub const ODOMETRY: u32 = SafeReason::Odometry.bit();
    /// The planner has not answered within its timeout.
    pub const PLANNER_LOST: u32 = SafeReason::PlannerLost.bit();
    /// Cycles overran their period too many times in a row.
    pub const OVERRUN: u32 = SafeReason::Overrun.bit();
    /// The planner found no path to the goal.
    pub const NO_PATH: u32 = SafeReason::NoPath.bit();
    /// A device (the base) rejected its command.
    pub const BASE_FAULT: u32 = SafeReason::DeviceFault.bit();
}

/// The controller's view of the robot, published every cycle.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct RobotState {
    /// Controller time, ns.
    pub stamp_ns: u64,
    /// Cycle number.
    pub cycle: u64,
    /// Estimated pose.
    pub pose: Pose2,
    /// Estimated forward speed, m/s.
    pub linear_mps: f64,
    /// Estimated yaw rate, rad/s.
    pub angular_radps: f64,
    /// Current goal.
    pub goal: Point2,
    /// Index of the current goal in the mission.
    pub goal_index: u32,
    /// Safe-state reasons ([`safe_reason`] bits); 0 when moving normally.
    pub safe_state: u32,
    /// 1 once every goal has been reached.
    pub mission_complete: u32,
    /// Padding to a multiple of 8 bytes.
    pub reserved: u32,
}

/// A request for a path from `start` to `goal`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct PlanRequest {
    /// Request number, increasing.
    pub seq: u64,
    /// Controller time of the request, ns.
    pub stamp_ns: u64,
    /// Where the robot is.
    pub start: Pose2,
    /// Where it should go.
    pub goal: Point2,
    /// Distance at which the goal counts as reached, m.
    pub goal_tolerance_m: f64,
}

/// Outcome of a planning request.
pub mod plan_status {
    /// A path was found.
    pub const OK: u32 = 0;
    /// No path exists on the current map.
    pub const NO_PATH: u32 = 1;
    /// The start lies in an obstacle (inflated); the path starts from the nearest free cell.
    pub const START_BLOCKED: u32 = 2;
    /// The goal lies in an obstacle (inflated).
    pub const GOAL_BLOCKED: u32 = 3;
    /// The path did not fit in [`super::MAX_WAYPOINTS`].
    pub const TOO_LONG: u32 = 4;
    /// A map update blocked the path of this request: ask again from where the robot is now.
    /// (The planner does not replan from a pose it sampled itself, so lock-step runs stay exact.)
    pub const MAP_CHANGED: u32 = 5;
}

/// What a plan optimised (the radio planner's objectives of annex B; the A* planner's plans are
/// [`plan_objective::SHORTEST_PATH`]).
pub mod plan_objective {
    /// Shortest path on the occupancy grid.
    pub const SHORTEST_PATH: u32 = 0;
    /// Annex B eq. 12 (distance and predicted RSS traded off).
    pub const RCAMP: u32 = 1;
    /// Predicted RSS at least `rss_min_dbm` all along, then shortest (§1.3.3).
    pub const HIERARCHICAL: u32 = 2;
    /// A survey leg (the operator's exploration): shortest path.
    pub const SURVEY: u32 = 3;
    /// Self-repair after a link loss (annex B §III-D).
    pub const SELF_REPAIR: u32 = 4;
    /// [`HIERARCHICAL`] with the floor kept by the predicted mean alone (no confidence margin):
    /// the last try before eq. 12.
    pub const HIERARCHICAL_MEAN: u32 = 5;

    /// The objective's name in reports.
    pub fn name(code: u32) -> &'static str {
        match code {
            SHORTEST_PATH => "shortest_path",
            RCAMP => "rcamp_eq12",
            HIERARCHICAL => "hierarchical",
            SURVEY => "survey",
            SELF_REPAIR => "self_repair",
            HIERARCHICAL_MEAN => "hierarchical_mean",
            _ => "unknown",
        }
    }
}

/// A path of waypoints, answering a [`PlanRequest`] or replanned after a map change.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
pub struct Plan {
    /// The request this answers (the latest one for an unsolicited replan).
    pub request_seq: u64,
    /// Plan number from the planner, increasing.
    pub plan_seq: u64,
    /// Version of the map the plan was made on.
    pub map_epoch: u64,
    /// [`plan_status`] code.
    pub status: u32,
    /// How many entries of `waypoints` are in use.
    pub len: u32,
    /// [`plan_objective`] code: what the path optimised.
    pub objective: u32,
    /// With [`plan_objective::HIERARCHICAL`]: the RSS floor the path keeps, dBm (the mission's
    /// RSS_min, or lower where no path keeps it); 0 otherwise.
    pub rss_min_dbm: f32,
    /// The path, from near the start to the goal.
    pub waypoints: [Point2; MAX_WAYPOINTS],
}

impl Default for Plan {
    fn default() -> Self {
        Self {
            request_seq: 0,
            plan_seq: 0,
            map_epoch: 0,
            status: plan_status::NO_PATH,
            len: 0,
            objective: plan_objective::SHORTEST_PATH,
            rss_min_dbm: 0.0,
            waypoints: [Point2::default(); MAX_WAYPOINTS],
        }
    }
}

impl Plan {
    /// The waypoints in use.
    pub fn path(&self) -> &[Point2] {
        &self.waypoints[..(self.len as usize).min(MAX_WAYPOINTS)]
    }
}

/// A liveness probe from the controller to the planner.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct Ping {
    /// Probe number.
    pub seq: u64,
    /// Controller time, ns.
    pub stamp_ns: u64,
}

/// The planner's answer to a [`Ping`].
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct Pong {
    /// The probe answered.
    pub seq: u64,
    /// The probe's controller time, echoed.
    pub stamp_ns: u64,
    /// The planner's map version.
    pub map_epoch: u64,
}

/// A circle in a map update.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct CircleMsg {
    /// Centre x, m.
    pub x: f64,
    /// Centre y, m.
    pub y: f64,
    /// Radius, m.
    pub r: f64,
}

/// Obstacles that appeared, from the mapping side (in simulation: the world's scripted events).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct MapUpdate {
    /// The map version after this update.
    pub epoch: u64,
    /// How many entries of `circles` are in use.
    pub len: u32,
    /// Padding.
    pub reserved: u32,
    /// New obstacles.
    pub circles: [CircleMsg; MAX_MAP_CIRCLES],
}

/// Loop statistics, published about once a second.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct Telemetry {
    /// Controller time, ns.
    pub stamp_ns: u64,
    /// Cycles run.
    pub cycles: u64,
    /// Cycles that finished after their deadline.
    pub deadline_misses: u64,
    /// 99th percentile of wake-up jitter, ns.
    pub jitter_p99_ns: u64,
    /// Largest cycle compute time, ns.
    pub compute_max_ns: u64,
    /// Most heap allocations in one cycle after start-up.
    pub alloc_per_cycle_max: u64,
    /// Current safe-state reasons.
    pub safe_state: u32,
    /// Padding.
    pub reserved: u32,
}

/// Drive-base command from the controller to a world in another process (hardware in the loop).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct HilBaseCommand {
    /// Controller time, ns.
    pub stamp_ns: u64,
    /// Forward speed, m/s.
    pub linear_mps: f64,
    /// Yaw rate, rad/s.
    pub angular_radps: f64,
}

/// Drive-base odometry from a world in another process (hardware in the loop).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct HilOdometry {
    /// World time of the measurement, ns (the world's clock is the same monotonic clock).
    pub stamp_ns: u64,
    /// x, m.
    pub x_m: f64,
    /// y, m.
    pub y_m: f64,
    /// Heading, rad.
    pub yaw_rad: f64,
    /// Forward speed, m/s.
    pub linear_mps: f64,
    /// Yaw rate, rad/s.
    pub angular_radps: f64,
    /// `hal::Status` byte.
    pub status: u32,
    /// Padding.
    pub reserved: u32,
}

/// The world's ground truth, for mission metrics only (never read by onboard code).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct HilTruth {
    /// World time, ns.
    pub stamp_ns: u64,
    /// True pose.
    pub pose: Pose2,
    /// Collisions so far.
    pub collisions: u64,
    /// Smallest distance from the robot's body to an obstacle so far, m.
    pub min_clearance_m: f64,
    /// Distance driven, m.
    pub path_length_m: f64,
}

/// Bits of [`CanFrameMsg::flags`].
pub mod can_flags {
    /// The identifier is extended (29 bits).
    pub const EXTENDED: u8 = 0x01;
    /// A remote frame.
    pub const REMOTE: u8 = 0x02;
    /// Controller -> world: restart my bus-off node (no frame).
    pub const RESTART: u8 = 0x40;
    /// World -> controller: a bus fault (`fault` holds its `hal::can::CanFault` code), no frame.
    pub const FAULT: u8 = 0x80;
}

/// A CAN frame (or a bus fault) between a simulated bus in a world process and a controller's
/// drivers (hardware in the loop).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct CanFrameMsg {
    /// World time the frame's last bit passed (world -> controller), or controller time.
    pub stamp_ns: u64,
    /// Identifier (11 or 29 bits).
    pub id: u32,
    /// [`can_flags`] bits.
    pub flags: u8,
    /// Data length code, 0..=8.
    pub dlc: u8,
    /// With [`can_flags::FAULT`]: the fault's code.
    pub fault: u8,
    /// Padding.
    pub reserved: u8,
    /// Data bytes (zero past the DLC).
    pub data: [u8; 8],
}

/// Serde for a fixed-capacity message whose `len` entries of one array are in use: only those
/// entries are written, so a record of a short plan is short, and decoding needs no allocator.
macro_rules! bounded_serde {
    ($ty:ident, $repr:ident, $arr:ident: [$elem:ty; $max:expr], $($f:ident: $ft:ty),+) => {
        #[derive(Deserialize)]
        struct $repr {
            $($f: $ft,)+
            len: u32,
            $arr: heapless::Vec<$elem, { $max }>,
        }

        impl Serialize for $ty {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                use serde::ser::SerializeStruct;
                let used = &self.$arr[..(self.len as usize).min($max)];
                let mut st = s.serialize_struct(stringify!($ty), 2 + [$(stringify!($f)),+].len())?;
                $(st.serialize_field(stringify!($f), &self.$f)?;)+
                st.serialize_field("len", &self.len)?;
                st.serialize_field(stringify!($arr), used)?;
                st.end()
            }
        }

        impl<'de> Deserialize<'de> for $ty {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                let r = $repr::deserialize(d)?;
                let mut v = Self { $($f: r.$f,)+ len: r.len, ..Self::default() };
                for (slot, e) in v.$arr.iter_mut().zip(r.$arr.iter()) {
                    *slot = *e;
                }
                Ok(v)
            }
        }
    };
}
pub(crate) use bounded_serde;

bounded_serde!(Plan, PlanRepr, waypoints: [Point2; MAX_WAYPOINTS],
    request_seq: u64, plan_seq: u64, map_epoch: u64, status: u32);
