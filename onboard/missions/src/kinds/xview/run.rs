//! One trial: build the database and the query graphs, localize the query, score the estimate
//! against the simulator's truth (which X-View never sees).

use nalgebra::{Isometry3, Point3};
use serde::Serialize;
use settings::xview::XviewMission;
use xview::{Localization, SemanticGraph, XView, XViewConfig};

use super::setup::{Scenario, Sequence, TrialDraw, scenario};
use crate::error::MissionError;

/// X-View's configuration for the mission (the same the planner process builds).
pub fn estimator_config(m: &XviewMission) -> Result<XViewConfig, MissionError> {
    planners::xview_service::estimator_config(m)
        .map_err(|reason| MissionError::Usage(format!("[xview.estimator]: {reason}")))
}

/// Time per stage of the trial's last query frame, ms (annex G Table I).
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct FrameTimesMs {
    /// Blob extraction.
    pub blob_extraction: f64,
    /// Insertion into the query graph.
    pub graph_building: f64,
    /// Random-walk descriptors.
    pub descriptors: f64,
    /// Matching.
    pub matching: f64,
    /// RANSAC and Gauss-Newton.
    pub back_end: f64,
    /// Sum of the stages.
    pub total: f64,
}

impl FrameTimesMs {
    /// The stages of a localization.
    pub fn of(l: &Localization) -> Self {
        let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
        let t = l.timings;
        Self {
            blob_extraction: ms(t.blob_extraction),
            graph_building: ms(t.graph_building),
            descriptors: ms(t.descriptors),
            matching: ms(t.matching),
            back_end: ms(t.back_end),
            total: ms(t.total()),
        }
    }
}

/// An estimate, from X-View in this process or from the planner process.
#[derive(Debug, Clone, Copy)]
pub struct Estimate {
    /// The query's latest body pose in the database frame.
    pub pose: Isometry3<f64>,
    /// Maps the query's odometry frame into the database frame.
    pub database_from_query: Isometry3<f64>,
    /// Consistency score, m.
    pub consistency_m: f64,
    /// RANSAC inliers.
    pub inliers: usize,
    /// Candidate matches.
    pub matches: usize,
    /// Time per stage.
    pub times: FrameTimesMs,
}

impl Estimate {
    fn of(l: &Localization) -> Self {
        Self {
            pose: l.pose,
            database_from_query: l.database_from_query,
            consistency_m: l.consistency_m,
            inliers: l.inliers,
            matches: l.matches,
            times: FrameTimesMs::of(l),
        }
    }
}

/// Where the graphs are localized.
pub enum Localizer<'a> {
    /// X-View in this process.
    InProcess,
    /// The X-View planner process.
    Process(&'a mut super::process::XviewClient),
}

/// One trial's figures.
#[derive(Debug, Clone, Serialize)]
pub struct TrialFigures {
    /// What the trial drew.
    pub draw: TrialDraw,
    /// Database graph: vertices and edges.
    pub database_vertices: usize,
    /// Database graph edges.
    pub database_edges: usize,
    /// Query graph vertices.
    pub query_vertices: usize,
    /// Query graph edges.
    pub query_edges: usize,
    /// X-View returned an estimate.
    pub localized: bool,
    /// Why not, when it did not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub declined: Option<String>,
    /// Distance of the estimated position from where the database's map has the true place,
    /// m: X-View estimates the pose in the database's frame, which drifts with the database
    /// robot's odometry (annex G's databases use the datasets' true poses, so there the two
    /// errors are one).
    pub error_m: Option<f64>,
    /// Distance of the estimated position from the true one in the world, m: the error above
    /// plus the database map's own drift at that place.
    pub world_error_m: Option<f64>,
    /// How far the database's map has drifted from the world at the query's true last place,
    /// m.
    pub map_drift_m: f64,
    /// The estimate's consistency score, m (lower is more consistent).
    pub consistency_m: Option<f64>,
    /// RANSAC inliers.
    pub inliers: usize,
    /// Candidate matches.
    pub matches: usize,
    /// Time per stage of the last query frame.
    pub times_ms: Option<FrameTimesMs>,
}

/// What a trial leaves for the pictures.
pub struct TrialTrace {
    /// The database graph.
    pub database: SemanticGraph,
    /// The query graph, in its odometry frame.
    pub query: SemanticGraph,
    /// Maps the query's odometry frame into the database frame, when localized.
    pub database_from_query: Option<Isometry3<f64>>,
    /// True query poses, world frame.
    pub query_truth: Vec<Isometry3<f64>>,
    /// True database poses, world frame.
    pub database_truth: Vec<Isometry3<f64>>,
    /// The district's extent, (min, max) corners, m.
    pub extent: [[f64; 2]; 2],
}

/// Where the database's map has the world point `p`: carried through the database frame whose
/// true pose is nearest `p` horizontally (the map is rigid near each of its poses, with the
/// drift its odometry had there).
pub fn in_database_map(database: &Sequence, p: &Point3<f64>) -> Point3<f64> {
    let horizontal = |pose: &Isometry3<f64>| (pose.translation.vector - p.coords).xy().norm();
    database
        .truth
        .iter()
        .zip(&database.frames)
        .min_by(|a, b| horizontal(a.0).total_cmp(&horizontal(b.0)))
        .map_or(*p, |(truth, (_, odometry))| {
            odometry * (truth.inverse() * p)
        })
}

/// Runs trial `seed`: graphs built here (where the frames are), localized by `localizer`.
pub fn run_trial(
    m: &XviewMission,
    xv: &XView,
    localizer: &mut Localizer,
    seed: u64,
) -> Result<(TrialFigures, TrialTrace), MissionError> {
    let draw = TrialDraw::draw(m, seed);
    let Scenario {
        world,
        database,
        query,
    } = scenario(m, &draw);
    let graph_err = |e: xview::XViewError| MissionError::Runtime(format!("trial {seed}: {e}"));
    let db_graph = xv
        .build_graph(database.frames.iter().map(|(f, p)| (f, p)))
        .map_err(graph_err)?;
    let q_graph = xv
        .build_graph(query.frames.iter().map(|(f, p)| (f, p)))
        .map_err(graph_err)?;
    let truth_last = query
        .truth
        .last()
        .copied()
        .unwrap_or_else(Isometry3::identity);
    let true_place = Point3::from(truth_last.translation.vector);
    let map_place = in_database_map(&database, &true_place);
    let result = match localizer {
        Localizer::InProcess => {
            let db = xv.database(db_graph.clone());
            xv.localize(&q_graph, &db)
                .map(|l| Estimate::of(&l))
                .map_err(|e| e.to_string())
        }
        Localizer::Process(client) => client.localize(&db_graph, &q_graph)?,
    };
    let mut figures = TrialFigures {
        draw,
        database_vertices: db_graph.vertices.len(),
        database_edges: db_graph.edge_count(),
        query_vertices: q_graph.vertices.len(),
        query_edges: q_graph.edge_count(),
        localized: false,
        declined: None,
        error_m: None,
        world_error_m: None,
        map_drift_m: (map_place - true_place).norm(),
        consistency_m: None,
        inliers: 0,
        matches: 0,
        times_ms: None,
    };
    let mut database_from_query = None;
    match result {
        Ok(loc) => {
            figures.localized = true;
            let estimate = Point3::from(loc.pose.translation.vector);
            figures.error_m = Some((estimate - map_place).norm());
            figures.world_error_m = Some((estimate - true_place).norm());
            figures.consistency_m = Some(loc.consistency_m);
            figures.inliers = loc.inliers;
            figures.matches = loc.matches;
            figures.times_ms = Some(loc.times);
            database_from_query = Some(loc.database_from_query);
        }
        Err(e) => figures.declined = Some(e),
    }
    let (xs, ys) = (world.streets_x(), world.streets_y());
    let lo = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    // The outermost streets' centre lines plus a block's depth of margin. Our choice: 40 m.
    let extent = [
        [lo(xs) - 40.0, lo(ys) - 40.0],
        [hi(xs) + 40.0, hi(ys) + 40.0],
    ];
    Ok((
        figures,
        TrialTrace {
            database: db_graph,
            query: q_graph,
            database_from_query,
            query_truth: query.truth,
            database_truth: database.truth,
            extent,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;
    use xview::{Intrinsics, SemanticFrame};

    fn blank() -> SemanticFrame {
        SemanticFrame {
            width: 1,
            height: 1,
            class: vec![0],
            depth: vec![0.0],
            intrinsics: Intrinsics {
                fx: 1.0,
                fy: 1.0,
                cx: 0.5,
                cy: 0.5,
            },
            mount: Isometry3::identity(),
        }
    }

    #[test]
    fn a_world_point_lands_where_the_nearest_database_pose_has_drifted_it() {
        // Two database poses 100 m apart: the first exact, the second's odometry off by 5 m in
        // y and 0.1 rad of yaw.
        let truth = vec![
            Isometry3::translation(0.0, 0.0, 0.0),
            Isometry3::translation(100.0, 0.0, 0.0),
        ];
        let drift = Isometry3::new(Vector3::new(0.0, 5.0, 0.0), Vector3::z() * 0.1);
        let odometry = [truth[0], drift * truth[1]];
        let database = Sequence {
            frames: odometry.iter().map(|p| (blank(), *p)).collect(),
            truth,
        };
        let near_first = Point3::new(10.0, 3.0, 0.0);
        assert!((in_database_map(&database, &near_first) - near_first).norm() < 1e-12);
        let near_second = Point3::new(95.0, -2.0, 1.0);
        let expected = drift * near_second;
        assert!((in_database_map(&database, &near_second) - expected).norm() < 1e-9);
    }
}
