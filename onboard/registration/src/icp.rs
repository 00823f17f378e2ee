//! ICP refinement (annex F fig. 2: the global estimate is refined by ICP between the clouds):
//! point-to-point (Besl–McKay, Kabsch per iteration) or point-to-plane (Chen–Medioni,
//! linearised), nearest neighbours within a correspondence distance.

use nalgebra::{Isometry3, Matrix6, Point3, Translation3, UnitQuaternion, Vector3, Vector6};
use rayon::prelude::*;

use crate::cloud::PointCloud;
use crate::estimation::kabsch;
use crate::search::Tree3;

/// The ICP error metric.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum IcpKind {
    /// Point-to-point distances.
    PointToPoint,
    /// Distances to the target's tangent planes (needs target normals; without them,
    /// point-to-point).
    PointToPlane,
}

/// ICP parameters.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct IcpOptions {
    /// Error metric.
    pub kind: IcpKind,
    /// Most iterations.
    pub max_iterations: usize,
    /// Pairs farther apart than this are not correspondences, m.
    pub max_correspondence_m: f32,
    /// Stop when an iteration moves the source less than this, m (ours: 10 µm).
    pub tolerance_m: f64,
}

impl Default for IcpOptions {
    fn default() -> Self {
        Self {
            kind: IcpKind::PointToPlane,
            max_iterations: 30,
            max_correspondence_m: 1.0,
            tolerance_m: 1e-5,
        }
    }
}

/// How well a transform lays the source on the target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    /// Fraction of source points with a target point within the correspondence distance.
    pub fitness: f64,
    /// RMS distance of those points to their nearest target point, m.
    pub rmse_m: f64,
}

/// Source index → (target index, squared distance) of the nearest target point within `max`.
fn pairs(
    source: &PointCloud,
    tree: &Tree3,
    t: &Isometry3<f64>,
    max: f32,
) -> Vec<(usize, usize, f32)> {
    let max2 = max * max;
    (0..source.len())
        .into_par_iter()
        .filter_map(|i| {
            let p = t * Point3::from(source.vector(i).cast::<f64>());
            let q = [p.x as f32, p.y as f32, p.z as f32];
            let (j, d2) = tree.nearest(&q)?;
            (d2 <= max2).then_some((i, j, d2))
        })
        .collect()
}

/// Fitness and RMSE of `t` over the source's points.
pub fn evaluate(source: &PointCloud, tree: &Tree3, t: &Isometry3<f64>, max_m: f32) -> Fit {
    let found = pairs(source, tree, t, max_m);
    let fitness = if source.is_empty() {
        0.0
    } else {
        found.len() as f64 / source.len() as f64
    };
    let rmse_m = if found.is_empty() {
        0.0
    } else {
        (found.iter().map(|p| f64::from(p.2)).sum::<f64>() / found.len() as f64).sqrt()
    };
    Fit { fitness, rmse_m }
}

/// Refines `init` (source into target); `tree` is over the target's points.
pub fn icp(
    source: &PointCloud,
    target: &PointCloud,
    tree: &Tree3,
    init: Isometry3<f64>,
    opt: &IcpOptions,
) -> Isometry3<f64> {
    let mut t = init;
    for _ in 0..opt.max_iterations {
        let found = pairs(source, tree, &t, opt.max_correspondence_m);
        if found.len() < 6 {
            break;
        }
        let step = match (opt.kind, target.normals()) {
            (IcpKind::PointToPlane, Some(normals)) => {
                let mut a = Matrix6::<f64>::zeros();
                let mut b = Vector6::<f64>::zeros();
                for &(i, j, _) in &found {
                    let p = (t * Point3::from(source.vector(i).cast::<f64>())).coords;
                    let q = target.vector(j).cast::<f64>();
                    let n = Vector3::from(normals.get(j)).cast::<f64>();
                    let c = p.cross(&n);
                    let row = Vector6::new(c.x, c.y, c.z, n.x, n.y, n.z);
                    a += row * row.transpose();
                    b += row * (q - p).dot(&n);
                }
                let Some(x) = a.cholesky().map(|c| c.solve(&b)) else {
                    break;
                };
                Isometry3::from_parts(
                    Translation3::new(x[3], x[4], x[5]),
                    UnitQuaternion::from_scaled_axis(Vector3::new(x[0], x[1], x[2])),
                )
            }
            _ => {
                let s: Vec<Vector3<f64>> = found
                    .iter()
                    .map(|&(i, _, _)| (t * Point3::from(source.vector(i).cast::<f64>())).coords)
                    .collect();
                let d: Vec<Vector3<f64>> = found
                    .iter()
                    .map(|&(_, j, _)| target.vector(j).cast())
                    .collect();
                let Some(step) = kabsch(&s, &d, None) else {
                    break;
                };
                step
            }
        };
        t = step * t;
        // The step's largest displacement over a 10 m lever arm bounds how far any point moved.
        let moved = step.translation.vector.norm() + 10.0 * step.rotation.angle();
        if moved < opt.tolerance_m {
            break;
        }
    }
    t
}
