//! The robot's perception between its depth camera and the planners: the cloud thinned to one
//! point per voxel (the centroid of the voxel's points, as PCL's voxel grid filter), so that
//! the planners get the density the reference worked with (annex D: 5 000 to 21 000 points;
//! annex E: about 12 000) and the message its bounded size.

use std::collections::BTreeMap;

/// `points` thinned to the centroid of each occupied cube of side `voxel_m`, in the voxels'
/// order (deterministic); non-finite points are dropped. `voxel_m` ≤ 0 keeps every finite
/// point.
pub fn voxel_downsample(points: &[[f32; 3]], voxel_m: f64) -> Vec<[f32; 3]> {
    let finite = points.iter().filter(|p| p.iter().all(|c| c.is_finite()));
    if voxel_m.is_nan() || voxel_m <= 0.0 {
        return finite.copied().collect();
    }
    let mut cells: BTreeMap<[i64; 3], ([f64; 3], u32)> = BTreeMap::new();
    for p in finite {
        let key = p.map(|c| (f64::from(c) / voxel_m).floor() as i64);
        let e = cells.entry(key).or_insert(([0.0; 3], 0));
        for (sum, c) in e.0.iter_mut().zip(p) {
            *sum += f64::from(*c);
        }
        e.1 += 1;
    }
    cells
        .values()
        .map(|(s, n)| s.map(|c| (c / f64::from(*n)) as f32))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_centroid_per_voxel_and_non_finite_points_dropped() {
        let pts = [
            [0.001, 0.001, 0.0],
            [0.003, 0.003, 0.0],
            [0.011, 0.0, 0.0],
            [f32::NAN, 0.0, 0.0],
        ];
        let out = voxel_downsample(&pts, 0.01);
        assert_eq!(out.len(), 2);
        assert!((out[0][0] - 0.002).abs() < 1e-6 && (out[0][1] - 0.002).abs() < 1e-6);
        assert!((out[1][0] - 0.011).abs() < 1e-6);
        assert_eq!(voxel_downsample(&pts, 0.0).len(), 3);
    }
}
