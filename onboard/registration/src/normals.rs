//! Normal estimation: the least-variance direction of each point's neighbourhood (PCA), oriented
//! so that both clouds of a registration agree.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use rayon::prelude::*;

use crate::cloud::{Normals, PointCloud};
use crate::search::Tree3;

/// Covariance of the points `idx` of `cloud` about `centre`, and its eigen-decomposition with
/// eigenvalues in decreasing order (columns of the returned matrix are the eigenvectors).
pub fn scatter(
    cloud: &PointCloud,
    idx: impl Iterator<Item = (usize, f64)>,
    centre: Vector3<f64>,
) -> Option<([f64; 3], Matrix3<f64>)> {
    let mut m = Matrix3::<f64>::zeros();
    let mut w_sum = 0.0;
    for (j, w) in idx {
        let d = cloud.vector(j).cast::<f64>() - centre;
        m += w * d * d.transpose();
        w_sum += w;
    }
    if w_sum <= 0.0 {
        return None;
    }
    m /= w_sum;
    let eig = SymmetricEigen::new(m);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let values = order.map(|k| eig.eigenvalues[k]);
    let vectors = Matrix3::from_columns(&order.map(|k| eig.eigenvectors.column(k).into_owned()));
    Some((values, vectors))
}

/// Estimates the normal of every point from its neighbours within `radius_m` (at least 3 of
/// them; fewer give +z). The sign points away from the centroid of the neighbours within
/// `orient_radius_m`, outwards from the local mass of the scene: a function of the local
/// geometry only, so a rigid transform of the cloud carries the same normals, whatever either
/// robot's sensor position. Where that centroid lies in the tangent plane (a flat patch), the
/// normal points up (+z): both robots know gravity.
pub fn estimate(cloud: &PointCloud, tree: &Tree3, radius_m: f32, orient_radius_m: f32) -> Normals {
    let rows: Vec<[f32; 3]> = (0..cloud.len())
        .into_par_iter()
        .map(|i| {
            let p = cloud.point(i);
            // One query for both neighbourhoods: the PCA's is the inner part of the wider one.
            let wide = tree.within(&p, radius_m.max(orient_radius_m));
            let r2 = radius_m * radius_m;
            let near: Vec<(usize, f32)> =
                wide.iter().copied().filter(|&(_, d2)| d2 <= r2).collect();
            if near.len() < 3 {
                return [0.0, 0.0, 1.0];
            }
            let centroid = near.iter().fold(Vector3::<f64>::zeros(), |a, &(j, _)| {
                a + cloud.vector(j).cast()
            }) / near.len() as f64;
            let Some((_, vectors)) = scatter(cloud, near.iter().map(|&(j, _)| (j, 1.0)), centroid)
            else {
                return [0.0, 0.0, 1.0];
            };
            let mut n: Vector3<f64> = vectors.column(2).into_owned();
            let o2 = orient_radius_m * orient_radius_m;
            let (sum, count) = wide
                .iter()
                .filter(|&&(_, d2)| d2 <= o2)
                .fold((Vector3::<f64>::zeros(), 0usize), |(a, c), &(j, _)| {
                    (a + cloud.vector(j).cast(), c + 1)
                });
            let mass = sum / count.max(1) as f64;
            let towards = mass - cloud.vector(i).cast::<f64>();
            // 5 % of the orientation radius: below it the patch is flat at that scale.
            let along = n.dot(&towards);
            let flip = if along.abs() > 0.05 * f64::from(orient_radius_m) {
                along > 0.0
            } else {
                n.z < 0.0
            };
            if flip {
                n = -n;
            }
            [n.x as f32, n.y as f32, n.z as f32]
        })
        .collect();
    Normals {
        x: rows.iter().map(|n| n[0]).collect(),
        y: rows.iter().map(|n| n[1]).collect(),
        z: rows.iter().map(|n| n[2]).collect(),
    }
}
