//! X-View: graph-based semantic multi-view localization (reference annex G).
//!
//! Semantically segmented frames with depth become a semantic graph (blobs of a class, merged
//! into their first observation, joined by 3-D proximity); random-walk descriptors of the query
//! graph's vertices are matched to a database graph's through a hash index of walks; RANSAC
//! rejects inconsistent matches and Gauss-Newton estimates the query robot's pose in the database
//! frame. The database may come from another robot's view (aerial to ground).
//!
//! A planner-side algorithm (DESIGN.md): no I/O, it allocates, it is not meant for the control
//! loop. Each result carries the time each stage took, as annex G Table I reports them.

pub mod backend;
pub mod blobs;
mod config;
mod error;
mod frame;
pub mod graph;
pub mod matching;
pub mod walks;

use std::time::{Duration, Instant};

use nalgebra::Isometry3;

pub use config::{BackEndConfig, BlobConfig, GraphConfig, MatchConfig, WalkConfig, XViewConfig};
pub use error::XViewError;
pub use frame::{Intrinsics, SemanticFrame};
pub use graph::{FrameTimings, GraphBuilder, SemanticGraph, Vertex};
pub use matching::{Match, WalkIndex};
pub use walks::Descriptors;

/// Time per stage of one localization (annex G Table I).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StageTimings {
    /// Blob extraction of the query's last frame.
    pub blob_extraction: Duration,
    /// Insertion of the query's last frame into its graph.
    pub graph_building: Duration,
    /// Random walks of the query graph.
    pub descriptors: Duration,
    /// Matching to the database.
    pub matching: Duration,
    /// RANSAC and Gauss-Newton.
    pub back_end: Duration,
}

impl StageTimings {
    /// Sum of the stages.
    pub fn total(&self) -> Duration {
        self.blob_extraction
            + self.graph_building
            + self.descriptors
            + self.matching
            + self.back_end
    }
}

/// A database graph ready for matching: its descriptors and their index.
#[derive(Debug, Clone, PartialEq)]
pub struct Database {
    /// The graph.
    pub graph: SemanticGraph,
    /// Its vertices' descriptors.
    pub descriptors: Descriptors,
    /// The walks' index.
    pub index: WalkIndex,
}

/// Where the query robot is in the database frame, and how much to trust it.
#[derive(Debug, Clone, PartialEq)]
pub struct Localization {
    /// The query's latest body pose in the database frame (roll and pitch from its odometry).
    pub pose: Isometry3<f64>,
    /// Maps the query's odometry frame into the database frame, at the latest pose.
    pub database_from_query: Isometry3<f64>,
    /// RMS distance of the accepted matches' vertices after optimisation, metres: the deviation
    /// from the consensus that annex G §IV-C thresholds (t_c) to accept a localization; lower
    /// is more consistent.
    pub consistency_m: f64,
    /// Accepted (RANSAC inlier) matches.
    pub inliers: usize,
    /// Candidate matches (top-k of every query vertex).
    pub matches: usize,
    /// Vertices of the query graph.
    pub query_vertices: usize,
    /// Time per stage.
    pub timings: StageTimings,
}

/// The X-View localizer: a validated configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct XView {
    config: XViewConfig,
}

impl XView {
    /// Validates the configuration.
    pub fn new(config: XViewConfig) -> Result<Self, XViewError> {
        config.validate()?;
        Ok(Self { config })
    }

    /// The configuration.
    pub fn config(&self) -> &XViewConfig {
        &self.config
    }

    /// An empty graph builder with this configuration (for a query or a database).
    pub fn graph_builder(&self) -> GraphBuilder {
        GraphBuilder::from_valid(&self.config)
    }

    /// Builds a graph from frames and their body poses, in order.
    pub fn build_graph<'a>(
        &self,
        frames: impl IntoIterator<Item = (&'a SemanticFrame, &'a Isometry3<f64>)>,
    ) -> Result<SemanticGraph, XViewError> {
        let mut b = self.graph_builder();
        for (f, p) in frames {
            b.add_frame(f, p)?;
        }
        Ok(b.into_graph())
    }

    /// Describes and indexes a database graph.
    pub fn database(&self, graph: SemanticGraph) -> Database {
        let descriptors = walks::describe(&graph, &self.config.walks);
        let index = WalkIndex::new(&descriptors);
        Database {
            graph,
            descriptors,
            index,
        }
    }

    /// Localizes a query graph in a database: descriptors, matching, RANSAC, Gauss-Newton.
    pub fn localize(
        &self,
        query: &SemanticGraph,
        database: &Database,
    ) -> Result<Localization, XViewError> {
        if query.vertices.is_empty() || query.poses.is_empty() {
            return Err(XViewError::EmptyQuery);
        }
        let mut timings = StageTimings {
            blob_extraction: query.last_frame.blob_extraction,
            graph_building: query.last_frame.graph_building,
            ..StageTimings::default()
        };
        let t0 = Instant::now();
        let descriptors = walks::describe(query, &self.config.walks);
        let t1 = Instant::now();
        let matches =
            matching::match_descriptors(&descriptors, &database.index, &self.config.matching);
        let t2 = Instant::now();
        timings.descriptors = t1 - t0;
        timings.matching = t2 - t1;
        if matches.is_empty() {
            return Err(XViewError::NoMatches);
        }
        let q: Vec<_> = query.vertices.iter().map(|v| v.position).collect();
        let d: Vec<_> = database.graph.vertices.iter().map(|v| v.position).collect();
        let consensus = backend::ransac(&q, &d, &matches, &self.config.back_end)?;
        let solution = backend::optimise(
            query,
            &database.graph,
            &consensus.inliers,
            &consensus.database_from_query,
            &self.config.back_end,
        )?;
        timings.back_end = t2.elapsed();
        let sq: f64 = consensus
            .inliers
            .iter()
            .map(|m| {
                let p = solution
                    .vertices
                    .get(&m.query)
                    .copied()
                    .unwrap_or(q[m.query]);
                (p - d[m.database]).norm_squared()
            })
            .sum();
        let consistency_m = (sq / consensus.inliers.len() as f64).sqrt();
        let last = query.poses.len() - 1;
        let odom_last = query.poses[last];
        let est = solution.poses[last].to_isometry();
        // Keep the odometry's roll and pitch: the back-end estimates x, y, z and yaw only.
        let pose = est * (graph::yaw_only(&odom_last).inverse() * odom_last);
        Ok(Localization {
            pose,
            database_from_query: pose * odom_last.inverse(),
            consistency_m,
            inliers: consensus.inliers.len(),
            matches: matches.len(),
            query_vertices: query.vertices.len(),
            timings,
        })
    }

    /// Builds the query graph from frames and body poses (its odometry) and localizes it: the
    /// whole pipeline in one call, for a planner.
    pub fn localize_frames<'a>(
        &self,
        frames: impl IntoIterator<Item = (&'a SemanticFrame, &'a Isometry3<f64>)>,
        database: &Database,
    ) -> Result<Localization, XViewError> {
        let query = self.build_graph(frames)?;
        self.localize(&query, database)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::{Observation, Vertex};
    use nalgebra::{Point3, Vector3};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A query graph in its odometry frame (12 poses along x observing 40 vertices of 6 classes
    /// joined by proximity) and the same graph moved by `truth` as the database.
    fn graphs(truth: &Isometry3<f64>) -> (SemanticGraph, SemanticGraph) {
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let vertices: Vec<Vertex> = (0..40)
            .map(|_| Vertex {
                class: rng.random_range(1..7),
                position: Point3::new(
                    rng.random_range(-10.0..80.0),
                    rng.random_range(-30.0..30.0),
                    rng.random_range(0.0..8.0),
                ),
            })
            .collect();
        let mut edges = Vec::new();
        for a in 0..40 {
            for b in a + 1..40 {
                if (vertices[a].position - vertices[b].position).norm() < 20.0 {
                    edges.push((a, b));
                }
            }
        }
        let poses: Vec<Isometry3<f64>> = (0..12)
            .map(|i| {
                Isometry3::new(
                    Vector3::new(6.0 * i as f64, 0.0, 0.0),
                    Vector3::z() * 0.02 * i as f64,
                )
            })
            .collect();
        let mut query = SemanticGraph::from_parts(vertices.clone(), &edges);
        for (v, vert) in vertices.iter().enumerate() {
            // First seen from the nearest pose.
            let (f, pose) = poses
                .iter()
                .enumerate()
                .min_by(|a, b| {
                    let da = (a.1.translation.vector - vert.position.coords).norm();
                    let db = (b.1.translation.vector - vert.position.coords).norm();
                    da.total_cmp(&db)
                })
                .unwrap_or((0, &poses[0]));
            query.observations.push(Observation {
                frame: f,
                vertex: v,
                relative: pose
                    .inverse_transform_vector(&(vert.position.coords - pose.translation.vector)),
                first: true,
            });
        }
        query.poses = poses;
        let moved: Vec<Vertex> = vertices
            .iter()
            .map(|v| Vertex {
                class: v.class,
                position: truth * v.position,
            })
            .collect();
        (query, SemanticGraph::from_parts(moved, &edges))
    }

    #[test]
    fn localizes_a_graph_in_a_moved_copy_of_itself() {
        let truth = Isometry3::new(Vector3::new(150.0, -60.0, 0.5), Vector3::z() * 2.4);
        let (query, db_graph) = graphs(&truth);
        let xv = XView::new(XViewConfig::airsim(vec![1, 2, 3, 4, 5, 6])).expect("valid config");
        let db = xv.database(db_graph);
        let loc = xv.localize(&query, &db).expect("localized");
        let expected = truth * query.poses[11];
        assert!(
            (loc.pose.translation.vector - expected.translation.vector).norm() < 1e-3,
            "{} vs {}",
            loc.pose.translation.vector,
            expected.translation.vector
        );
        assert!(loc.pose.rotation.angle_to(&expected.rotation) < 1e-4);
        assert!(
            loc.consistency_m < 1e-3,
            "exact copy: {}",
            loc.consistency_m
        );
        assert!(loc.inliers >= 30, "{} inliers", loc.inliers);
        assert!(
            (loc.database_from_query.translation.vector - truth.translation.vector).norm() < 1e-3
        );
    }

    #[test]
    fn an_empty_query_is_an_error() {
        let xv = XView::new(XViewConfig::airsim(vec![1])).expect("valid config");
        let db = xv.database(SemanticGraph::default());
        assert_eq!(
            xv.localize(&SemanticGraph::default(), &db),
            Err(XViewError::EmptyQuery)
        );
    }
}
