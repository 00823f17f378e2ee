//! Semantic graphs (annex G §III-B): vertices of a class at a 3-D position, undirected edges
//! between vertices closer than the edge distance, grown frame by frame with same-class vertices
//! within the merging distance merged into their first observation.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use nalgebra::{Isometry3, Point3, Vector3};

use crate::blobs::BlobExtractor;
use crate::config::{GraphConfig, XViewConfig};
use crate::{SemanticFrame, XViewError};

/// A vertex: a class and where it was first seen (annex G: v_j = {l_j, p_j}).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Vertex {
    /// Class id.
    pub class: u8,
    /// Position in the graph's frame, metres.
    pub position: Point3<f64>,
}

/// A robot-to-vertex observation: which frame saw which vertex, and where, in the frame's
/// gravity-aligned body frame (rotated by the body's yaw only).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Index of the frame (its pose in [`SemanticGraph::poses`]).
    pub frame: usize,
    /// Index of the vertex.
    pub vertex: usize,
    /// The blob's centre relative to the robot, yaw-aligned body frame, metres.
    pub relative: Vector3<f64>,
    /// Whether this observation created the vertex (later ones were merged into it).
    pub first: bool,
}

/// How long the last frame took in the stages before description (annex G Table I).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FrameTimings {
    /// Blob extraction.
    pub blob_extraction: Duration,
    /// Insertion into the graph (merging, edges).
    pub graph_building: Duration,
}

/// A semantic graph with the robot poses and observations that built it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SemanticGraph {
    /// Vertices.
    pub vertices: Vec<Vertex>,
    /// Neighbours of each vertex, no self-loops, no duplicates.
    pub adjacency: Vec<Vec<usize>>,
    /// Body pose of every frame, graph frame (the robot's odometry).
    pub poses: Vec<Isometry3<f64>>,
    /// Every robot-to-vertex observation.
    pub observations: Vec<Observation>,
    /// Timings of the last frame added.
    pub last_frame: FrameTimings,
}

impl SemanticGraph {
    /// A graph of the given vertices joined by the given edges (tests and hand-built maps).
    pub fn from_parts(vertices: Vec<Vertex>, edges: &[(usize, usize)]) -> Self {
        let mut adjacency = vec![Vec::new(); vertices.len()];
        for &(a, b) in edges {
            if a != b && a < vertices.len() && b < vertices.len() && !adjacency[a].contains(&b) {
                adjacency[a].push(b);
                adjacency[b].push(a);
            }
        }
        Self {
            vertices,
            adjacency,
            ..Self::default()
        }
    }

    /// Number of undirected edges.
    pub fn edge_count(&self) -> usize {
        self.adjacency.iter().map(Vec::len).sum::<usize>() / 2
    }
}

/// Builds a graph from a sequence of frames and their body poses.
#[derive(Debug, Clone)]
pub struct GraphBuilder {
    config: GraphConfig,
    extractor: BlobExtractor,
    graph: SemanticGraph,
    /// Spatial hash of the vertices, cells of the larger of the two distances.
    cells: HashMap<[i64; 3], Vec<usize>>,
    cell: f64,
}

impl GraphBuilder {
    /// An empty graph; fails on an invalid configuration.
    pub fn new(config: &XViewConfig) -> Result<Self, XViewError> {
        config.validate()?;
        Ok(Self::from_valid(config))
    }

    /// The same for a configuration already validated (by [`crate::XView::new`]).
    pub(crate) fn from_valid(config: &XViewConfig) -> Self {
        Self {
            config: config.graph,
            extractor: BlobExtractor::new(config.blobs.clone()),
            graph: SemanticGraph::default(),
            cells: HashMap::new(),
            cell: config
                .graph
                .merge_distance_m
                .max(config.graph.edge_distance_m),
        }
    }

    /// Extracts the frame's blobs and inserts them as seen from `body_pose` (graph frame).
    pub fn add_frame(
        &mut self,
        frame: &SemanticFrame,
        body_pose: &Isometry3<f64>,
    ) -> Result<FrameTimings, XViewError> {
        let start = Instant::now();
        let blobs = self.extractor.extract(frame)?;
        let extracted = Instant::now();
        let index = self.graph.poses.len();
        self.graph.poses.push(*body_pose);
        let yaw_frame = yaw_only(body_pose);
        for blob in blobs {
            let position = body_pose * blob.centre;
            let relative = yaw_frame
                .inverse_transform_vector(&(position - yaw_frame.translation.vector).coords);
            let (vertex, first) = match self.nearest_same_class(blob.class, &position) {
                Some(v) => (v, false),
                None => (self.insert(blob.class, position), true),
            };
            self.graph.observations.push(Observation {
                frame: index,
                vertex,
                relative,
                first,
            });
        }
        let timings = FrameTimings {
            blob_extraction: extracted - start,
            graph_building: extracted.elapsed(),
        };
        self.graph.last_frame = timings;
        Ok(timings)
    }

    /// The graph so far.
    pub fn graph(&self) -> &SemanticGraph {
        &self.graph
    }

    /// The graph, ending the building.
    pub fn into_graph(self) -> SemanticGraph {
        self.graph
    }

    fn key(&self, p: &Point3<f64>) -> [i64; 3] {
        [
            (p.x / self.cell).floor() as i64,
            (p.y / self.cell).floor() as i64,
            (p.z / self.cell).floor() as i64,
        ]
    }

    /// Vertices in the 27 cells around p.
    fn near(&self, p: &Point3<f64>) -> impl Iterator<Item = usize> + '_ {
        let k = self.key(p);
        (-1..=1).flat_map(move |dx| {
            (-1..=1).flat_map(move |dy| {
                (-1..=1).flat_map(move |dz| {
                    self.cells
                        .get(&[k[0] + dx, k[1] + dy, k[2] + dz])
                        .into_iter()
                        .flatten()
                        .copied()
                })
            })
        })
    }

    fn nearest_same_class(&self, class: u8, p: &Point3<f64>) -> Option<usize> {
        self.near(p)
            .filter(|&v| self.graph.vertices[v].class == class)
            .map(|v| (v, (self.graph.vertices[v].position - p).norm()))
            .filter(|&(_, d)| d < self.config.merge_distance_m)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(v, _)| v)
    }

    /// A new vertex, joined to every vertex within the edge distance. Vertices never move (they
    /// stay at their first observation), so the edges are exactly the pairs within the distance.
    fn insert(&mut self, class: u8, position: Point3<f64>) -> usize {
        let id = self.graph.vertices.len();
        let mut neighbours: Vec<usize> = self
            .near(&position)
            .filter(|&v| {
                (self.graph.vertices[v].position - position).norm() < self.config.edge_distance_m
            })
            .collect();
        // Ascending, as a graph rebuilt from its edge list has them (the planner process's copy):
        // the random walks pick neighbours by position in this list, so the order must not
        // depend on the spatial index's cell order.
        neighbours.sort_unstable();
        for &n in &neighbours {
            self.graph.adjacency[n].push(id);
        }
        self.graph.vertices.push(Vertex { class, position });
        self.graph.adjacency.push(neighbours);
        let key = self.key(&position);
        self.cells.entry(key).or_default().push(id);
        id
    }
}

/// The pose's translation with its yaw only (the frame the back-end's 4-DoF poses live in).
pub(crate) fn yaw_only(pose: &Isometry3<f64>) -> Isometry3<f64> {
    Isometry3::new(pose.translation.vector, Vector3::z() * yaw(pose))
}

/// Yaw of a pose: heading of its x axis in the horizontal plane.
pub(crate) fn yaw(pose: &Isometry3<f64>) -> f64 {
    let x = pose.rotation * Vector3::x();
    x.y.atan2(x.x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Intrinsics;

    /// A 20×20 frame looking straight ahead (identity mount), with class blocks at depth 10.
    fn frame(blocks: &[(u32, u8)]) -> SemanticFrame {
        let mut f = SemanticFrame {
            width: 40,
            height: 20,
            class: vec![0; 800],
            depth: vec![10.0; 800],
            intrinsics: Intrinsics {
                fx: 20.0,
                fy: 20.0,
                cx: 20.0,
                cy: 10.0,
            },
            mount: Isometry3::identity(),
        };
        for &(x0, c) in blocks {
            for y in 5..15 {
                for x in x0..x0 + 8 {
                    f.class[y * 40 + x as usize] = c;
                }
            }
        }
        f
    }

    fn config() -> XViewConfig {
        let mut c = XViewConfig::airsim(vec![1, 2]);
        c.graph.merge_distance_m = 3.0;
        c.graph.edge_distance_m = 5.5;
        c
    }

    #[test]
    fn same_class_within_merging_distance_merges_into_first_observation() {
        let mut b = GraphBuilder::new(&config()).expect("valid config");
        let f = frame(&[(2, 1), (14, 2), (28, 1)]);
        b.add_frame(&f, &Isometry3::identity())
            .expect("valid frame");
        let first: Vec<Vertex> = b.graph().vertices.clone();
        assert_eq!(first.len(), 3);
        // Moved 1 m along x (camera x): same-class blobs land 1 m from their vertices.
        b.add_frame(&f, &Isometry3::translation(1.0, 0.0, 0.0))
            .expect("valid frame");
        assert_eq!(
            b.graph().vertices,
            first,
            "merged, kept at the first observation"
        );
        assert_eq!(b.graph().observations.len(), 6);
        assert_eq!(b.graph().observations.iter().filter(|o| o.first).count(), 3);
        // Moved 20 m: new vertices.
        b.add_frame(&f, &Isometry3::translation(20.0, 0.0, 0.0))
            .expect("valid frame");
        assert_eq!(b.graph().vertices.len(), 6);
    }

    #[test]
    fn edges_join_vertices_within_the_edge_distance() {
        let mut b = GraphBuilder::new(&config()).expect("valid config");
        // Blob centres at x = (6 - 20) / 20 * 10 = -7, -1, +6 m: gaps of 6 and 7 m.
        b.add_frame(&frame(&[(2, 1), (14, 2), (28, 1)]), &Isometry3::identity())
            .expect("valid frame");
        let g = b.graph();
        assert_eq!(g.edge_count(), 0, "no gap is below 6 m; {g:?}");
        let mut c = config();
        c.graph.edge_distance_m = 6.5;
        let mut b = GraphBuilder::new(&c).expect("valid config");
        b.add_frame(&frame(&[(2, 1), (14, 2), (28, 1)]), &Isometry3::identity())
            .expect("valid frame");
        let g = b.graph();
        // Vertices come class by class: 0 (class 1, x = -7), 1 (class 1, x = 6), 2 (class 2, x = -1).
        assert_eq!(g.edge_count(), 1);
        assert_eq!(g.adjacency[0], vec![2]);
        assert_eq!(g.adjacency[2], vec![0]);
        assert!(g.adjacency[1].is_empty());
    }

    #[test]
    fn observations_are_relative_to_the_yaw_aligned_body() {
        let mut b = GraphBuilder::new(&config()).expect("valid config");
        let pose = Isometry3::new(Vector3::new(5.0, 2.0, 0.0), Vector3::z() * 0.5);
        b.add_frame(&frame(&[(14, 2)]), &pose).expect("valid frame");
        let g = b.graph();
        let o = g.observations[0];
        let back = pose * Point3::from(o.relative);
        assert!((back - g.vertices[0].position).norm() < 1e-9);
    }
}
