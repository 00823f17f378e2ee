//! Ground removal (annex F §IV-E, the "gr" realizations): the largest near-horizontal plane found
//! by RANSAC plane fitting, and the cloud without its points.

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::cloud::PointCloud;
use crate::normals::scatter;

/// Ground plane fitting parameters.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GroundOptions {
    /// A point within this distance of the plane is ground, m.
    pub distance_m: f32,
    /// Largest angle between the plane's normal and +z, degrees: both robots know gravity, so
    /// a wall is never taken for the ground.
    pub max_tilt_deg: f32,
    /// RANSAC samples.
    pub iterations: usize,
}

impl Default for GroundOptions {
    fn default() -> Self {
        Self {
            distance_m: 0.15,
            max_tilt_deg: 20.0,
            iterations: 500,
        }
    }
}

/// A plane n·p + d = 0 with unit n (n.z ≥ 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    /// Unit normal.
    pub normal: Vector3<f32>,
    /// Offset.
    pub d: f32,
}

impl Plane {
    /// Signed distance of `p` to the plane.
    pub fn distance(&self, p: &Vector3<f32>) -> f32 {
        self.normal.dot(p) + self.d
    }
}

/// The ground plane of `cloud` and the indices of its inlier points, or `None` if no
/// near-horizontal plane has at least 3 points.
pub fn fit_ground(
    cloud: &PointCloud,
    opt: &GroundOptions,
    seed: u64,
) -> Option<(Plane, Vec<usize>)> {
    let n = cloud.len();
    if n < 3 {
        return None;
    }
    let cos_tilt = opt.max_tilt_deg.to_radians().cos();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut best: Option<(Plane, usize)> = None;
    for _ in 0..opt.iterations {
        let [a, b, c] = [0; 3].map(|_| cloud.vector(rng.random_range(0..n)));
        let Some(mut normal) = (b - a).cross(&(c - a)).try_normalize(1e-9) else {
            continue;
        };
        if normal.z < 0.0 {
            normal = -normal;
        }
        if normal.z < cos_tilt {
            continue;
        }
        let plane = Plane {
            normal,
            d: -normal.dot(&a),
        };
        let count = (0..n)
            .filter(|&i| plane.distance(&cloud.vector(i)).abs() <= opt.distance_m)
            .count();
        if best.is_none_or(|(_, c)| count > c) {
            best = Some((plane, count));
        }
    }
    let (mut plane, _) = best?;
    let within = |plane: &Plane| -> Vec<usize> {
        (0..n)
            .filter(|&i| plane.distance(&cloud.vector(i)).abs() <= opt.distance_m)
            .collect()
    };
    let mut inliers = within(&plane);
    // The sample's plane through three noisy points, refitted to all its inliers (PCA): the
    // least-variance direction of the inliers is the normal.
    let centre = inliers
        .iter()
        .fold(Vector3::<f64>::zeros(), |a, &i| a + cloud.vector(i).cast())
        / inliers.len().max(1) as f64;
    if let Some((_, vectors)) = scatter(cloud, inliers.iter().map(|&i| (i, 1.0)), centre) {
        let mut normal: Vector3<f32> = vectors.column(2).into_owned().cast();
        if normal.z < 0.0 {
            normal = -normal;
        }
        if normal.z >= cos_tilt {
            plane = Plane {
                normal,
                d: -normal.dot(&centre.cast()),
            };
            inliers = within(&plane);
        }
    }
    (inliers.len() >= 3).then_some((plane, inliers))
}

/// `cloud` without its ground plane's points (unchanged if it has no ground plane), and the
/// number of points removed.
pub fn remove_ground(cloud: &PointCloud, opt: &GroundOptions, seed: u64) -> (PointCloud, usize) {
    let Some((_, ground)) = fit_ground(cloud, opt, seed) else {
        return (cloud.clone(), 0);
    };
    let mut is_ground = vec![false; cloud.len()];
    for &i in &ground {
        is_ground[i] = true;
    }
    let keep: Vec<usize> = (0..cloud.len()).filter(|&i| !is_ground[i]).collect();
    (cloud.select(&keep), ground.len())
}
