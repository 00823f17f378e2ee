//! Messages of X-View semantic localization (annex G): a semantic graph (a database from one
//! robot's view, or a query from another's) and the pose estimate that answers a query.
//!
//! A graph travels whole, in fixed capacity: vertices with a class and a 3-D centre, edges, the
//! query robot's odometry poses and its robot-to-vertex observations (what the back-end's
//! observation constraints need). `#[repr(C)]`, versioned by service name.

use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// The most vertices a graph message carries. Our choice: the simulated districts' database
/// graphs have 80-210 vertices (annex G's query graphs 20-40).
pub const MAX_GRAPH_VERTICES: usize = 512;
/// The most edges (each once).
pub const MAX_GRAPH_EDGES: usize = 2048;
/// The most odometry poses (frames).
pub const MAX_GRAPH_POSES: usize = 256;
/// The most observations.
pub const MAX_GRAPH_OBSERVATIONS: usize = 4096;

/// What a graph message is for.
pub mod graph_role {
    /// A database graph: replaces the planner's database.
    pub const DATABASE: u32 = 1;
    /// A query graph: the planner answers with an estimate.
    pub const QUERY: u32 = 2;
}

/// Outcome of a query.
pub mod estimate_status {
    /// Localized: the pose and consistency are valid.
    pub const OK: u32 = 0;
    /// No database yet.
    pub const NO_DATABASE: u32 = 1;
    /// The query graph is empty or malformed (indices out of range, too many entries).
    pub const BAD_QUERY: u32 = 2;
    /// No descriptor matched the database.
    pub const NO_MATCHES: u32 = 3;
    /// Too few consistent matches (RANSAC).
    pub const NOT_CONSISTENT: u32 = 4;
}

/// A vertex: a class and its centre, m.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct GraphVertex {
    /// Class id.
    pub class: u32,
    /// Padding.
    pub reserved: u32,
    /// Centre (x, y, z), m.
    pub position: [f64; 3],
}

/// A body pose: position, m, and orientation as a unit quaternion (i, j, k, w).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct GraphPose {
    /// Position, m.
    pub position: [f64; 3],
    /// Orientation (i, j, k, w).
    pub rotation: [f64; 4],
}

/// A robot-to-vertex observation: vertex `vertex` seen from pose `frame` at `relative` (body
/// frame), m.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct GraphObservation {
    /// Pose index.
    pub frame: u32,
    /// Vertex index.
    pub vertex: u32,
    /// 1 for the vertex's first observation (where it stays when merged), else 0.
    pub first: u32,
    /// Padding.
    pub reserved: u32,
    /// The vertex in the body frame of the pose, m.
    pub relative: [f64; 3],
}

/// A semantic graph (a robot -> the X-View planner).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
pub struct SemanticGraphMsg {
    /// Message number, increasing (0 is never used); an estimate names the query's.
    pub seq: u64,
    /// Sender's time, ns.
    pub stamp_ns: u64,
    /// [`graph_role`].
    pub role: u32,
    /// Vertices in use.
    pub vertices_len: u32,
    /// Edges in use.
    pub edges_len: u32,
    /// Poses in use.
    pub poses_len: u32,
    /// Observations in use.
    pub observations_len: u32,
    /// Padding.
    pub reserved: u32,
    /// The sender's blob extraction and graph building of its last frame, ms (annex G Table
    /// I's first two stages happen where the frames are).
    pub last_frame_ms: [f64; 2],
    /// Vertices.
    pub vertices: [GraphVertex; MAX_GRAPH_VERTICES],
    /// Edges as vertex index pairs.
    pub edges: [[u32; 2]; MAX_GRAPH_EDGES],
    /// Odometry poses, in order.
    pub poses: [GraphPose; MAX_GRAPH_POSES],
    /// Observations.
    pub observations: [GraphObservation; MAX_GRAPH_OBSERVATIONS],
}

impl Default for SemanticGraphMsg {
    fn default() -> Self {
        Self {
            seq: 0,
            stamp_ns: 0,
            role: 0,
            vertices_len: 0,
            edges_len: 0,
            poses_len: 0,
            observations_len: 0,
            reserved: 0,
            last_frame_ms: [0.0; 2],
            vertices: [GraphVertex::default(); MAX_GRAPH_VERTICES],
            edges: [[0; 2]; MAX_GRAPH_EDGES],
            poses: [GraphPose::default(); MAX_GRAPH_POSES],
            observations: [GraphObservation::default(); MAX_GRAPH_OBSERVATIONS],
        }
    }
}

impl SemanticGraphMsg {
    /// The vertices in use.
    pub fn vertices(&self) -> &[GraphVertex] {
        &self.vertices[..(self.vertices_len as usize).min(MAX_GRAPH_VERTICES)]
    }

    /// The edges in use.
    pub fn edges(&self) -> &[[u32; 2]] {
        &self.edges[..(self.edges_len as usize).min(MAX_GRAPH_EDGES)]
    }

    /// The poses in use.
    pub fn poses(&self) -> &[GraphPose] {
        &self.poses[..(self.poses_len as usize).min(MAX_GRAPH_POSES)]
    }

    /// The observations in use.
    pub fn observations(&self) -> &[GraphObservation] {
        &self.observations[..(self.observations_len as usize).min(MAX_GRAPH_OBSERVATIONS)]
    }
}

/// Serialised with only the entries in use (records and logs stay small).
impl Serialize for SemanticGraphMsg {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut st = s.serialize_struct("SemanticGraphMsg", 8)?;
        st.serialize_field("seq", &self.seq)?;
        st.serialize_field("stamp_ns", &self.stamp_ns)?;
        st.serialize_field("role", &self.role)?;
        st.serialize_field("last_frame_ms", &self.last_frame_ms)?;
        st.serialize_field("vertices", self.vertices())?;
        st.serialize_field("edges", self.edges())?;
        st.serialize_field("poses", self.poses())?;
        st.serialize_field("observations", self.observations())?;
        st.end()
    }
}

#[derive(Deserialize)]
struct SemanticGraphRepr {
    seq: u64,
    stamp_ns: u64,
    role: u32,
    last_frame_ms: [f64; 2],
    vertices: Vec<GraphVertex>,
    edges: Vec<[u32; 2]>,
    poses: Vec<GraphPose>,
    observations: Vec<GraphObservation>,
}

impl<'de> Deserialize<'de> for SemanticGraphMsg {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let r = SemanticGraphRepr::deserialize(d)?;
        let too_many = |what: &str, n: usize, max: usize| {
            serde::de::Error::custom(format!("{n} {what}, more than {max}"))
        };
        if r.vertices.len() > MAX_GRAPH_VERTICES {
            return Err(too_many("vertices", r.vertices.len(), MAX_GRAPH_VERTICES));
        }
        if r.edges.len() > MAX_GRAPH_EDGES {
            return Err(too_many("edges", r.edges.len(), MAX_GRAPH_EDGES));
        }
        if r.poses.len() > MAX_GRAPH_POSES {
            return Err(too_many("poses", r.poses.len(), MAX_GRAPH_POSES));
        }
        if r.observations.len() > MAX_GRAPH_OBSERVATIONS {
            return Err(too_many(
                "observations",
                r.observations.len(),
                MAX_GRAPH_OBSERVATIONS,
            ));
        }
        let mut m = Self {
            seq: r.seq,
            stamp_ns: r.stamp_ns,
            role: r.role,
            last_frame_ms: r.last_frame_ms,
            vertices_len: r.vertices.len() as u32,
            edges_len: r.edges.len() as u32,
            poses_len: r.poses.len() as u32,
            observations_len: r.observations.len() as u32,
            ..Self::default()
        };
        m.vertices[..r.vertices.len()].copy_from_slice(&r.vertices);
        m.edges[..r.edges.len()].copy_from_slice(&r.edges);
        m.poses[..r.poses.len()].copy_from_slice(&r.poses);
        m.observations[..r.observations.len()].copy_from_slice(&r.observations);
        Ok(m)
    }
}

/// Time per stage of one localization, ms (annex G Table I).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct StageTimesMs {
    /// Blob extraction of the query's last frame (measured by the sender).
    pub blob_extraction: f64,
    /// Graph building of the query's last frame (measured by the sender).
    pub graph_building: f64,
    /// Descriptors.
    pub descriptors: f64,
    /// Matching.
    pub matching: f64,
    /// Back-end.
    pub back_end: f64,
}

/// The answer to a query graph (the X-View planner -> the robot).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
pub struct XviewEstimate {
    /// The query this answers.
    pub request_seq: u64,
    /// The database's message number the query was matched against (0: none).
    pub database_seq: u64,
    /// [`estimate_status`].
    pub status: u32,
    /// RANSAC inliers.
    pub inliers: u32,
    /// Candidate matches.
    pub matches: u32,
    /// Padding.
    pub reserved: u32,
    /// The query's latest body pose in the database frame.
    pub pose: GraphPose,
    /// Maps the query's odometry frame into the database frame.
    pub database_from_query: GraphPose,
    /// Consistency score, m (lower is more consistent; annex G's t_c thresholds it).
    pub consistency_m: f64,
    /// Time per stage.
    pub times_ms: StageTimesMs,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_are_clamped_and_serde_keeps_only_what_is_used() {
        let mut g = SemanticGraphMsg {
            seq: 4,
            role: graph_role::QUERY,
            vertices_len: 2,
            edges_len: 1,
            ..SemanticGraphMsg::default()
        };
        g.vertices[1] = GraphVertex {
            class: 4,
            reserved: 0,
            position: [1.0, 2.0, 3.0],
        };
        g.edges[0] = [0, 1];
        let text = serde_json::to_string(&g).expect("serialises");
        let back: SemanticGraphMsg = serde_json::from_str(&text).expect("parses");
        assert_eq!(back, g);
        assert!(text.len() < 400, "{text}");
        g.vertices_len = u32::MAX;
        assert_eq!(g.vertices().len(), MAX_GRAPH_VERTICES);
    }

    #[test]
    fn layouts_are_multiples_of_eight_bytes() {
        assert_eq!(std::mem::size_of::<GraphVertex>(), 32);
        assert_eq!(std::mem::size_of::<GraphObservation>(), 40);
        assert_eq!(std::mem::size_of::<SemanticGraphMsg>() % 8, 0);
        assert_eq!(std::mem::size_of::<XviewEstimate>() % 8, 0);
    }
}
