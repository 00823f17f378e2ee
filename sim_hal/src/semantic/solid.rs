//! The simple solids the district is made of and their ray intersections.

use nalgebra::{Point3, Vector3};

/// A solid of an instance: an axis-aligned box or an upright cylinder.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Solid {
    /// Axis-aligned box (the street grid is axis-aligned, so buildings, cars, hedges and fences are).
    Box {
        /// Lower corner, metres ENU.
        min: [f64; 3],
        /// Upper corner, metres ENU.
        max: [f64; 3],
    },
    /// Upright cylinder (tree crowns and trunks, poles).
    Cylinder {
        /// Axis position x, y, metres ENU.
        centre: [f64; 2],
        /// Radius, metres.
        radius: f64,
        /// Bottom and top heights, metres.
        z: [f64; 2],
    },
}

impl Solid {
    /// Axis-aligned bounds (lower, upper corner).
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        match *self {
            Solid::Box { min, max } => (min, max),
            Solid::Cylinder { centre, radius, z } => (
                [centre[0] - radius, centre[1] - radius, z[0]],
                [centre[0] + radius, centre[1] + radius, z[1]],
            ),
        }
    }

    /// Centre of its bounds.
    pub fn centre(&self) -> Point3<f64> {
        let (lo, hi) = self.bounds();
        Point3::new(
            (lo[0] + hi[0]) / 2.0,
            (lo[1] + hi[1]) / 2.0,
            (lo[2] + hi[2]) / 2.0,
        )
    }

    /// Ray parameter of the first entry of `origin + t·dir` (t > 0), if the ray hits it.
    pub fn intersect(&self, origin: &Point3<f64>, dir: &Vector3<f64>) -> Option<f64> {
        match *self {
            Solid::Box { min, max } => slab(origin, dir, min, max),
            Solid::Cylinder { centre, radius, z } => cylinder(origin, dir, centre, radius, z),
        }
    }
}

/// Slab test; a ray starting inside reports no hit (cameras are never inside solids).
fn slab(o: &Point3<f64>, d: &Vector3<f64>, min: [f64; 3], max: [f64; 3]) -> Option<f64> {
    let (mut t0, mut t1) = (0.0_f64, f64::INFINITY);
    for a in 0..3 {
        if d[a].abs() < 1e-12 {
            if o[a] < min[a] || o[a] > max[a] {
                return None;
            }
            continue;
        }
        let inv = 1.0 / d[a];
        let (mut ta, mut tb) = ((min[a] - o[a]) * inv, (max[a] - o[a]) * inv);
        if ta > tb {
            std::mem::swap(&mut ta, &mut tb);
        }
        t0 = t0.max(ta);
        t1 = t1.min(tb);
        if t0 > t1 {
            return None;
        }
    }
    (t0 > 0.0).then_some(t0)
}

/// Side wall first, then the caps.
fn cylinder(o: &Point3<f64>, d: &Vector3<f64>, c: [f64; 2], r: f64, z: [f64; 2]) -> Option<f64> {
    let (ox, oy) = (o.x - c[0], o.y - c[1]);
    let a = d.x * d.x + d.y * d.y;
    let mut best = f64::INFINITY;
    if a > 1e-12 {
        let b = 2.0 * (ox * d.x + oy * d.y);
        let cc = ox * ox + oy * oy - r * r;
        let disc = b * b - 4.0 * a * cc;
        if disc >= 0.0 {
            let t = (-b - disc.sqrt()) / (2.0 * a);
            let hz = o.z + t * d.z;
            if t > 0.0 && hz >= z[0] && hz <= z[1] {
                best = t;
            }
        }
    }
    if d.z.abs() > 1e-12 {
        for cap in z {
            let t = (cap - o.z) / d.z;
            if t > 0.0 && t < best {
                let (x, y) = (ox + t * d.x, oy + t * d.y);
                if x * x + y * y <= r * r {
                    best = t;
                }
            }
        }
    }
    best.is_finite().then_some(best)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_hit_from_outside_and_miss() {
        let b = Solid::Box {
            min: [1.0, -1.0, 0.0],
            max: [3.0, 1.0, 2.0],
        };
        let o = Point3::new(0.0, 0.0, 1.0);
        let t = b.intersect(&o, &Vector3::x()).expect("hits the near face");
        assert!((t - 1.0).abs() < 1e-12);
        assert!(b.intersect(&o, &Vector3::y()).is_none());
        assert!(b.intersect(&o, &-Vector3::x()).is_none());
    }

    #[test]
    fn cylinder_side_and_top() {
        let c = Solid::Cylinder {
            centre: [5.0, 0.0],
            radius: 1.0,
            z: [0.0, 4.0],
        };
        let side = c
            .intersect(&Point3::new(0.0, 0.0, 1.0), &Vector3::x())
            .expect("side wall");
        assert!((side - 4.0).abs() < 1e-9);
        let top = c
            .intersect(&Point3::new(5.2, 0.1, 10.0), &-Vector3::z())
            .expect("top cap");
        assert!((top - 6.0).abs() < 1e-9);
        assert!(
            c.intersect(&Point3::new(7.0, 0.0, 10.0), &-Vector3::z())
                .is_none()
        );
    }
}
