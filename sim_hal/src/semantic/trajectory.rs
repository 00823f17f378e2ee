//! Trajectories along the district's streets (ground truth) and odometry with seeded drift (the
//! robot's own estimate of them).

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::world::SemanticWorld;
use crate::noise::Gaussian;

/// Body poses of a ground robot driving the street centre lines from a random intersection,
/// turning at random at intersections (never back unless at a dead end), one pose every `step_m`
/// for `length_m` metres. z = 0, x along the direction of travel.
pub fn ground_trajectory(
    world: &SemanticWorld,
    seed: u64,
    length_m: f64,
    step_m: f64,
) -> Vec<Isometry3<f64>> {
    let (xs, ys) = (world.streets_x(), world.streets_y());
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut node = (rng.random_range(0..xs.len()), rng.random_range(0..ys.len()));
    let mut heading: Option<(i64, i64)> = None;
    let mut poses = Vec::new();
    let mut segment_start = 0.0; // path distance at the current segment's start
    let mut next = 0.0; // path distance of the next pose
    while next < length_m && step_m > 0.0 {
        let options: Vec<(i64, i64)> = [(1, 0), (-1, 0), (0, 1), (0, -1)]
            .into_iter()
            .filter(|&(dx, dy)| {
                let (i, j) = (node.0 as i64 + dx, node.1 as i64 + dy);
                i >= 0 && j >= 0 && (i as usize) < xs.len() && (j as usize) < ys.len()
            })
            .collect();
        let forward: Vec<(i64, i64)> = options
            .iter()
            .copied()
            .filter(|&d| heading != Some((-d.0, -d.1)))
            .collect();
        let pick = if forward.is_empty() {
            &options
        } else {
            &forward
        };
        if pick.is_empty() {
            break;
        }
        let dir = pick[rng.random_range(0..pick.len())];
        let next_node = (
            (node.0 as i64 + dir.0) as usize,
            (node.1 as i64 + dir.1) as usize,
        );
        let (a, b) = ((xs[node.0], ys[node.1]), (xs[next_node.0], ys[next_node.1]));
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let yaw = (b.1 - a.1).atan2(b.0 - a.0);
        while next - segment_start < len && next < length_m {
            let f = (next - segment_start) / len;
            poses.push(Isometry3::from_parts(
                Vector3::new(a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1), 0.0).into(),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
            ));
            next += step_m;
        }
        segment_start += len;
        node = next_node;
        heading = Some(dir);
    }
    poses
}

/// The same path flown at `altitude_m` (annex G's Airsim data: overlapping trajectories with only
/// an offset in z).
pub fn aerial_over(ground: &[Isometry3<f64>], altitude_m: f64) -> Vec<Isometry3<f64>> {
    ground
        .iter()
        .map(|p| Isometry3::translation(0.0, 0.0, altitude_m) * p)
        .collect()
}

/// Body poses of a UAV surveying the whole district at `altitude_m`: back-and-forth lines along
/// x, `line_spacing_m` apart, one pose every `step_m`, heading along the line.
pub fn aerial_survey(
    world: &SemanticWorld,
    altitude_m: f64,
    line_spacing_m: f64,
    step_m: f64,
) -> Vec<Isometry3<f64>> {
    let (xs, ys) = (world.streets_x(), world.streets_y());
    let (Some(&x0), Some(&x1), Some(&y0), Some(&y1)) =
        (xs.first(), xs.last(), ys.first(), ys.last())
    else {
        return Vec::new();
    };
    let mut poses = Vec::new();
    if line_spacing_m <= 0.0 || step_m <= 0.0 {
        return poses;
    }
    let mut y = y0;
    let mut eastward = true;
    while y <= y1 + 1e-9 {
        let n = ((x1 - x0) / step_m).floor() as usize;
        let yaw = if eastward { 0.0 } else { std::f64::consts::PI };
        for k in 0..=n {
            let s = k as f64 * step_m;
            let x = if eastward { x0 + s } else { x1 - s };
            poses.push(Isometry3::from_parts(
                Vector3::new(x, y, altitude_m).into(),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
            ));
        }
        y += line_spacing_m;
        eastward = !eastward;
    }
    poses
}

/// Noise of the simulated odometry, per step between consecutive poses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdometryConfig {
    /// Standard deviation of the translation error, as a fraction of the step length.
    pub translation_sigma_frac: f64,
    /// Standard deviation of the yaw error per square-root metre, radians.
    pub yaw_sigma_rad_per_sqrt_m: f64,
    /// Magnitude of a constant yaw drift (its sign drawn from the seed), radians per metre.
    pub yaw_bias_rad_per_m: f64,
    /// Scale error of the translation (its sign drawn from the seed), fraction.
    pub scale_error: f64,
}

impl Default for OdometryConfig {
    /// Our choice: a good wheel-visual odometry, about 1 % of the distance.
    fn default() -> Self {
        Self {
            translation_sigma_frac: 0.01,
            yaw_sigma_rad_per_sqrt_m: 0.002,
            yaw_bias_rad_per_m: 0.0005,
            scale_error: 0.01,
        }
    }
}

/// The robot's odometry for a true trajectory: relative motions with seeded noise and drift
/// integrated from `start` (the origin of the robot's own frame; the first true pose for a map
/// built in the world frame).
pub fn odometry(
    truth: &[Isometry3<f64>],
    seed: u64,
    config: &OdometryConfig,
    start: Isometry3<f64>,
) -> Vec<Isometry3<f64>> {
    let mut g = Gaussian::new(seed);
    let mut signs = ChaCha8Rng::seed_from_u64(seed ^ 0x0d0_e7e7);
    let mut sign = || if signs.random::<bool>() { 1.0 } else { -1.0 };
    let bias = sign() * config.yaw_bias_rad_per_m;
    let scale = 1.0 + sign() * config.scale_error;
    let mut out = Vec::with_capacity(truth.len());
    let mut est = start;
    for (k, p) in truth.iter().enumerate() {
        if k > 0 {
            let delta = truth[k - 1].inverse() * p;
            let t = delta.translation.vector;
            let len = t.norm();
            let noise = Vector3::new(g.sample(), g.sample(), g.sample())
                * config.translation_sigma_frac
                * len;
            let yaw_err = bias * len + g.sample() * config.yaw_sigma_rad_per_sqrt_m * len.sqrt();
            let noisy = Isometry3::from_parts(
                (t * scale + noise).into(),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_err) * delta.rotation,
            );
            est *= noisy;
        }
        out.push(est);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::super::WorldConfig;
    use super::*;

    #[test]
    fn ground_poses_are_on_streets_and_evenly_spaced() {
        let w = SemanticWorld::generate(4, &WorldConfig::default());
        let t = ground_trajectory(&w, 9, 400.0, 1.0);
        assert_eq!(t.len(), 400);
        for p in &t {
            let v = p.translation.vector;
            assert_eq!(
                w.ground_class(v.x, v.y),
                super::super::SemanticClass::Street
            );
        }
        for pair in t.windows(2) {
            let d = (pair[1].translation.vector - pair[0].translation.vector).norm();
            assert!(d <= 1.0 + 1e-9 && d > 0.2, "step {d}");
        }
        let a = aerial_over(&t, 40.0);
        assert!((a[5].translation.vector.z - 40.0).abs() < 1e-12);
    }

    #[test]
    fn a_survey_covers_the_district_line_by_line() {
        let w = SemanticWorld::generate(4, &WorldConfig::default());
        let s = aerial_survey(&w, 50.0, 40.0, 10.0);
        let (xs, ys) = (w.streets_x(), w.streets_y());
        let lines = ((ys[ys.len() - 1] - ys[0]) / 40.0).floor() as usize + 1;
        let per_line = ((xs[xs.len() - 1] - xs[0]) / 10.0).floor() as usize + 1;
        assert_eq!(s.len(), lines * per_line);
        for p in &s {
            let v = p.translation.vector;
            assert!((v.z - 50.0).abs() < 1e-12);
            assert!(v.x >= xs[0] - 1e-9 && v.x <= xs[xs.len() - 1] + 1e-9);
        }
        // The second line flies back.
        let back = s[per_line].rotation * Vector3::x();
        assert!((back.x + 1.0).abs() < 1e-9);
    }

    #[test]
    fn odometry_drifts_but_stays_close() {
        let w = SemanticWorld::generate(4, &WorldConfig::default());
        let t = ground_trajectory(&w, 2, 200.0, 1.0);
        let start = t[0];
        let o = odometry(&t, 7, &OdometryConfig::default(), start);
        assert_eq!(o.len(), t.len());
        assert_eq!(o[0], t[0]);
        let last = o.len() - 1;
        let err = (o[last].translation.vector - t[last].translation.vector).norm();
        assert!(err > 0.05 && err < 20.0, "drift {err} m over 200 m");
        let exact = odometry(
            &t,
            7,
            &OdometryConfig {
                translation_sigma_frac: 0.0,
                yaw_sigma_rad_per_sqrt_m: 0.0,
                yaw_bias_rad_per_m: 0.0,
                scale_error: 0.0,
            },
            start,
        );
        let err = (exact[last].translation.vector - t[last].translation.vector).norm();
        assert!(err < 1e-6, "noise-free odometry is the truth, off by {err}");
    }
}
