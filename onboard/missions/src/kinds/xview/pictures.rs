//! The pictures of an `xview` mission: the PR curve against the consistency threshold (annex G
//! Fig. 7a) and a top view of one trial's database graph with the query graph placed by the
//! estimate.

use std::path::Path;

use ::pictures::{Disc, MarkerKind, NamedPath, Series, SeriesPicture, WorldPicture, palette};
use settings::xview::CLASS_NAMES;

use super::report::PrPoint;
use super::run::TrialTrace;
use crate::error::MissionError;

fn write(path: &Path, picture: &impl ::pictures::Picture) -> Result<String, MissionError> {
    ::pictures::write(path, picture).map_err(|e| MissionError::Runtime(e.to_string()))?;
    Ok(path.display().to_string())
}

/// The PR curve (precision over recall, one point per threshold) as `out/pr_curve.png`.
pub fn pr_curve(name: &str, curve: &[PrPoint], out: &Path) -> Result<String, MissionError> {
    let points = curve
        .iter()
        .filter_map(|p| p.precision.map(|pr| (p.recall, pr)))
        .collect();
    let picture = SeriesPicture::curves(
        format!("{name}: precision and recall over the consistency threshold"),
        vec![Series {
            name: "X-View".into(),
            points,
        }],
        ("recall", "precision"),
        ((0.0, 1.0), (0.0, 1.05)),
    );
    write(&out.join("pr_curve.png"), &picture)
}

fn class_name(id: u8) -> &'static str {
    usize::from(id)
        .checked_sub(1)
        .and_then(|i| CLASS_NAMES.get(i))
        .copied()
        .unwrap_or("other")
}

/// The top view of trial `seed` as `out/top_view_seed<seed>.png`: database vertices by class
/// (filled) and edges (grey), the query vertices placed by the estimate (rings), the database
/// route, the query's true path and its path placed by the estimate.
pub fn top_view(
    name: &str,
    seed: u64,
    trace: &TrialTrace,
    out: &Path,
) -> Result<String, MissionError> {
    let placed = match trace.database_from_query {
        Some(_) => format!("query placed by the estimate (trial seed {seed})"),
        None => format!("X-View declined; query not placed (trial seed {seed})"),
    };
    let mut picture = WorldPicture::new(format!("{name}: database graph, {placed}"), trace.extent);
    let colour = |class: u8| palette(usize::from(class));
    for v in &trace.database.vertices {
        picture.discs.push(
            Disc::filled([v.position.x, v.position.y], 2.5, colour(v.class))
                .labelled(format!("database: {}", class_name(v.class))),
        );
    }
    for (a, nbrs) in trace.database.adjacency.iter().enumerate() {
        for &b in nbrs.iter().filter(|&&b| b > a) {
            let (pa, pb) = (
                trace.database.vertices[a].position,
                trace.database.vertices[b].position,
            );
            picture.segments.push([[pa.x, pa.y], [pb.x, pb.y]]);
        }
    }
    picture.segments_label = "database edges".into();
    picture.paths.push(NamedPath::dashed(
        "database route",
        trace
            .database_truth
            .iter()
            .map(|p| [p.translation.x, p.translation.y])
            .collect(),
        palette(0),
    ));
    picture.paths.push(NamedPath::solid(
        "query: true path",
        trace
            .query_truth
            .iter()
            .map(|p| [p.translation.x, p.translation.y])
            .collect(),
        palette(11),
    ));
    if let Some(t) = trace.database_from_query {
        for v in &trace.query.vertices {
            let p = t * v.position;
            picture.discs.push(
                Disc::ring([p.x, p.y], 4.0, colour(v.class)).labelled("query vertices (estimate)"),
            );
        }
        picture.paths.push(
            NamedPath::solid(
                "query: estimated path",
                trace
                    .query
                    .poses
                    .iter()
                    .map(|p| {
                        let q = t * p;
                        [q.translation.x, q.translation.y]
                    })
                    .collect(),
                palette(12),
            )
            .width(3),
        );
    }
    if let Some(p) = trace.query_truth.last() {
        picture.markers.push(::pictures::Marker::new(
            MarkerKind::Goal,
            [p.translation.x, p.translation.y],
            "query: true last pose",
        ));
    }
    write(&out.join(format!("top_view_seed{seed}.png")), &picture)
}
