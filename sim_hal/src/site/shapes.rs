//! The site's solids and their ray intersections: boxes turned about z, vertical cylinders,
//! and the ground as a smooth height field.

/// A solid of the site.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Solid {
    /// A box turned by `yaw_rad` about z.
    Box {
        /// Centre, m.
        centre: [f64; 3],
        /// Half extents along its own axes, m.
        half: [f64; 3],
        /// Yaw, rad.
        yaw_rad: f64,
    },
    /// A vertical cylinder standing on `base`.
    Cylinder {
        /// Centre of the bottom disc, m.
        base: [f64; 3],
        /// Radius, m.
        radius: f64,
        /// Height, m.
        height: f64,
    },
}

/// What a solid stands for (for pictures and for the tests' bookkeeping).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Rubble: blocks and slabs in piles.
    Rubble,
    /// A building's walls and roof.
    Building,
    /// A car or a truck.
    Vehicle,
    /// The tunnel's walls and roof.
    Tunnel,
    /// A tree trunk or a pole.
    Pole,
    /// A machine, tank or pipe of the hall.
    Machine,
    /// The hall's walls, pillars and roof.
    Hall,
}

/// A solid with its kind.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Part {
    /// Its shape.
    pub solid: Solid,
    /// What it is.
    pub kind: Kind,
}

/// A ray hit: the distance along the (unit) direction and the surface normal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Distance, m.
    pub t: f64,
    /// Outward normal.
    pub normal: [f64; 3],
}

impl Solid {
    /// The disc in x, y that holds the solid: (centre, radius).
    pub fn footprint(&self) -> ([f64; 2], f64) {
        match *self {
            Solid::Box { centre, half, .. } => ([centre[0], centre[1]], half[0].hypot(half[1])),
            Solid::Cylinder { base, radius, .. } => ([base[0], base[1]], radius),
        }
    }

    /// Highest point, m.
    pub fn top(&self) -> f64 {
        match *self {
            Solid::Box { centre, half, .. } => centre[2] + half[2],
            Solid::Cylinder { base, height, .. } => base[2] + height,
        }
    }

    /// The nearest hit of the ray `o + t·d` (d a unit vector) with `t` in (`t_min`, `t_max`).
    pub fn intersect(&self, o: [f64; 3], d: [f64; 3], t_min: f64, t_max: f64) -> Option<Hit> {
        match *self {
            Solid::Box {
                centre,
                half,
                yaw_rad,
            } => {
                // Into the box's frame: turn by −yaw about z.
                let (s, c) = yaw_rad.sin_cos();
                let p = [o[0] - centre[0], o[1] - centre[1], o[2] - centre[2]];
                let lo = [c * p[0] + s * p[1], -s * p[0] + c * p[1], p[2]];
                let ld = [c * d[0] + s * d[1], -s * d[0] + c * d[1], d[2]];
                let (mut t0, mut t1) = (t_min, t_max);
                let mut axis = 0usize;
                let mut sign = 1.0;
                for k in 0..3 {
                    if ld[k].abs() < 1e-12 {
                        if lo[k].abs() > half[k] {
                            return None;
                        }
                        continue;
                    }
                    let inv = 1.0 / ld[k];
                    let (mut a, mut b) = ((-half[k] - lo[k]) * inv, (half[k] - lo[k]) * inv);
                    let mut sg = -1.0;
                    if a > b {
                        std::mem::swap(&mut a, &mut b);
                        sg = 1.0;
                    }
                    if a > t0 {
                        t0 = a;
                        axis = k;
                        sign = sg;
                    }
                    t1 = t1.min(b);
                    if t0 > t1 {
                        return None;
                    }
                }
                if t0 <= t_min {
                    // The origin is inside (or the box is behind): no entry face.
                    return None;
                }
                let mut n = [0.0; 3];
                n[axis] = sign;
                // Back to the world: turn by +yaw.
                let normal = [c * n[0] - s * n[1], s * n[0] + c * n[1], n[2]];
                Some(Hit { t: t0, normal })
            }
            Solid::Cylinder {
                base,
                radius,
                height,
            } => {
                let p = [o[0] - base[0], o[1] - base[1], o[2] - base[2]];
                let mut best: Option<Hit> = None;
                let mut take = |t: f64, n: [f64; 3]| {
                    if t > t_min && t < t_max && best.is_none_or(|b| t < b.t) {
                        best = Some(Hit { t, normal: n });
                    }
                };
                // The side.
                let a = d[0] * d[0] + d[1] * d[1];
                if a > 1e-12 {
                    let b = p[0] * d[0] + p[1] * d[1];
                    let cc = p[0] * p[0] + p[1] * p[1] - radius * radius;
                    let disc = b * b - a * cc;
                    if disc >= 0.0 {
                        let t = (-b - disc.sqrt()) / a;
                        let z = p[2] + t * d[2];
                        if (0.0..=height).contains(&z) {
                            let x = p[0] + t * d[0];
                            let y = p[1] + t * d[1];
                            take(t, [x / radius, y / radius, 0.0]);
                        }
                    }
                }
                // The caps.
                if d[2].abs() > 1e-12 {
                    for (z, nz) in [(height, 1.0), (0.0, -1.0)] {
                        let t = (z - p[2]) / d[2];
                        let x = p[0] + t * d[0];
                        let y = p[1] + t * d[1];
                        if x * x + y * y <= radius * radius {
                            take(t, [0.0, 0.0, nz]);
                        }
                    }
                }
                best
            }
        }
    }
}

/// The ground: a smooth, seeded height field (a sum of a few long waves), m.
#[derive(Debug, Clone, PartialEq)]
pub struct Ground {
    /// (amplitude m, kx, ky, phase) of each wave.
    pub waves: Vec<[f64; 4]>,
    /// Levelled discs (centre, radius m, height m): the ground is flat inside and blends into
    /// the waves over [`BLEND_M`] (a tunnel stands on level ground).
    pub flats: Vec<([f64; 2], f64, f64)>,
}

/// Width of the blend around a levelled disc, m.
pub const BLEND_M: f64 = 6.0;

impl Ground {
    /// Flat ground.
    pub fn flat() -> Self {
        Self {
            waves: Vec::new(),
            flats: Vec::new(),
        }
    }

    fn waves_at(&self, x: f64, y: f64) -> f64 {
        self.waves
            .iter()
            .map(|w| w[0] * (w[1] * x + w[2] * y + w[3]).sin())
            .sum()
    }

    /// Height at (x, y), m.
    pub fn height(&self, x: f64, y: f64) -> f64 {
        let mut h = self.waves_at(x, y);
        for (c, r, level) in &self.flats {
            let d = (x - c[0]).hypot(y - c[1]) - r;
            let w = (d / BLEND_M).clamp(0.0, 1.0);
            let w = w * w * (3.0 - 2.0 * w);
            h = level * (1.0 - w) + h * w;
        }
        h
    }

    /// The normal at (x, y) (central differences over 5 cm).
    pub fn normal(&self, x: f64, y: f64) -> [f64; 3] {
        let e = 0.05;
        let gx = (self.height(x + e, y) - self.height(x - e, y)) / (2.0 * e);
        let gy = (self.height(x, y + e) - self.height(x, y - e)) / (2.0 * e);
        let n = (gx * gx + gy * gy + 1.0).sqrt();
        [-gx / n, -gy / n, 1.0 / n]
    }

    /// The ray's first crossing of the ground within (`t_min`, `t_max`): marched in 0.25 m
    /// steps and refined by bisection (the waves are tens of metres long).
    pub fn intersect(&self, o: [f64; 3], d: [f64; 3], t_min: f64, t_max: f64) -> Option<Hit> {
        let above = |t: f64| o[2] + t * d[2] - self.height(o[0] + t * d[0], o[1] + t * d[1]);
        let step = 0.25;
        let mut t0 = t_min.max(0.0);
        let mut f0 = above(t0);
        if f0 <= 0.0 {
            return None;
        }
        while t0 < t_max {
            let t1 = (t0 + step).min(t_max);
            let f1 = above(t1);
            if f1 <= 0.0 {
                let (mut a, mut b) = (t0, t1);
                for _ in 0..30 {
                    let m = 0.5 * (a + b);
                    if above(m) > 0.0 {
                        a = m;
                    } else {
                        b = m;
                    }
                }
                let t = 0.5 * (a + b);
                let normal = self.normal(o[0] + t * d[0], o[1] + t * d[1]);
                return Some(Hit { t, normal });
            }
            t0 = t1;
            f0 = f1;
        }
        let _ = f0;
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_turned_box_is_hit_on_the_face_facing_the_ray() {
        let b = Solid::Box {
            centre: [10.0, 0.0, 1.0],
            half: [1.0, 2.0, 1.0],
            yaw_rad: std::f64::consts::FRAC_PI_2,
        };
        // Turned 90°: its 2 m half extent now lies along x.
        let h = b
            .intersect([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], 0.0, 100.0)
            .expect("hit");
        assert!((h.t - 8.0).abs() < 1e-9, "{}", h.t);
        assert!((h.normal[0] + 1.0).abs() < 1e-9, "{:?}", h.normal);
        // From above: the top face.
        let h = b
            .intersect([10.0, 0.5, 5.0], [0.0, 0.0, -1.0], 0.0, 100.0)
            .expect("hit");
        assert!((h.t - 3.0).abs() < 1e-9 && (h.normal[2] - 1.0).abs() < 1e-9);
        assert!(
            b.intersect([0.0, 5.0, 1.0], [1.0, 0.0, 0.0], 0.0, 100.0)
                .is_none()
        );
        // Beyond t_max: no hit.
        assert!(
            b.intersect([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], 0.0, 7.0)
                .is_none()
        );
    }

    #[test]
    fn a_cylinder_is_hit_on_its_side_and_its_top() {
        let c = Solid::Cylinder {
            base: [0.0, 0.0, 0.0],
            radius: 0.5,
            height: 4.0,
        };
        let h = c
            .intersect([-5.0, 0.0, 1.0], [1.0, 0.0, 0.0], 0.0, 100.0)
            .expect("side");
        assert!((h.t - 4.5).abs() < 1e-9 && (h.normal[0] + 1.0).abs() < 1e-9);
        let h = c
            .intersect([0.1, 0.1, 10.0], [0.0, 0.0, -1.0], 0.0, 100.0)
            .expect("top");
        assert!((h.t - 6.0).abs() < 1e-9 && (h.normal[2] - 1.0).abs() < 1e-9);
        assert!(
            c.intersect([-5.0, 0.0, 5.0], [1.0, 0.0, 0.0], 0.0, 100.0)
                .is_none()
        );
    }

    #[test]
    fn the_ground_is_found_under_a_ray_and_its_normal_is_unit() {
        let g = Ground {
            waves: vec![[0.5, 0.1, 0.05, 0.3], [0.2, -0.03, 0.2, 1.0]],
            flats: vec![([20.0, 0.0], 5.0, 0.1)],
        };
        assert!(
            (g.height(21.0, 1.0) - 0.1).abs() < 1e-12,
            "level inside the disc"
        );
        let o = [3.0, -2.0, 10.0];
        let h = g
            .intersect(o, [0.0, 0.0, -1.0], 0.0, 100.0)
            .expect("ground");
        let z = 10.0 - h.t;
        assert!((z - g.height(3.0, -2.0)).abs() < 1e-6);
        let n = h.normal;
        assert!(((n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt() - 1.0).abs() < 1e-9);
        assert!(g.intersect(o, [0.0, 0.0, 1.0], 0.0, 100.0).is_none());
    }
}
