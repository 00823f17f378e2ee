//! SHOT, signatures of histograms of orientations (Tombari 2010; annex F ref. [22]): a repeatable
//! local reference frame, the support sphere cut into 32 volumes (8 azimuth × 2 elevation × 2
//! radial), in each an 11-bin histogram of the cosine between the neighbours' normals and the
//! frame's z axis, filled with quadrilinear interpolation. 32 × 11 = 352, unit length.

use nalgebra::{Matrix2, Matrix3, SymmetricEigen, Vector2, Vector3};
use rayon::prelude::*;

use super::Descriptors;
use crate::cloud::PointCloud;
use crate::search::Tree3;

/// Cosine bins per volume (Tombari 2010).
pub const COS_BINS: usize = 11;
/// Azimuth divisions.
const AZIMUTH: usize = 8;
/// Elevation divisions.
const ELEVATION: usize = 2;
/// Radial divisions.
const RADIAL: usize = 2;
/// Descriptor width.
pub const DIM: usize = AZIMUTH * ELEVATION * RADIAL * COS_BINS;
/// Fewest neighbours for a frame (PCL's SHOT asks for 5).
const MIN_NEIGHBOURS: usize = 5;

/// Tombari's local reference frame at `p`: rows x, y, z of the eigenvectors of the
/// distance-weighted scatter (weight R - d), x and z signed towards the majority of the
/// neighbours.
pub fn local_frame(
    cloud: &PointCloud,
    p: Vector3<f32>,
    near: &[(usize, f32)],
    radius: f32,
) -> Option<Matrix3<f32>> {
    let p64 = p.cast::<f64>();
    let mut m = Matrix3::<f64>::zeros();
    let mut w_sum = 0.0;
    for &(j, d2) in near {
        let w = f64::from(radius - d2.sqrt());
        if w <= 0.0 {
            continue;
        }
        let d = cloud.vector(j).cast::<f64>() - p64;
        m += w * d * d.transpose();
        w_sum += w;
    }
    if w_sum <= 0.0 {
        return None;
    }
    let eig = SymmetricEigen::new(m / w_sum);
    let (mut hi, mut lo) = (0, 0);
    for k in 1..3 {
        if eig.eigenvalues[k] > eig.eigenvalues[hi] {
            hi = k;
        }
        if eig.eigenvalues[k] < eig.eigenvalues[lo] {
            lo = k;
        }
    }
    if hi == lo {
        return None;
    }
    let mut x: Vector3<f64> = eig.eigenvectors.column(hi).into_owned();
    let mut z: Vector3<f64> = eig.eigenvectors.column(lo).into_owned();
    let sign = |axis: &Vector3<f64>| -> f64 {
        let pos = near
            .iter()
            .filter(|&&(j, _)| (cloud.vector(j).cast::<f64>() - p64).dot(axis) >= 0.0)
            .count();
        if 2 * pos >= near.len() { 1.0 } else { -1.0 }
    };
    x *= sign(&x);
    z *= sign(&z);
    let y = z.cross(&x);
    let frame = Matrix3::from_rows(&[x.transpose(), y.transpose(), z.transpose()]);
    Some(frame.cast())
}

/// A gravity-aligned local frame at `p`, for clouds whose z is up (both robots carry an IMU):
/// z up, x the main horizontal direction of the distance-weighted (R - d) support, signed to the
/// majority of the neighbours as Tombari's. Only the yaw is left to the data, so the frame
/// cannot tilt with a partial view of the support; `None` for a support with no horizontal
/// extent.
pub fn gravity_frame(
    cloud: &PointCloud,
    p: Vector3<f32>,
    near: &[(usize, f32)],
    radius: f32,
) -> Option<Matrix3<f32>> {
    let mut m = Matrix2::<f64>::zeros();
    for &(j, d2) in near {
        let w = f64::from(radius - d2.sqrt());
        if w > 0.0 {
            let d = (cloud.vector(j) - p).cast::<f64>();
            let h = Vector2::new(d.x, d.y);
            m += w * h * h.transpose();
        }
    }
    let e = SymmetricEigen::new(m);
    let k = usize::from(e.eigenvalues[1] > e.eigenvalues[0]);
    if e.eigenvalues[k] <= 0.0 {
        return None;
    }
    let mut x = Vector3::new(e.eigenvectors[(0, k)], e.eigenvectors[(1, k)], 0.0);
    let ahead = near
        .iter()
        .filter(|&&(j, _)| (cloud.vector(j) - p).cast::<f64>().dot(&x) >= 0.0)
        .count();
    if 2 * ahead < near.len() {
        x = -x;
    }
    let z = Vector3::z();
    Some(Matrix3::from_rows(&[x.transpose(), z.cross(&x).transpose(), z.transpose()]).cast())
}

/// Splits a continuous bin coordinate between its two nearest bins: (lower, upper, weight of
/// the upper). `wrap` joins the last bin to the first (azimuth).
fn split(coord: f32, bins: usize, wrap: bool) -> (usize, usize, f32) {
    let c = coord - 0.5;
    let lo = c.floor();
    let frac = c - lo;
    let lo = lo as i64;
    let n = bins as i64;
    if wrap {
        (
            lo.rem_euclid(n) as usize,
            (lo + 1).rem_euclid(n) as usize,
            frac,
        )
    } else if lo < 0 {
        (0, 0, 0.0)
    } else if lo >= n - 1 {
        (bins - 1, bins - 1, 0.0)
    } else {
        (lo as usize, lo as usize + 1, frac)
    }
}

/// How a SHOT's local frame is found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameKind {
    /// Tombari's, from the support's scatter ([`local_frame`]).
    Tombari,
    /// z up, only the yaw from the support ([`gravity_frame`]).
    Gravity,
}

/// The SHOT of the point `p` over the neighbours `near` (indices into `cloud`, with normals) in
/// a sphere of `radius`, in Tombari's frame.
pub fn shot_at(
    cloud: &PointCloud,
    p: Vector3<f32>,
    near: &[(usize, f32)],
    radius: f32,
) -> Option<Vec<f32>> {
    shot_in(cloud, p, near, radius, FrameKind::Tombari)
}

/// The SHOT of `p` in the frame of `kind`; `None` for too small a support or no frame.
pub fn shot_in(
    cloud: &PointCloud,
    p: Vector3<f32>,
    near: &[(usize, f32)],
    radius: f32,
    kind: FrameKind,
) -> Option<Vec<f32>> {
    cloud.normals()?;
    let near: Vec<(usize, f32)> = near.iter().copied().filter(|&(_, d2)| d2 > 0.0).collect();
    if near.len() < MIN_NEIGHBOURS {
        return None;
    }
    let frame = match kind {
        FrameKind::Tombari => local_frame(cloud, p, &near, radius)?,
        FrameKind::Gravity => gravity_frame(cloud, p, &near, radius)?,
    };
    shot_with_frame(cloud, p, &near, radius, &frame)
}

/// The SHOT of `p` in a given local frame (rows x, y, z).
pub fn shot_with_frame(
    cloud: &PointCloud,
    p: Vector3<f32>,
    near: &[(usize, f32)],
    radius: f32,
    frame: &Matrix3<f32>,
) -> Option<Vec<f32>> {
    let normals = cloud.normals()?;
    let z = frame.row(2).transpose();
    let mut hist = vec![0.0f32; DIM];
    for &(j, d2) in near.iter().filter(|&&(_, d2)| d2 > 0.0) {
        let d = d2.sqrt();
        let local = frame * (cloud.vector(j) - p);
        let cosine = Vector3::from(normals.get(j)).dot(&z).clamp(-1.0, 1.0);
        let c = split((cosine + 1.0) * 0.5 * COS_BINS as f32, COS_BINS, false);
        let azimuth = local.y.atan2(local.x);
        let a = split(
            (azimuth + std::f32::consts::PI) / std::f32::consts::TAU * AZIMUTH as f32,
            AZIMUTH,
            true,
        );
        let elevation = (local.z / d).clamp(-1.0, 1.0).asin();
        let e = split(
            (elevation + std::f32::consts::FRAC_PI_2) / std::f32::consts::PI * ELEVATION as f32,
            ELEVATION,
            false,
        );
        let r = split(d / radius * RADIAL as f32, RADIAL, false);
        for (ci, cw) in [(c.0, 1.0 - c.2), (c.1, c.2)] {
            for (ai, aw) in [(a.0, 1.0 - a.2), (a.1, a.2)] {
                for (ei, ew) in [(e.0, 1.0 - e.2), (e.1, e.2)] {
                    for (ri, rw) in [(r.0, 1.0 - r.2), (r.1, r.2)] {
                        let w = cw * aw * ew * rw;
                        if w > 0.0 {
                            let volume = (ri * ELEVATION + ei) * AZIMUTH + ai;
                            hist[volume * COS_BINS + ci] += w;
                        }
                    }
                }
            }
        }
    }
    let norm = hist.iter().map(|v| v * v).sum::<f32>().sqrt();
    (norm > 0.0).then(|| {
        hist.iter_mut().for_each(|v| *v /= norm);
        hist
    })
}

/// SHOT of the points `features` of `cloud` (with normals) over `radius_m`, in Tombari's frame.
pub fn describe(
    cloud: &PointCloud,
    tree: &Tree3,
    radius_m: f32,
    features: &[usize],
) -> Descriptors {
    describe_in(cloud, tree, radius_m, features, FrameKind::Tombari)
}

/// SHOT of the points `features` of `cloud` (with normals, z up) over `radius_m`, each in its
/// [`gravity_frame`].
pub fn describe_upright(
    cloud: &PointCloud,
    tree: &Tree3,
    radius_m: f32,
    features: &[usize],
) -> Descriptors {
    describe_in(cloud, tree, radius_m, features, FrameKind::Gravity)
}

fn describe_in(
    cloud: &PointCloud,
    tree: &Tree3,
    radius_m: f32,
    features: &[usize],
    kind: FrameKind,
) -> Descriptors {
    let rows = features
        .par_iter()
        .map(|&i| {
            let near = tree.within(&cloud.point(i), radius_m);
            shot_in(cloud, cloud.vector(i), &near, radius_m, kind)
        })
        .collect();
    Descriptors::from_rows(DIM, rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cloud::Normals;
    use nalgebra::Rotation3;

    /// An L of two walls and a floor, rotated about z by `yaw`, with normals.
    fn corner(yaw: f32) -> PointCloud {
        let r = Rotation3::from_axis_angle(&Vector3::z_axis(), yaw);
        let mut points = Vec::new();
        let mut normals = Vec::new();
        for i in 0..20 {
            for j in 0..10 {
                let (a, b) = (i as f32 * 0.1, j as f32 * 0.1);
                points.push((r * Vector3::new(a, 0.0, b)).into());
                normals.push(r * Vector3::y());
                points.push((r * Vector3::new(0.0, a * 0.5, b)).into());
                normals.push(r * Vector3::x());
                points.push((r * Vector3::new(a, a * 0.25 + 0.05, 0.0)).into());
                normals.push(Vector3::z());
            }
        }
        let mut cloud = PointCloud::from_points(&points);
        cloud.set_normals(Normals {
            x: normals.iter().map(|n| n.x).collect(),
            y: normals.iter().map(|n| n.y).collect(),
            z: normals.iter().map(|n| n.z).collect(),
        });
        cloud
    }

    #[test]
    fn the_gravity_frame_keeps_z_up_and_turns_with_the_cloud() {
        let (a, b) = (corner(0.0), corner(1.1));
        let near = |c: &PointCloud| Tree3::new(&c.points()).within(&[0.0, 0.0, 0.5], 2.0);
        let fa = gravity_frame(&a, Vector3::new(0.0, 0.0, 0.5), &near(&a), 2.0).expect("a frame");
        let fb = gravity_frame(&b, Vector3::new(0.0, 0.0, 0.5), &near(&b), 2.0).expect("a frame");
        assert_eq!(fa.row(2), Vector3::z().transpose());
        let turned = Rotation3::from_axis_angle(&Vector3::z_axis(), 1.1) * fa.row(0).transpose();
        assert!((turned - fb.row(0).transpose()).norm() < 1e-4, "{fa} {fb}");
        // The descriptors in those frames are the same: SHOT becomes yaw-invariant.
        let da = shot_with_frame(&a, Vector3::new(0.0, 0.0, 0.5), &near(&a), 2.0, &fa)
            .expect("a descriptor");
        let db = shot_with_frame(&b, Vector3::new(0.0, 0.0, 0.5), &near(&b), 2.0, &fb)
            .expect("a descriptor");
        let d2: f32 = da.iter().zip(&db).map(|(x, y)| (x - y) * (x - y)).sum();
        assert!(d2 < 1e-6, "{d2}");
        // A support with no horizontal extent has no frame.
        let column: Vec<[f32; 3]> = (0..10).map(|k| [0.0, 0.0, k as f32 * 0.1]).collect();
        let c = PointCloud::from_points(&column);
        let near_c = Tree3::new(&c.points()).within(&[0.0, 0.0, 0.0], 2.0);
        assert!(gravity_frame(&c, Vector3::zeros(), &near_c, 2.0).is_none());
    }
}
