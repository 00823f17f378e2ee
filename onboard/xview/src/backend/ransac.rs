//! RANSAC rejection of matches (annex G §III-E): 4-DoF transformations from pairs of matches,
//! the one most matches agree with, refitted on them.

use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::pose::{Pose4, wrap};
use crate::XViewError;
use crate::config::BackEndConfig;
use crate::matching::Match;

/// The consensus transformation and the matches that agree with it.
#[derive(Debug, Clone, PartialEq)]
pub struct Consensus {
    /// Maps query-graph positions into the database graph.
    pub database_from_query: Pose4,
    /// One match per agreeing query vertex (its closest), query order.
    pub inliers: Vec<Match>,
}

/// Least-squares 4-DoF alignment of pairs (query, database): yaw from the horizontal
/// cross-covariance, then the centroids.
pub fn align(pairs: &[(Point3<f64>, Point3<f64>)]) -> Pose4 {
    let n = pairs.len().max(1) as f64;
    let cq = pairs.iter().map(|p| p.0.coords).sum::<Vector3<f64>>() / n;
    let cd = pairs.iter().map(|p| p.1.coords).sum::<Vector3<f64>>() / n;
    let (mut sin, mut cos) = (0.0, 0.0);
    for (q, d) in pairs {
        let (a, b) = (q.coords - cq, d.coords - cd);
        sin += a.x * b.y - a.y * b.x;
        cos += a.x * b.x + a.y * b.y;
    }
    let yaw = wrap(sin.atan2(cos));
    let mut pose = Pose4 {
        t: Vector3::zeros(),
        yaw,
    };
    pose.t = cd - pose.rotation() * cq;
    pose
}

/// Per query vertex, the match closest to its database vertex under `pose`, if within `tol`.
fn agreeing(
    pose: &Pose4,
    q: &[Point3<f64>],
    d: &[Point3<f64>],
    matches: &[Match],
    tol: f64,
) -> (Vec<Match>, f64) {
    let mut best: Vec<Option<(f64, Match)>> = vec![None; q.len()];
    for m in matches {
        let r = (pose.apply(&q[m.query]) - d[m.database]).norm();
        if r <= tol && best[m.query].is_none_or(|(b, _)| r < b) {
            best[m.query] = Some((r, *m));
        }
    }
    let sum = best.iter().flatten().map(|(r, _)| r).sum();
    (best.into_iter().flatten().map(|(_, m)| m).collect(), sum)
}

/// The transformation most matches agree with (query positions `q`, database positions `d`).
pub fn ransac(
    q: &[Point3<f64>],
    d: &[Point3<f64>],
    matches: &[Match],
    config: &BackEndConfig,
) -> Result<Consensus, XViewError> {
    let tol = config.inlier_distance_m;
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut best: Option<(usize, f64, Pose4)> = None;
    if matches.len() >= 2 {
        for _ in 0..config.ransac_iterations {
            let a = matches[rng.random_range(0..matches.len())];
            let b = matches[rng.random_range(0..matches.len())];
            if a.query == b.query || a.database == b.database {
                continue;
            }
            let (vq, vd) = (q[b.query] - q[a.query], d[b.database] - d[a.database]);
            // A rigid motion keeps distances: pairs whose spans differ by more than the
            // tolerance of both ends cannot both agree.
            if (vq.norm() - vd.norm()).abs() > 2.0 * tol || vq.xy().norm() < 1.0 {
                continue;
            }
            let pose = align(&[(q[a.query], d[a.database]), (q[b.query], d[b.database])]);
            let (inl, sum) = agreeing(&pose, q, d, matches, tol);
            let better = best.is_none_or(|(n, s, _)| inl.len() > n || (inl.len() == n && sum < s));
            if better {
                best = Some((inl.len(), sum, pose));
            }
        }
    }
    let Some((n, _, pose)) = best else {
        return Err(XViewError::NoConsensus {
            inliers: 0,
            needed: config.min_inliers,
        });
    };
    // Refit on the agreeing matches and take those that agree with the refit.
    let (inl, _) = agreeing(&pose, q, d, matches, tol);
    let pairs: Vec<_> = inl.iter().map(|m| (q[m.query], d[m.database])).collect();
    let refit = align(&pairs);
    let (refit_inl, _) = agreeing(&refit, q, d, matches, tol);
    let (pose, inliers) = if refit_inl.len() >= inl.len() {
        (refit, refit_inl)
    } else {
        (pose, inl)
    };
    if inliers.len() < config.min_inliers {
        return Err(XViewError::NoConsensus {
            inliers: n.max(inliers.len()),
            needed: config.min_inliers,
        });
    }
    Ok(Consensus {
        database_from_query: pose,
        inliers,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::XViewConfig;

    #[test]
    fn rejects_injected_outliers_and_recovers_the_transform() {
        let truth = Pose4 {
            t: Vector3::new(120.0, -40.0, 2.0),
            yaw: 1.1,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let q: Vec<Point3<f64>> = (0..30)
            .map(|_| {
                Point3::new(
                    rng.random_range(-60.0..60.0),
                    rng.random_range(-60.0..60.0),
                    rng.random_range(0.0..10.0),
                )
            })
            .collect();
        // Database: the 30 true images, then 60 decoys.
        let mut d: Vec<Point3<f64>> = q.iter().map(|p| truth.apply(p)).collect();
        d.extend((0..60).map(|_| {
            Point3::new(
                rng.random_range(0.0..300.0),
                rng.random_range(-150.0..150.0),
                rng.random_range(0.0..10.0),
            )
        }));
        // Each query vertex: its true match and two wrong ones; 10 query vertices have only
        // wrong matches (40 % of the vertices and 78 % of the matches are outliers).
        let mut matches = Vec::new();
        for i in 0..30 {
            if i >= 10 {
                matches.push(Match {
                    query: i,
                    database: i,
                    similarity: 0.5,
                });
            }
            for _ in 0..2 {
                matches.push(Match {
                    query: i,
                    database: rng.random_range(30..90),
                    similarity: 0.5,
                });
            }
        }
        let mut cfg = XViewConfig::airsim(vec![1]).back_end;
        cfg.inlier_distance_m = 3.0;
        let c = ransac(&q, &d, &matches, &cfg).expect("a consensus");
        assert!((c.database_from_query.t - truth.t).norm() < 1e-6);
        assert!(wrap(c.database_from_query.yaw - truth.yaw).abs() < 1e-9);
        let wrong = c.inliers.iter().filter(|m| m.database != m.query).count();
        assert!(
            c.inliers.len() >= 20 && wrong <= 1,
            "{} inliers, {wrong} wrong",
            c.inliers.len()
        );
    }

    #[test]
    fn too_few_consistent_matches_is_no_consensus() {
        let q = vec![Point3::new(0.0, 0.0, 0.0), Point3::new(10.0, 0.0, 0.0)];
        let d = q.clone();
        let m = vec![
            Match {
                query: 0,
                database: 0,
                similarity: 1.0,
            },
            Match {
                query: 1,
                database: 1,
                similarity: 1.0,
            },
        ];
        let cfg = XViewConfig::airsim(vec![1]).back_end;
        assert_eq!(
            ransac(&q, &d, &m, &cfg),
            Err(XViewError::NoConsensus {
                inliers: 2,
                needed: 4
            })
        );
    }
}
