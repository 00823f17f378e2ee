//! The point cloud: `f32` structure of arrays with optional normals, its transforms and voxel
//! down-sampling.

use std::collections::HashMap;

use nalgebra::{Isometry3, Matrix3, Matrix4, Point3, Vector3};

/// Unit normals, one per point, as three arrays.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Normals {
    /// x components.
    pub x: Vec<f32>,
    /// y components.
    pub y: Vec<f32>,
    /// z components.
    pub z: Vec<f32>,
}

impl Normals {
    /// The normal of point `i`.
    pub fn get(&self, i: usize) -> [f32; 3] {
        [self.x[i], self.y[i], self.z[i]]
    }
}

/// A point cloud in metres, stored as arrays of x, y and z (the per-point loops read one
/// coordinate at a time and vectorise), with normals once [`crate::normals::estimate`] ran.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PointCloud {
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
    normals: Option<Normals>,
}

impl PointCloud {
    /// A cloud of these points (no normals).
    pub fn from_points(points: &[[f32; 3]]) -> Self {
        Self {
            x: points.iter().map(|p| p[0]).collect(),
            y: points.iter().map(|p| p[1]).collect(),
            z: points.iter().map(|p| p[2]).collect(),
            normals: None,
        }
    }

    /// A cloud of these points with these normals (`None` if the lengths differ).
    pub fn with_normals(points: &[[f32; 3]], normals: &[[f32; 3]]) -> Option<Self> {
        if points.len() != normals.len() {
            return None;
        }
        let mut cloud = Self::from_points(points);
        cloud.normals = Some(Normals {
            x: normals.iter().map(|n| n[0]).collect(),
            y: normals.iter().map(|n| n[1]).collect(),
            z: normals.iter().map(|n| n[2]).collect(),
        });
        Some(cloud)
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True if the cloud has no point.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Point `i`.
    pub fn point(&self, i: usize) -> [f32; 3] {
        [self.x[i], self.y[i], self.z[i]]
    }

    /// Point `i` as a nalgebra vector.
    pub fn vector(&self, i: usize) -> Vector3<f32> {
        Vector3::new(self.x[i], self.y[i], self.z[i])
    }

    /// All points as rows (the form the k-d tree and PLY writer take).
    pub fn points(&self) -> Vec<[f32; 3]> {
        (0..self.len()).map(|i| self.point(i)).collect()
    }

    /// The x array.
    pub fn xs(&self) -> &[f32] {
        &self.x
    }

    /// The y array.
    pub fn ys(&self) -> &[f32] {
        &self.y
    }

    /// The z array.
    pub fn zs(&self) -> &[f32] {
        &self.z
    }

    /// The normals, if estimated or read.
    pub fn normals(&self) -> Option<&Normals> {
        self.normals.as_ref()
    }

    /// Sets the normals (`false`, and nothing set, if the length differs from the points').
    pub fn set_normals(&mut self, normals: Normals) -> bool {
        let n = self.len();
        if normals.x.len() != n || normals.y.len() != n || normals.z.len() != n {
            return false;
        }
        self.normals = Some(normals);
        true
    }

    /// True if every coordinate is finite.
    pub fn is_finite(&self) -> bool {
        self.x
            .iter()
            .chain(&self.y)
            .chain(&self.z)
            .all(|v| v.is_finite())
    }

    /// The points at these indices (normals kept).
    pub fn select(&self, indices: &[usize]) -> Self {
        Self {
            x: indices.iter().map(|&i| self.x[i]).collect(),
            y: indices.iter().map(|&i| self.y[i]).collect(),
            z: indices.iter().map(|&i| self.z[i]).collect(),
            normals: self.normals.as_ref().map(|n| Normals {
                x: indices.iter().map(|&i| n.x[i]).collect(),
                y: indices.iter().map(|&i| n.y[i]).collect(),
                z: indices.iter().map(|&i| n.z[i]).collect(),
            }),
        }
    }

    /// Mean of the points (the origin for an empty cloud).
    pub fn centroid(&self) -> Vector3<f32> {
        if self.is_empty() {
            return Vector3::zeros();
        }
        let n = self.len() as f64;
        let s = |v: &[f32]| (v.iter().map(|&a| f64::from(a)).sum::<f64>() / n) as f32;
        Vector3::new(s(&self.x), s(&self.y), s(&self.z))
    }

    /// The cloud under an affine 4×4 transform (rigid, or with a scale: the UAV map's scale
    /// error). Normals are carried by the inverse transpose and re-normalised.
    pub fn transformed(&self, m: &Matrix4<f32>) -> Self {
        let mut out = self.clone();
        for i in 0..self.len() {
            let p = m.transform_point(&Point3::from(self.vector(i)));
            out.x[i] = p.x;
            out.y[i] = p.y;
            out.z[i] = p.z;
        }
        if let Some(n) = &self.normals {
            let linear: Matrix3<f32> = m.fixed_view::<3, 3>(0, 0).into_owned();
            let carry = linear.try_inverse().map(|inv| inv.transpose());
            let mut normals = n.clone();
            for i in 0..self.len() {
                let v = Vector3::from(n.get(i));
                let w = carry.map_or(v, |c| c * v);
                let w = w.try_normalize(f32::EPSILON).unwrap_or(v);
                normals.x[i] = w.x;
                normals.y[i] = w.y;
                normals.z[i] = w.z;
            }
            out.normals = Some(normals);
        }
        out
    }

    /// The cloud under a rigid transform.
    pub fn transformed_isometry(&self, iso: &Isometry3<f32>) -> Self {
        self.transformed(&iso.to_homogeneous())
    }

    /// The cloud scaled about the origin by `s` (normals unchanged).
    pub fn scaled(&self, s: f32) -> Self {
        self.transformed(&Matrix4::new_scaling(s))
    }

    /// Voxel-grid down-sampling: one point per occupied cube of side `leaf_m`, the mean of the
    /// points in it (normals averaged and re-normalised). The result is in Morton (Z-curve)
    /// order of the voxels: neighbours in space are neighbours in memory, which halves the time
    /// of the radius queries every descriptor makes, and the order does not depend on hashing.
    pub fn voxel_down_sample(&self, leaf_m: f32) -> Self {
        if leaf_m <= 0.0 || !leaf_m.is_finite() || self.is_empty() {
            return self.clone();
        }
        let inv = 1.0 / leaf_m;
        let mut slot: HashMap<[i32; 3], usize> = HashMap::with_capacity(self.len() / 4);
        let mut keys: Vec<[i32; 3]> = Vec::new();
        let mut sums: Vec<[f64; 7]> = Vec::new();
        for i in 0..self.len() {
            let key = [
                (self.x[i] * inv).floor() as i32,
                (self.y[i] * inv).floor() as i32,
                (self.z[i] * inv).floor() as i32,
            ];
            let k = *slot.entry(key).or_insert_with(|| {
                sums.push([0.0; 7]);
                keys.push(key);
                sums.len() - 1
            });
            let s = &mut sums[k];
            s[0] += f64::from(self.x[i]);
            s[1] += f64::from(self.y[i]);
            s[2] += f64::from(self.z[i]);
            if let Some(n) = &self.normals {
                s[3] += f64::from(n.x[i]);
                s[4] += f64::from(n.y[i]);
                s[5] += f64::from(n.z[i]);
            }
            s[6] += 1.0;
        }
        let mut order: Vec<usize> = (0..sums.len()).collect();
        order.sort_unstable_by_key(|&k| morton(keys[k]));
        let sums: Vec<[f64; 7]> = order.iter().map(|&k| sums[k]).collect();
        let points: Vec<[f32; 3]> = sums
            .iter()
            .map(|s| {
                [
                    (s[0] / s[6]) as f32,
                    (s[1] / s[6]) as f32,
                    (s[2] / s[6]) as f32,
                ]
            })
            .collect();
        let mut out = Self::from_points(&points);
        if self.normals.is_some() {
            let normals: Vec<[f32; 3]> = sums
                .iter()
                .map(|s| {
                    let v = Vector3::new(s[3], s[4], s[5]);
                    let v = v.try_normalize(f64::EPSILON).unwrap_or(Vector3::z());
                    [v.x as f32, v.y as f32, v.z as f32]
                })
                .collect();
            out = Self::with_normals(&points, &normals).unwrap_or(out);
        }
        out
    }
}

/// The Morton code of a voxel: the bits of its three coordinates (offset to unsigned, 21 bits
/// each) interleaved.
fn morton(key: [i32; 3]) -> u64 {
    let spread = |v: i32| -> u64 {
        let mut x = ((i64::from(v) + (1 << 20)) as u64) & 0x1f_ffff;
        x = (x | (x << 32)) & 0x1f_0000_0000_ffff;
        x = (x | (x << 16)) & 0x1f_0000_ff00_00ff;
        x = (x | (x << 8)) & 0x100f_00f0_0f00_f00f;
        x = (x | (x << 4)) & 0x10c3_0c30_c30c_30c3;
        x = (x | (x << 2)) & 0x1249_2492_4924_9249;
        x
    };
    spread(key[0]) | (spread(key[1]) << 1) | (spread(key[2]) << 2)
}
