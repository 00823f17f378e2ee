//! The X-View planner's service (annex G): takes a database graph in (from one robot's view),
//! answers query graphs (from another's) with the query robot's pose in the database frame and
//! its consistency score, and answers liveness pings.
//!
//! Graphs travel as [`SemanticGraphMsg`]; [`graph_message`] and [`graph_from_message`] convert
//! to and from `xview`'s [`SemanticGraph`].

use std::time::Duration;

use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use ipc::catalogue;
use ipc::node::IpcError;
use ipc::{
    GraphObservation, GraphPose, GraphVertex, IpcNode, MAX_GRAPH_EDGES, MAX_GRAPH_OBSERVATIONS,
    MAX_GRAPH_POSES, MAX_GRAPH_VERTICES, SemanticGraphMsg, StageTimesMs, Transport, XviewEstimate,
    estimate_status, graph_role,
};
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use settings::xview::XviewMission;
use xview::graph::Observation;
use xview::{Database, SemanticGraph, Vertex, XView, XViewConfig, XViewError};

use crate::endpoints::Liveness;
use crate::serve::Service;

/// X-View's configuration for a mission: the crate's Airsim defaults, overridden by
/// `[xview.estimator]`; `Err(reason)` naming the X-View key when a value is out of range.
pub fn estimator_config(m: &XviewMission) -> Result<XViewConfig, String> {
    let e = &m.estimator;
    let mut c = XViewConfig::airsim(m.class_ids());
    c.graph.merge_distance_m = e.merge_distance_m;
    c.graph.edge_distance_m = e.edge_distance_m;
    c.walks.walks = e.walks as usize;
    c.walks.depth = e.walk_depth as usize;
    c.matching.top_k = e.top_k as usize;
    c.back_end.inlier_distance_m = e.inlier_distance_m;
    c.back_end.odometry_sigma_m = e.odometry_sigma_m;
    c.back_end.odometry_sigma_rad = e.odometry_sigma_rad;
    // As the crate's Airsim defaults (7.5 m for 15 m): a merged re-observation and a match may
    // be off by up to the merging distance, so half of it as one standard deviation.
    c.back_end.reobservation_sigma_m = e.merge_distance_m / 2.0;
    c.back_end.match_sigma_m = e.merge_distance_m / 2.0;
    c.validate().map_err(|err| err.to_string())?;
    Ok(c)
}

fn pose_message(p: &Isometry3<f64>) -> GraphPose {
    let t = p.translation.vector;
    let q = p.rotation.quaternion();
    GraphPose {
        position: [t.x, t.y, t.z],
        rotation: [q.i, q.j, q.k, q.w],
    }
}

fn pose_from_message(p: &GraphPose) -> Option<Isometry3<f64>> {
    let [i, j, k, w] = p.rotation;
    let q = Quaternion::new(w, i, j, k);
    let finite = p.position.iter().chain(&p.rotation).all(|v| v.is_finite());
    if !finite || q.norm() < 1e-9 {
        return None;
    }
    // A sender's unit quaternion is taken bit for bit (normalising it again would move its last
    // bits, and the back-end's estimate with them); anything else is normalised.
    let rotation = if (q.norm() - 1.0).abs() < 1e-12 {
        UnitQuaternion::new_unchecked(q)
    } else {
        UnitQuaternion::from_quaternion(q)
    };
    Some(Isometry3::from_parts(
        Translation3::new(p.position[0], p.position[1], p.position[2]),
        rotation,
    ))
}

/// `graph` as a message of `role` numbered `seq`; `Err` when it exceeds a capacity.
pub fn graph_message(
    graph: &SemanticGraph,
    role: u32,
    seq: u64,
) -> Result<Box<SemanticGraphMsg>, String> {
    let edges: Vec<[u32; 2]> = graph
        .adjacency
        .iter()
        .enumerate()
        .flat_map(|(a, n)| {
            n.iter()
                .filter(move |&&b| b > a)
                .map(move |&b| [a as u32, b as u32])
        })
        .collect();
    for (what, n, max) in [
        ("vertices", graph.vertices.len(), MAX_GRAPH_VERTICES),
        ("edges", edges.len(), MAX_GRAPH_EDGES),
        ("poses", graph.poses.len(), MAX_GRAPH_POSES),
        (
            "observations",
            graph.observations.len(),
            MAX_GRAPH_OBSERVATIONS,
        ),
    ] {
        if n > max {
            return Err(format!(
                "the graph has {n} {what}, more than a message carries ({max})"
            ));
        }
    }
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    let mut m = Box::new(SemanticGraphMsg {
        seq,
        role,
        vertices_len: graph.vertices.len() as u32,
        edges_len: edges.len() as u32,
        poses_len: graph.poses.len() as u32,
        observations_len: graph.observations.len() as u32,
        last_frame_ms: [
            ms(graph.last_frame.blob_extraction),
            ms(graph.last_frame.graph_building),
        ],
        ..SemanticGraphMsg::default()
    });
    for (slot, v) in m.vertices.iter_mut().zip(&graph.vertices) {
        *slot = GraphVertex {
            class: u32::from(v.class),
            reserved: 0,
            position: [v.position.x, v.position.y, v.position.z],
        };
    }
    m.edges[..edges.len()].copy_from_slice(&edges);
    for (slot, p) in m.poses.iter_mut().zip(&graph.poses) {
        *slot = pose_message(p);
    }
    for (slot, o) in m.observations.iter_mut().zip(&graph.observations) {
        *slot = GraphObservation {
            frame: o.frame as u32,
            vertex: o.vertex as u32,
            first: u32::from(o.first),
            reserved: 0,
            relative: [o.relative.x, o.relative.y, o.relative.z],
        };
    }
    Ok(m)
}

/// The graph a message carries; `Err` naming what is malformed.
pub fn graph_from_message(m: &SemanticGraphMsg) -> Result<SemanticGraph, String> {
    let vertices: Vec<Vertex> = m
        .vertices()
        .iter()
        .map(|v| {
            let class = u8::try_from(v.class).map_err(|_| format!("class {} > 255", v.class))?;
            if !v.position.iter().all(|x| x.is_finite()) {
                return Err("a vertex position is not finite".to_string());
            }
            Ok(Vertex {
                class,
                position: Point3::new(v.position[0], v.position[1], v.position[2]),
            })
        })
        .collect::<Result<_, _>>()?;
    let n = vertices.len();
    let edges: Vec<(usize, usize)> = m
        .edges()
        .iter()
        .map(|e| (e[0] as usize, e[1] as usize))
        .collect();
    if let Some(e) = edges.iter().find(|e| e.0 >= n || e.1 >= n) {
        return Err(format!("edge {e:?} names a vertex beyond {n}"));
    }
    let mut graph = SemanticGraph::from_parts(vertices, &edges);
    graph.poses = m
        .poses()
        .iter()
        .map(|p| pose_from_message(p).ok_or_else(|| "a pose is not finite".to_string()))
        .collect::<Result<_, _>>()?;
    let frames = graph.poses.len();
    graph.observations = m
        .observations()
        .iter()
        .map(|o| {
            if o.frame as usize >= frames || o.vertex as usize >= n {
                return Err(format!(
                    "observation of vertex {} from pose {} is out of range",
                    o.vertex, o.frame
                ));
            }
            Ok(Observation {
                frame: o.frame as usize,
                vertex: o.vertex as usize,
                relative: Vector3::new(o.relative[0], o.relative[1], o.relative[2]),
                first: o.first != 0,
            })
        })
        .collect::<Result<_, _>>()?;
    let from_ms = |v: f64| Duration::from_secs_f64((v / 1e3).clamp(0.0, 1e6));
    graph.last_frame.blob_extraction = from_ms(m.last_frame_ms[0]);
    graph.last_frame.graph_building = from_ms(m.last_frame_ms[1]);
    Ok(graph)
}

/// The X-View planner's state: the localizer and the database it matches against.
pub struct XviewState {
    xv: XView,
    database: Option<(u64, Database)>,
}

impl XviewState {
    /// A planner with `xv` and no database yet.
    pub fn new(xv: XView) -> Self {
        Self { xv, database: None }
    }

    /// Takes a database graph in (replacing the one before); `Err` when it is malformed.
    pub fn set_database(&mut self, m: &SemanticGraphMsg) -> Result<(), String> {
        let graph = graph_from_message(m)?;
        log::info!(
            "database {}: {} vertices, {} edges",
            m.seq,
            graph.vertices.len(),
            graph.edge_count()
        );
        self.database = Some((m.seq, self.xv.database(graph)));
        Ok(())
    }

    /// Answers a query graph.
    pub fn answer(&self, m: &SemanticGraphMsg) -> XviewEstimate {
        let mut e = XviewEstimate {
            request_seq: m.seq,
            ..XviewEstimate::default()
        };
        let Some((db_seq, db)) = &self.database else {
            e.status = estimate_status::NO_DATABASE;
            return e;
        };
        e.database_seq = *db_seq;
        let query = match graph_from_message(m) {
            Ok(g) => g,
            Err(reason) => {
                log::warn!("query {}: {reason}", m.seq);
                e.status = estimate_status::BAD_QUERY;
                return e;
            }
        };
        match self.xv.localize(&query, db) {
            Ok(loc) => {
                let ms = |d: Duration| d.as_secs_f64() * 1e3;
                let t = loc.timings;
                e.status = estimate_status::OK;
                e.inliers = loc.inliers as u32;
                e.matches = loc.matches as u32;
                e.pose = pose_message(&loc.pose);
                e.database_from_query = pose_message(&loc.database_from_query);
                e.consistency_m = loc.consistency_m;
                e.times_ms = StageTimesMs {
                    blob_extraction: ms(t.blob_extraction),
                    graph_building: ms(t.graph_building),
                    descriptors: ms(t.descriptors),
                    matching: ms(t.matching),
                    back_end: ms(t.back_end),
                };
            }
            Err(err) => {
                log::info!("query {}: {err}", m.seq);
                e.status = match err {
                    XViewError::NoMatches => estimate_status::NO_MATCHES,
                    XViewError::EmptyQuery => estimate_status::BAD_QUERY,
                    _ => estimate_status::NOT_CONSISTENT,
                };
            }
        }
        e
    }
}

/// The pose of an estimate message (`None` when not finite).
pub fn estimate_pose(p: &GraphPose) -> Option<Isometry3<f64>> {
    pose_from_message(p)
}

/// The X-View planner's service: its state and endpoints, served by [`crate::serve::serve`].
pub struct XviewService {
    state: XviewState,
    graphs: Subscriber<Transport, SemanticGraphMsg, ()>,
    estimates: Publisher<Transport, XviewEstimate, ()>,
    liveness: Liveness,
}

impl XviewService {
    /// Opens `robot`'s X-View services in `namespace` for `state`.
    pub fn open(
        node: &IpcNode,
        namespace: &str,
        robot: &str,
        state: XviewState,
    ) -> Result<Self, IpcError> {
        Ok(Self {
            state,
            graphs: catalogue::XVIEW_GRAPH.subscriber(node, namespace, robot)?,
            estimates: catalogue::XVIEW_ESTIMATE.publisher(node, namespace, robot)?,
            liveness: Liveness::open(
                node,
                namespace,
                robot,
                &catalogue::XVIEW_PING,
                &catalogue::XVIEW_PONG,
            )?,
        })
    }
}

impl Service for XviewService {
    fn poll(&mut self) -> bool {
        let mut busy = self.liveness.answer_pings(0);
        // In arrival order: a database sent before a query is the one the query is matched to.
        while let Ok(Some(sample)) = self.graphs.receive() {
            busy = true;
            let m: &SemanticGraphMsg = &sample;
            match m.role {
                graph_role::DATABASE => {
                    if let Err(reason) = self.state.set_database(m) {
                        log::warn!("database {} refused: {reason}", m.seq);
                    }
                }
                graph_role::QUERY => {
                    let e = self.state.answer(m);
                    if let Err(err) = self.estimates.send_copy(e) {
                        log::warn!("estimate {} not sent: {err:?}", e.request_seq);
                    }
                }
                other => log::warn!("graph {} has unknown role {other}", m.seq),
            }
        }
        busy
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_graph_survives_the_message_and_bad_indices_are_refused() {
        let mut g = SemanticGraph::from_parts(
            vec![
                Vertex {
                    class: 4,
                    position: Point3::new(1.0, 2.0, 3.0),
                },
                Vertex {
                    class: 5,
                    position: Point3::new(-4.0, 0.5, 1.0),
                },
            ],
            &[(0, 1)],
        );
        g.poses = vec![Isometry3::new(
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::z() * 0.3,
        )];
        g.observations = vec![Observation {
            frame: 0,
            vertex: 1,
            relative: Vector3::new(3.0, 1.0, 0.0),
            first: true,
        }];
        let m = graph_message(&g, graph_role::QUERY, 7).expect("fits");
        let back = graph_from_message(&m).expect("valid");
        assert_eq!(back.vertices, g.vertices);
        assert_eq!(back.adjacency, g.adjacency);
        assert_eq!(back.observations, g.observations);
        assert!((back.poses[0].translation.vector - g.poses[0].translation.vector).norm() < 1e-12);
        assert!(back.poses[0].rotation.angle_to(&g.poses[0].rotation) < 1e-12);
        let mut bad = *m;
        bad.edges[0] = [0, 9];
        assert!(graph_from_message(&bad).is_err());
    }

    #[test]
    fn a_query_before_any_database_is_answered_no_database() {
        let xv = XView::new(XViewConfig::airsim(vec![4, 5])).expect("valid");
        let state = XviewState::new(xv);
        let e = state.answer(&SemanticGraphMsg {
            seq: 3,
            role: graph_role::QUERY,
            ..SemanticGraphMsg::default()
        });
        assert_eq!((e.request_seq, e.status), (3, estimate_status::NO_DATABASE));
    }
}
