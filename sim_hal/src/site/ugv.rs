//! The UGV's map of a site: LiDAR scans every 0.8 m along its path (annex F: "the UGV travels
//! on average 0.8 m between two scans"), taken by a 16-beam scanner 0.6 m above the ground,
//! placed by the UGV's odometry (which drifts), accumulated into the growing sub-map; and the
//! three set-ups of annex F §V-B that say which part of the UAV map it is registered against.

use std::collections::HashMap;

use super::uav::{UavFrame, UavMap};
use super::{RayScratch, Site};
use crate::noise::Gaussian;

/// The scanner and the odometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UgvConfig {
    /// Distance between scans, m.
    pub scan_spacing_m: f64,
    /// Beams (rings), evenly from `-fov/2` to `+fov/2` in elevation.
    pub beams: usize,
    /// Vertical field of view, rad.
    pub vertical_fov_rad: f64,
    /// Azimuth step, rad.
    pub azimuth_step_rad: f64,
    /// Range, m.
    pub max_range_m: f64,
    /// Range noise, m (1 σ).
    pub range_noise_m: f64,
    /// The sensor's height above the ground, m.
    pub sensor_height_m: f64,
    /// Odometry drift: heading noise per metre, rad (1 σ).
    pub yaw_drift_per_m: f64,
    /// Odometry drift: distance noise as a fraction of each step (1 σ).
    pub distance_drift: f64,
    /// The sub-map's voxel, m.
    pub voxel_m: f64,
}

impl Default for UgvConfig {
    fn default() -> Self {
        Self {
            scan_spacing_m: 0.8,
            beams: 16,
            vertical_fov_rad: 30f64.to_radians(),
            azimuth_step_rad: 0.5f64.to_radians(),
            max_range_m: 40.0,
            range_noise_m: 0.02,
            sensor_height_m: 0.6,
            yaw_drift_per_m: 0.0005,
            distance_drift: 0.005,
            voxel_m: 0.2,
        }
    }
}

impl UgvConfig {
    /// The reference's UGV scanner instead of the default 16-beam one: TRADR's rotating SICK
    /// LMS-151 (annex F: "a UGV LiDAR scan has an acquisition time of 3 s"), a 2-D scanner
    /// turned about the vertical axis, giving a dense cloud per scan. Modelled as 101 elevation
    /// lines 1° apart (±50°) at 1° of azimuth, 50 m range (the LMS-151's); the odometry and the
    /// sub-map's voxel as the default.
    pub fn rotating_2d() -> Self {
        Self {
            beams: 101,
            vertical_fov_rad: 100f64.to_radians(),
            azimuth_step_rad: 1f64.to_radians(),
            max_range_m: 50.0,
            ..Self::default()
        }
    }
}

/// A pose in the plane with its height: x, y, z, yaw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Position, m.
    pub p: [f64; 3],
    /// Yaw, rad.
    pub yaw: f64,
}

impl Pose {
    fn apply(&self, q: [f64; 3]) -> [f64; 3] {
        let (s, c) = self.yaw.sin_cos();
        [
            self.p[0] + c * q[0] - s * q[1],
            self.p[1] + s * q[0] + c * q[1],
            self.p[2] + q[2],
        ]
    }

    fn inverse_apply(&self, q: [f64; 3]) -> [f64; 3] {
        let (s, c) = self.yaw.sin_cos();
        let d = [q[0] - self.p[0], q[1] - self.p[1], q[2] - self.p[2]];
        [c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]]
    }
}

/// One scan.
#[derive(Debug, Clone)]
pub struct Scan {
    /// Where the sensor truly was (world).
    pub truth: Pose,
    /// Where the odometry put it (the UGV's map frame: the first scan's pose is its origin).
    pub odometry: Pose,
    /// The points in the UGV's map frame, m.
    pub points: Vec<[f32; 3]>,
}

/// A UGV run.
#[derive(Debug, Clone)]
pub struct UgvRun {
    /// The scans in order.
    pub scans: Vec<Scan>,
    /// The voxel of the sub-maps, m.
    pub voxel_m: f64,
}

/// Annex F §V-B's set-ups: which part of the UAV map the growing sub-map is registered against.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Setup {
    /// The UAV map cropped to the sub-map's own extent at each iteration.
    Basic,
    /// The UAV map cropped to the final sub-map's extent.
    Intermediate,
    /// The whole UAV map.
    Complex,
}

impl Setup {
    /// All three, in the reference's order.
    pub const ALL: [Setup; 3] = [Setup::Basic, Setup::Intermediate, Setup::Complex];

    /// Its name in files and reports.
    pub fn name(self) -> &'static str {
        match self {
            Setup::Basic => "basic",
            Setup::Intermediate => "intermediate",
            Setup::Complex => "complex",
        }
    }
}

/// Walks `path` and returns poses every `spacing` metres, heading along the path.
fn poses_along(site: &Site, spacing: f64, height: f64) -> Vec<Pose> {
    let mut out = Vec::new();
    let mut carry = 0.0;
    for w in site.path.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        let yaw = (b[1] - a[1]).atan2(b[0] - a[0]);
        let mut s = carry;
        while s < len {
            let f = s / len;
            let xy = [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])];
            out.push(Pose {
                p: [xy[0], xy[1], site.ground_at(xy) + height],
                yaw,
            });
            s += spacing;
        }
        carry = s - len;
    }
    out
}

/// The run along `site`'s path drawn from `seed`.
pub fn drive(site: &Site, c: &UgvConfig, seed: u64) -> UgvRun {
    let mut noise = Gaussian::new(seed ^ 0x5547_5600);
    let truths = poses_along(site, c.scan_spacing_m, c.sensor_height_m);
    let mut scratch = RayScratch::default();
    let mut scans = Vec::with_capacity(truths.len());
    let origin = truths.first().copied().unwrap_or(Pose {
        p: [0.0; 3],
        yaw: 0.0,
    });
    // The odometry integrates the true steps with noise, from the first pose as its origin.
    let mut odo = Pose {
        p: [0.0; 3],
        yaw: 0.0,
    };
    let mut prev = origin;
    let azimuths = (std::f64::consts::TAU / c.azimuth_step_rad).round() as usize;
    for (k, t) in truths.iter().enumerate() {
        if k > 0 {
            // The true step in the previous pose's frame, then noised.
            let d = prev.inverse_apply(t.p);
            let dist = d[0].hypot(d[1]);
            let dyaw = t.yaw - prev.yaw;
            let dist_n = dist * (1.0 + c.distance_drift * noise.sample());
            let yaw_n = dyaw + c.yaw_drift_per_m * dist * noise.sample();
            let heading = d[1].atan2(d[0]);
            let (s, co) = (odo.yaw + heading).sin_cos();
            odo = Pose {
                p: [
                    odo.p[0] + co * dist_n,
                    odo.p[1] + s * dist_n,
                    odo.p[2] + d[2],
                ],
                yaw: odo.yaw + yaw_n,
            };
        }
        prev = *t;
        let mut points = Vec::with_capacity(c.beams * azimuths / 2);
        for b in 0..c.beams {
            let el = -c.vertical_fov_rad / 2.0
                + c.vertical_fov_rad * b as f64 / (c.beams.max(2) - 1) as f64;
            for a in 0..azimuths {
                let az = a as f64 * c.azimuth_step_rad;
                let local = [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()];
                let (s, co) = t.yaw.sin_cos();
                let d = [
                    co * local[0] - s * local[1],
                    s * local[0] + co * local[1],
                    local[2],
                ];
                let Some(h) = site.raycast(t.p, d, c.max_range_m, &mut scratch) else {
                    continue;
                };
                if h.t < 0.5 {
                    continue;
                }
                let r = h.t + c.range_noise_m * noise.sample();
                // In the sensor's frame, then placed by the odometry.
                let q = [r * local[0], r * local[1], r * local[2]];
                let m = odo.apply(q);
                points.push([m[0] as f32, m[1] as f32, m[2] as f32]);
            }
        }
        scans.push(Scan {
            truth: *t,
            odometry: odo,
            points,
        });
    }
    UgvRun {
        scans,
        voxel_m: c.voxel_m,
    }
}

/// Keeps one point (the centroid) per voxel.
pub fn voxel_downsample(points: &[[f32; 3]], voxel: f64) -> Vec<[f32; 3]> {
    let mut cells: HashMap<[i32; 3], ([f64; 3], u32)> = HashMap::new();
    for p in points {
        let key = core::array::from_fn(|i| (f64::from(p[i]) / voxel).floor() as i32);
        let e = cells.entry(key).or_insert(([0.0; 3], 0));
        for (sum, v) in e.0.iter_mut().zip(p) {
            *sum += f64::from(*v);
        }
        e.1 += 1;
    }
    let mut out: Vec<([i32; 3], [f32; 3])> = cells
        .into_iter()
        .map(|(k, (s, n))| (k, core::array::from_fn(|i| (s[i] / f64::from(n)) as f32)))
        .collect();
    // A fixed order: the map's iteration order is not.
    out.sort_unstable_by_key(|(k, _)| *k);
    out.into_iter().map(|(_, p)| p).collect()
}

impl UgvRun {
    /// The sub-map of the first `n` scans, voxel-downsampled, in the UGV's map frame.
    pub fn submap(&self, n: usize) -> Vec<[f32; 3]> {
        let all: Vec<[f32; 3]> = self
            .scans
            .iter()
            .take(n)
            .flat_map(|s| s.points.iter().copied())
            .collect();
        voxel_downsample(&all, self.voxel_m)
    }

    /// The truth: a point of the UGV's map frame in the UAV's map. The map frame is the first
    /// scan's true pose; odometry drift makes later scans' points slightly off it.
    pub fn to_uav(&self, frame: &UavFrame, p: [f64; 3]) -> [f64; 3] {
        let origin = self.scans.first().map_or(
            Pose {
                p: [0.0; 3],
                yaw: 0.0,
            },
            |s| s.truth,
        );
        frame.from_world(origin.apply(p))
    }
}

/// The part of `uav` inside the box `lo`..`hi` (UAV frame, x and y only).
pub fn crop(uav: &UavMap, lo: [f64; 2], hi: [f64; 2]) -> Vec<[f32; 3]> {
    uav.points
        .iter()
        .filter(|p| {
            let (x, y) = (f64::from(p[0]), f64::from(p[1]));
            x >= lo[0] && x <= hi[0] && y >= lo[1] && y <= hi[1]
        })
        .copied()
        .collect()
}

/// The UAV map a sub-map of `n` scans is registered against in `setup`: cropped by the truth to
/// the (current or final) sub-map's extent plus `margin_m`, or all of it. The crop uses the
/// truth, as the reference's did (it is the set-up, not something the registration knows).
pub fn target_for(
    run: &UgvRun,
    uav: &UavMap,
    setup: Setup,
    n: usize,
    margin_m: f64,
) -> Vec<[f32; 3]> {
    let scans = match setup {
        Setup::Basic => n,
        Setup::Intermediate => run.scans.len(),
        Setup::Complex => return uav.points.clone(),
    };
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for s in run.scans.iter().take(scans) {
        for p in s.points.iter().step_by(7) {
            let q = run.to_uav(
                &uav.frame,
                [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])],
            );
            for i in 0..2 {
                lo[i] = lo[i].min(q[i]);
                hi[i] = hi[i].max(q[i]);
            }
        }
    }
    crop(
        uav,
        [lo[0] - margin_m, lo[1] - margin_m],
        [hi[0] + margin_m, hi[1] + margin_m],
    )
}

/// The errors of an estimated transform against the truth at the sub-map's centroid: e_t (m)
/// and e_r (rad), as annex F eqs. 2-3. `estimate` maps the UGV's map into the UAV's (4 × 4,
/// row-major).
pub fn errors(
    run: &UgvRun,
    uav: &UavFrame,
    submap: &[[f32; 3]],
    estimate: &[[f64; 4]; 4],
) -> (f64, f64) {
    let n = submap.len().max(1) as f64;
    let c: [f64; 3] =
        core::array::from_fn(|i| submap.iter().map(|p| f64::from(p[i])).sum::<f64>() / n);
    let apply = |p: [f64; 3]| -> [f64; 3] {
        core::array::from_fn(|i| {
            estimate[i][0] * p[0] + estimate[i][1] * p[1] + estimate[i][2] * p[2] + estimate[i][3]
        })
    };
    let truth = |p: [f64; 3]| run.to_uav(uav, p);
    let e_t = {
        let (a, b) = (apply(c), truth(c));
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    };
    // Rotations from the images of the three unit axes about the centroid (the truth's scale
    // divided out).
    let axes = |f: &dyn Fn([f64; 3]) -> [f64; 3]| -> [[f64; 3]; 3] {
        let o = f(c);
        let mut m = [[0.0; 3]; 3];
        for (j, col) in [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
            .iter()
            .enumerate()
        {
            let q = f([c[0] + col[0], c[1] + col[1], c[2] + col[2]]);
            let v = [q[0] - o[0], q[1] - o[1], q[2] - o[2]];
            let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt().max(1e-12);
            for i in 0..3 {
                m[i][j] = v[i] / l;
            }
        }
        m
    };
    let ra = axes(&apply);
    let rb = axes(&truth);
    // trace(Raᵀ Rb)
    let tr: f64 = (0..3)
        .map(|i| (0..3).map(|k| ra[k][i] * rb[k][i]).sum::<f64>())
        .sum();
    let e_r = ((tr - 1.0) / 2.0).clamp(-1.0, 1.0).acos();
    (e_t, e_r)
}

#[cfg(test)]
mod tests {
    use super::super::SiteKind;
    use super::super::uav::{UavConfig, reconstruct};
    use super::*;

    fn light() -> UgvConfig {
        UgvConfig {
            azimuth_step_rad: 2f64.to_radians(),
            ..UgvConfig::default()
        }
    }

    #[test]
    fn scans_come_every_0_8_m_and_the_submap_grows() {
        let site = Site::generate(SiteKind::Outdoor, 2);
        let run = drive(&site, &light(), 2);
        let n = run.scans.len();
        // About 110 m of path.
        assert!((120..150).contains(&n), "{n} scans");
        let d = run.scans[1].truth.p[0] - run.scans[0].truth.p[0];
        let e = run.scans[1].truth.p[1] - run.scans[0].truth.p[1];
        assert!((d.hypot(e) - 0.8).abs() < 0.05);
        let (a, b) = (run.submap(5).len(), run.submap(40).len());
        assert!(a > 500 && b > 2 * a, "{a} then {b}");
    }

    #[test]
    fn the_truth_maps_scan_points_onto_the_uav_map() {
        // Without noise or drift, a UGV point lands within a voxel of a UAV point, wherever the
        // UAV also sees (the ground, roofs).
        let site = Site::generate(SiteKind::Outdoor, 5);
        let cfg = UgvConfig {
            range_noise_m: 0.0,
            yaw_drift_per_m: 0.0,
            distance_drift: 0.0,
            ..light()
        };
        let run = drive(&site, &cfg, 5);
        let uav = reconstruct(
            &site,
            &UavConfig {
                spacing_m: 0.25,
                noise_m: 0.0,
                outlier_fraction: 0.0,
                holes_per_100m2: 0.0,
                ..UavConfig::default()
            },
            5,
        );
        let target = target_for(&run, &uav, Setup::Basic, 3, 2.0);
        assert!(target.len() > 1000);
        let sub = run.submap(3);
        // The nearest UAV point of ground points within 1 m of the first pose.
        let near: Vec<_> = sub
            .iter()
            .filter(|p| f64::from(p[0]).hypot(f64::from(p[1])) < 4.0 && p[2] < -0.3)
            .take(50)
            .collect();
        assert!(near.len() > 10, "{}", near.len());
        let mut worst = 0.0f64;
        for p in near {
            let q = run.to_uav(
                &uav.frame,
                [f64::from(p[0]), f64::from(p[1]), f64::from(p[2])],
            );
            let d = target
                .iter()
                .map(|t| {
                    ((f64::from(t[0]) - q[0]).powi(2)
                        + (f64::from(t[1]) - q[1]).powi(2)
                        + (f64::from(t[2]) - q[2]).powi(2))
                    .sqrt()
                })
                .fold(f64::INFINITY, f64::min);
            worst = worst.max(d);
        }
        // The UAV grid spacing (0.25 m) and the voxel (0.2 m), scaled by up to 2 %.
        assert!(worst < 0.4, "{worst} m");
    }

    #[test]
    fn errors_are_zero_for_the_truth_and_grow_with_an_offset() {
        let site = Site::generate(SiteKind::Indoor, 3);
        let run = drive(&site, &light(), 3);
        let uav = reconstruct(
            &site,
            &UavConfig {
                spacing_m: 1.0,
                ..UavConfig::default()
            },
            3,
        );
        let sub = run.submap(10);
        // The truth as a matrix (with the UAV's scale in it).
        let f = uav.frame;
        let o = run.to_uav(&f, [0.0; 3]);
        let mut t = [[0.0; 4]; 4];
        for j in 0..3 {
            let mut e = [0.0; 3];
            e[j] = 1.0;
            let q = run.to_uav(&f, e);
            for i in 0..3 {
                t[i][j] = q[i] - o[i];
            }
        }
        for i in 0..3 {
            t[i][3] = o[i];
        }
        t[3][3] = 1.0;
        let (et, er) = errors(&run, &f, &sub, &t);
        assert!(et < 1e-6 && er < 1e-6, "{et} {er}");
        t[0][3] += 2.0;
        let (et, _) = errors(&run, &f, &sub, &t);
        assert!((et - 2.0).abs() < 1e-6);
    }
}
