//! The table-top scene of annex D §V-A/§V-B and annex E §IV-A, in the arm's base frame: a
//! horizontal table top with holes cut into it, reflective patches on it, solids on it
//! (boxes, open boxes, balls) and foam slabs; dents pushed into the foams. Every query is
//! analytic (ray–plane, ray–box, ray–sphere, ray–prism; a dented foam top by marching its
//! height field), no mesh.
//!
//! [`Scene::raycast`] is the camera's, [`Scene::height_at`] the 2.5-D truth, and
//! [`Scene::contact`] the spherical tool tip's contact with every primitive, through signed
//! distances: the rigid parts with [`RIGID_STIFFNESS_NPM`], the foams with the stiffness of
//! [`crate::tabletop::foam`]. With several primitives in reach the contact is the one pushing
//! hardest (no sum: our simplification; at an edge the deeper one dominates). The contact is
//! with the undeformed surface (the tip's indentation is the dent); [`Scene::with_indent`]
//! gives the surface with a dent applied, as the camera sees it while the tip pushes.

use serde::Serialize;

use super::foam::FoamMechanics;
use super::vec::{V3, at, dot, finite, norm, scale, sub, unit, unyaw, yaw2};
use crate::arm::Contact;

/// Stiffness of the table, the boxes and the balls as the tip feels them, N/m (our choice:
/// stiff beside the foams' 50–500 N/m, soft enough for the 1 kHz coupling).
pub const RIGID_STIFFNESS_NPM: f64 = 20_000.0;
/// The table board's thickness, m (our choice): a bottomless hole's walls are this tall.
pub const TABLE_BOARD_M: f64 = 0.03;
/// The Optoforce's dome radius (an 8 mm-diameter dome; our reading of its data sheet), m.
pub const OPTOFORCE_TIP_RADIUS_M: f64 = 0.004;
/// Vertical step of the dented foam's ray march, m.
const MARCH_STEP_M: f64 = 5e-4;

/// A 2-D shape on the table, about its centre.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Footprint {
    /// A rectangle of half sizes `half` turned by `yaw_rad` about z.
    Rect {
        /// Half sizes along its own axes, m.
        half: [f64; 2],
        /// Yaw, rad.
        yaw_rad: f64,
    },
    /// A disc.
    Disc {
        /// Radius, m.
        radius: f64,
    },
}

impl Footprint {
    /// Signed 2-D distance of `p` (relative to the centre) to the outline, m (< 0 inside).
    pub fn sdf(&self, p: [f64; 2]) -> f64 {
        match *self {
            Footprint::Rect { half, yaw_rad } => {
                let q = unyaw(p[0], p[1], yaw_rad);
                let d = [q[0].abs() - half[0], q[1].abs() - half[1]];
                let out = d[0].max(0.0).hypot(d[1].max(0.0));
                out + d[0].max(d[1]).min(0.0)
            }
            Footprint::Disc { radius } => p[0].hypot(p[1]) - radius,
        }
    }

    /// Whether `p` (relative to the centre) is inside.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        self.sdf(p) <= 0.0
    }

    /// Half sizes of the axis-aligned bounding rectangle, m.
    pub fn bounding_half(&self) -> [f64; 2] {
        match *self {
            Footprint::Rect { half, yaw_rad } => {
                let (s, c) = yaw_rad.sin_cos();
                [
                    c.abs() * half[0] + s.abs() * half[1],
                    s.abs() * half[0] + c.abs() * half[1],
                ]
            }
            Footprint::Disc { radius } => [radius, radius],
        }
    }

    /// Area, m².
    pub fn area_m2(&self) -> f64 {
        match *self {
            Footprint::Rect { half, .. } => 4.0 * half[0] * half[1],
            Footprint::Disc { radius } => std::f64::consts::PI * radius * radius,
        }
    }

    /// Where a ray inside the prism over the footprint (origin `o`, direction `d`, 2-D,
    /// relative to the centre) leaves it: the parameter and the outward 2-D normal there.
    fn exit(&self, o: [f64; 2], d: [f64; 2]) -> Option<(f64, [f64; 2])> {
        match *self {
            Footprint::Rect { half, yaw_rad } => {
                let lo = unyaw(o[0], o[1], yaw_rad);
                let ld = unyaw(d[0], d[1], yaw_rad);
                let mut best: Option<(f64, [f64; 2])> = None;
                for k in 0..2 {
                    if ld[k].abs() < 1e-15 {
                        continue;
                    }
                    let side = half[k].copysign(ld[k]);
                    let t = (side - lo[k]) / ld[k];
                    if best.is_none_or(|(bt, _)| t < bt) {
                        let mut n = [0.0; 2];
                        n[k] = 1.0f64.copysign(ld[k]);
                        best = Some((t, yaw2(n[0], n[1], yaw_rad)));
                    }
                }
                best
            }
            Footprint::Disc { radius } => {
                let a = d[0] * d[0] + d[1] * d[1];
                if a < 1e-30 {
                    return None;
                }
                let b = o[0] * d[0] + o[1] * d[1];
                let c = o[0] * o[0] + o[1] * o[1] - radius * radius;
                let disc = b * b - a * c;
                if disc < 0.0 {
                    return None;
                }
                let t = (-b + disc.sqrt()) / a;
                let p = [o[0] + t * d[0], o[1] + t * d[1]];
                let n = p[0].hypot(p[1]).max(1e-12);
                Some((t, [p[0] / n, p[1] / n]))
            }
        }
    }
}

/// The table top: a horizontal rectangle, axis-aligned.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Table {
    /// Centre, base frame, m.
    pub centre: [f64; 2],
    /// Size along x and y, m.
    pub size: [f64; 2],
    /// Height of the top, m.
    pub z: f64,
}

impl Table {
    /// Whether (x, y) is over the table.
    pub fn covers(&self, x: f64, y: f64) -> bool {
        (x - self.centre[0]).abs() <= self.size[0] / 2.0
            && (y - self.centre[1]).abs() <= self.size[1] / 2.0
    }
}

/// A hole cut into the table: vertical walls and a flat bottom `depth_m` below the top, or
/// none (bottomless: the walls are the board's thickness and below is nothing).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Hole {
    /// Centre, m.
    pub centre: [f64; 2],
    /// Outline.
    pub footprint: Footprint,
    /// Depth of the bottom below the table top, m; `None`: bottomless.
    pub depth_m: Option<f64>,
}

/// A region of the table the camera returns no points from (specular: a metal plate, water).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Patch {
    /// Centre, m.
    pub centre: [f64; 2],
    /// Outline.
    pub footprint: Footprint,
}

/// A rigid solid on the table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Solid {
    /// A box turned by `yaw_rad` about z.
    Box {
        /// Centre, m.
        centre: [f64; 3],
        /// Half sizes along its own axes, m.
        half: [f64; 3],
        /// Yaw, rad.
        yaw_rad: f64,
    },
    /// A sphere.
    Ball {
        /// Centre, m.
        centre: [f64; 3],
        /// Radius, m.
        radius: f64,
    },
}

/// The open side of an open box, in the box's own axes (before its yaw).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum OpenSide {
    /// The +x face.
    PlusX,
    /// The −x face.
    MinusX,
    /// The +y face.
    PlusY,
    /// The −y face.
    MinusY,
    /// The top.
    Top,
}

/// A foam's hardness.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Hardness {
    /// The force compressing it to 40 % (ISO 2439), N.
    Newtons(f64),
    /// Rigid (a board of the same thickness).
    Rigid,
}

/// A foam slab lying on the table: an axis-aligned rectangle of a thickness.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Foam {
    /// Centre, m.
    pub centre: [f64; 2],
    /// Half sizes along x and y, m.
    pub half: [f64; 2],
    /// Thickness, m.
    pub thickness_m: f64,
    /// Its hardness.
    pub hardness: Hardness,
}

impl Foam {
    /// Its foundation (`None` when rigid or its numbers are not valid).
    pub fn mechanics(&self) -> Option<FoamMechanics> {
        match self.hardness {
            Hardness::Newtons(h) => FoamMechanics::from_hardness(h, self.thickness_m),
            Hardness::Rigid => None,
        }
    }

    /// Whether (x, y) is over it.
    pub fn covers(&self, x: f64, y: f64) -> bool {
        (x - self.centre[0]).abs() <= self.half[0] && (y - self.centre[1]).abs() <= self.half[1]
    }
}

/// A dent pushed into a foam: its centre, depth and contact disc.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Dent {
    /// The foam's index in [`Scene::foams`].
    pub foam: usize,
    /// Centre, m.
    pub centre: [f64; 2],
    /// Depth at the centre, m.
    pub depth_m: f64,
    /// Radius of the loaded disc, m.
    pub contact_radius_m: f64,
}

/// What a ray hit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum HitKind {
    /// The table top.
    Table,
    /// A hole's wall.
    HoleWall(usize),
    /// A hole's bottom.
    HoleBottom(usize),
    /// A solid ([`Scene::solids`]).
    Solid(usize),
    /// A foam slab ([`Scene::foams`]).
    Foam(usize),
    /// The arm's stick or hand (the camera's occluder).
    Arm,
}

/// A ray's first hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Distance along the unit direction, m.
    pub t: f64,
    /// The point, m.
    pub point: [f64; 3],
    /// Outward unit normal.
    pub normal: [f64; 3],
    /// What it is.
    pub kind: HitKind,
    /// Whether the surface is specular there (the camera gets no return).
    pub reflective: bool,
}

/// The scene.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Scene {
    /// The table.
    pub table: Table,
    /// Holes in it (non-overlapping).
    pub holes: Vec<Hole>,
    /// Reflective patches on it.
    pub reflective: Vec<Patch>,
    /// Solids on it.
    pub solids: Vec<Solid>,
    /// Foam slabs on it.
    pub foams: Vec<Foam>,
    /// Dents in the foams.
    pub dents: Vec<Dent>,
}

/// Signed distance of `p` to an axis-aligned box of half sizes `h` about the origin.
fn sdf_box(p: V3, h: V3) -> f64 {
    let d = [p[0].abs() - h[0], p[1].abs() - h[1], p[2].abs() - h[2]];
    let out = norm([d[0].max(0.0), d[1].max(0.0), d[2].max(0.0)]);
    out + d[0].max(d[1]).max(d[2]).min(0.0)
}

/// Ray against an axis-aligned box about the origin: entry parameter and outward normal.
fn ray_box(o: V3, d: V3, h: V3) -> Option<(f64, V3)> {
    let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
    let mut n0 = [0.0; 3];
    for k in 0..3 {
        if d[k].abs() < 1e-15 {
            if o[k].abs() > h[k] {
                return None;
            }
            continue;
        }
        let (a, b) = ((-h[k] - o[k]) / d[k], (h[k] - o[k]) / d[k]);
        let (near, far) = if a < b { (a, b) } else { (b, a) };
        if near > t0 {
            t0 = near;
            n0 = [0.0; 3];
            n0[k] = -1.0f64.copysign(d[k]);
        }
        t1 = t1.min(far);
    }
    (t0 <= t1 && t0 > 1e-9).then_some((t0, n0))
}

fn ray_sphere(o: V3, d: V3, c: V3, r: f64) -> Option<(f64, V3)> {
    let oc = sub(o, c);
    let b = dot(oc, d);
    let q = dot(oc, oc) - r * r;
    let disc = b * b - q;
    if disc < 0.0 {
        return None;
    }
    let t = -b - disc.sqrt();
    if t <= 1e-9 {
        return None;
    }
    let n = unit(sub(at(o, d, t), c))?;
    Some((t, n))
}

impl Solid {
    /// Signed distance to the solid, m.
    pub fn sdf(&self, p: V3) -> f64 {
        match *self {
            Solid::Box {
                centre,
                half,
                yaw_rad,
            } => {
                let q = unyaw(p[0] - centre[0], p[1] - centre[1], yaw_rad);
                sdf_box([q[0], q[1], p[2] - centre[2]], half)
            }
            Solid::Ball { centre, radius } => norm(sub(p, centre)) - radius,
        }
    }

    /// The ray's entry: its distance along `d` (made unit here) and the outward normal there.
    pub fn raycast(&self, o: [f64; 3], d: [f64; 3]) -> Option<(f64, [f64; 3])> {
        let d = unit(d)?;
        match *self {
            Solid::Box {
                centre,
                half,
                yaw_rad,
            } => {
                let lo = unyaw(o[0] - centre[0], o[1] - centre[1], yaw_rad);
                let ld = unyaw(d[0], d[1], yaw_rad);
                let (t, n) = ray_box([lo[0], lo[1], o[2] - centre[2]], [ld[0], ld[1], d[2]], half)?;
                let nw = yaw2(n[0], n[1], yaw_rad);
                Some((t, [nw[0], nw[1], n[2]]))
            }
            Solid::Ball { centre, radius } => ray_sphere(o, d, centre, radius),
        }
    }

    /// The top of the solid over (x, y), if over it.
    fn top_at(&self, x: f64, y: f64) -> Option<f64> {
        match *self {
            Solid::Box {
                centre,
                half,
                yaw_rad,
            } => {
                let q = unyaw(x - centre[0], y - centre[1], yaw_rad);
                (q[0].abs() <= half[0] && q[1].abs() <= half[1]).then_some(centre[2] + half[2])
            }
            Solid::Ball { centre, radius } => {
                let r2 = (x - centre[0]).powi(2) + (y - centre[1]).powi(2);
                (r2 <= radius * radius).then(|| centre[2] + (radius * radius - r2).sqrt())
            }
        }
    }
}

/// A primitive the tip can touch.
#[derive(Debug, Clone, Copy)]
enum Part {
    Table,
    Solid(usize),
    Foam(usize),
}

impl Scene {
    /// An empty table of `size` (x, y) centred at `centre` with its top at `table_z`.
    pub fn new(centre: [f64; 2], size: [f64; 2], table_z: f64) -> Self {
        Self {
            table: Table {
                centre,
                size: [size[0].abs(), size[1].abs()],
                z: table_z,
            },
            holes: Vec::new(),
            reflective: Vec::new(),
            solids: Vec::new(),
            foams: Vec::new(),
            dents: Vec::new(),
        }
    }

    /// Adds a solid box standing on the table: footprint centre, size (x, y, z) in its own
    /// axes, yaw. Returns its index in [`Scene::solids`].
    pub fn add_box(&mut self, centre: [f64; 2], size: [f64; 3], yaw_rad: f64) -> usize {
        let half = size.map(|s| s.abs() / 2.0);
        self.solids.push(Solid::Box {
            centre: [centre[0], centre[1], self.table.z + half[2]],
            half,
            yaw_rad,
        });
        self.solids.len() - 1
    }

    /// Adds a ball resting on the table. Returns its index.
    pub fn add_ball(&mut self, centre: [f64; 2], radius: f64) -> usize {
        let r = radius.abs();
        self.solids.push(Solid::Ball {
            centre: [centre[0], centre[1], self.table.z + r],
            radius: r,
        });
        self.solids.len() - 1
    }

    /// Adds an open box standing on the table: outer size (x, y, z) in its own axes, walls of
    /// `wall_m`, the face `open` missing. Made of five boards; returns their indices.
    pub fn add_open_box(
        &mut self,
        centre: [f64; 2],
        size: [f64; 3],
        yaw_rad: f64,
        open: OpenSide,
        wall_m: f64,
    ) -> Vec<usize> {
        let h = size.map(|s| s.abs() / 2.0);
        let w = wall_m.abs().clamp(1e-4, h[0].min(h[1]).min(h[2]));
        // Boards in the box's own frame (origin at its centre): centre offset and half sizes.
        let boards: [(OpenSide, V3, V3); 5] = [
            (
                OpenSide::PlusX,
                [h[0] - w / 2.0, 0.0, 0.0],
                [w / 2.0, h[1], h[2]],
            ),
            (
                OpenSide::MinusX,
                [-h[0] + w / 2.0, 0.0, 0.0],
                [w / 2.0, h[1], h[2]],
            ),
            (
                OpenSide::PlusY,
                [0.0, h[1] - w / 2.0, 0.0],
                [h[0], w / 2.0, h[2]],
            ),
            (
                OpenSide::MinusY,
                [0.0, -h[1] + w / 2.0, 0.0],
                [h[0], w / 2.0, h[2]],
            ),
            (
                OpenSide::Top,
                [0.0, 0.0, h[2] - w / 2.0],
                [h[0], h[1], w / 2.0],
            ),
        ];
        let mut ids = Vec::new();
        let push = |c: V3, half: V3, s: &mut Self| {
            let cw = yaw2(c[0], c[1], yaw_rad);
            s.solids.push(Solid::Box {
                centre: [
                    centre[0] + cw[0],
                    centre[1] + cw[1],
                    s.table.z + h[2] + c[2],
                ],
                half,
                yaw_rad,
            });
            s.solids.len() - 1
        };
        for (side, c, half) in boards {
            if side != open {
                ids.push(push(c, half, self));
            }
        }
        ids.push(push(
            [0.0, 0.0, -h[2] + w / 2.0],
            [h[0], h[1], w / 2.0],
            self,
        ));
        ids
    }

    /// Adds a hole. Returns its index.
    pub fn add_hole(
        &mut self,
        centre: [f64; 2],
        footprint: Footprint,
        depth_m: Option<f64>,
    ) -> usize {
        self.holes.push(Hole {
            centre,
            footprint,
            depth_m: depth_m.map(f64::abs),
        });
        self.holes.len() - 1
    }

    /// Adds a reflective patch. Returns its index.
    pub fn add_reflective(&mut self, centre: [f64; 2], footprint: Footprint) -> usize {
        self.reflective.push(Patch { centre, footprint });
        self.reflective.len() - 1
    }

    /// Adds a foam slab (axis-aligned). Returns its index.
    pub fn add_foam(
        &mut self,
        centre: [f64; 2],
        size: [f64; 2],
        thickness_m: f64,
        hardness: Hardness,
    ) -> usize {
        self.foams.push(Foam {
            centre,
            half: size.map(|s| s.abs() / 2.0),
            thickness_m: thickness_m.abs(),
            hardness,
        });
        self.foams.len() - 1
    }

    /// The hole under (x, y), if any.
    pub fn hole_at(&self, x: f64, y: f64) -> Option<usize> {
        self.holes
            .iter()
            .position(|h| h.footprint.contains([x - h.centre[0], y - h.centre[1]]))
    }

    /// The foam slab under (x, y), if any.
    pub fn foam_at(&self, x: f64, y: f64) -> Option<usize> {
        self.foams.iter().position(|f| f.covers(x, y))
    }

    /// Whether the table is specular at (x, y).
    pub fn reflective_at(&self, x: f64, y: f64) -> bool {
        self.reflective
            .iter()
            .any(|p| p.footprint.contains([x - p.centre[0], y - p.centre[1]]))
    }

    /// How deep the dents of foam `i` are at (x, y), m.
    fn dent_depth(&self, i: usize, x: f64, y: f64) -> f64 {
        let Some(m) = self.foams.get(i).and_then(Foam::mechanics) else {
            return 0.0;
        };
        self.dents
            .iter()
            .filter(|d| d.foam == i)
            .map(|d| {
                let r = (x - d.centre[0]).hypot(y - d.centre[1]);
                m.dent_at(d.depth_m, d.contact_radius_m, r)
            })
            .sum()
    }

    /// The top of foam `i` at (x, y), dents applied, m.
    fn foam_top(&self, i: usize, x: f64, y: f64) -> f64 {
        let f = &self.foams[i];
        self.table.z + f.thickness_m - self.dent_depth(i, x, y).min(f.thickness_m)
    }

    /// The highest surface over (x, y), m (2.5-D: the top of what is there, the bottom of a
    /// hole); `None` off the table with nothing there, or over a bottomless hole.
    pub fn height_at(&self, x: f64, y: f64) -> Option<f64> {
        let mut best: Option<f64> = None;
        let mut up = |z: f64| best = Some(best.map_or(z, |b: f64| b.max(z)));
        if self.table.covers(x, y) {
            match self.hole_at(x, y) {
                Some(i) => {
                    if let Some(d) = self.holes[i].depth_m {
                        up(self.table.z - d);
                    }
                }
                None => up(self.table.z),
            }
        }
        for s in &self.solids {
            if let Some(z) = s.top_at(x, y) {
                up(z);
            }
        }
        if let Some(i) = self.foam_at(x, y) {
            up(self.foam_top(i, x, y));
        }
        best
    }

    /// The first hit of the ray from `origin` along `dir` (any length; made unit here);
    /// `None` if it hits nothing (or the input is not finite).
    pub fn raycast(&self, origin: [f64; 3], dir: [f64; 3]) -> Option<Hit> {
        if !finite(origin) {
            return None;
        }
        let d = unit(dir)?;
        let mut best: Option<Hit> = self.raycast_table(origin, d);
        let mut take = |h: Hit| {
            if best.is_none_or(|b| h.t < b.t) {
                best = Some(h);
            }
        };
        for (i, s) in self.solids.iter().enumerate() {
            if let Some((t, n)) = s.raycast(origin, d) {
                take(Hit {
                    t,
                    point: at(origin, d, t),
                    normal: n,
                    kind: HitKind::Solid(i),
                    reflective: false,
                });
            }
        }
        for i in 0..self.foams.len() {
            if let Some(h) = self.raycast_foam(i, origin, d) {
                take(h);
            }
        }
        best
    }

    fn raycast_table(&self, o: V3, d: V3) -> Option<Hit> {
        let z = self.table.z;
        if d[2] >= 0.0 || o[2] <= z {
            return None;
        }
        let t = (z - o[2]) / d[2];
        let p = at(o, d, t);
        if !self.table.covers(p[0], p[1]) {
            return None;
        }
        let Some(i) = self.hole_at(p[0], p[1]) else {
            return Some(Hit {
                t,
                point: p,
                normal: [0.0, 0.0, 1.0],
                kind: HitKind::Table,
                reflective: self.reflective_at(p[0], p[1]),
            });
        };
        // Inside the hole's prism from p on: out through a wall, or down to its bottom.
        let h = &self.holes[i];
        let bottom = z - h.depth_m.unwrap_or(TABLE_BOARD_M);
        let t_bottom = (bottom - p[2]) / d[2];
        let rel = [p[0] - h.centre[0], p[1] - h.centre[1]];
        let wall = h.footprint.exit(rel, [d[0], d[1]]);
        match wall {
            Some((tw, n2)) if tw >= 0.0 && tw < t_bottom => Some(Hit {
                t: t + tw,
                point: at(p, d, tw),
                // The wall faces into the hole.
                normal: [-n2[0], -n2[1], 0.0],
                kind: HitKind::HoleWall(i),
                reflective: false,
            }),
            _ => h.depth_m.map(|_| Hit {
                t: t + t_bottom,
                point: at(p, d, t_bottom),
                normal: [0.0, 0.0, 1.0],
                kind: HitKind::HoleBottom(i),
                reflective: false,
            }),
        }
    }

    fn foam_box(&self, i: usize) -> (V3, V3) {
        let f = &self.foams[i];
        let h = f.thickness_m / 2.0;
        (
            [f.centre[0], f.centre[1], self.table.z + h],
            [f.half[0], f.half[1], h],
        )
    }

    fn raycast_foam(&self, i: usize, o: V3, d: V3) -> Option<Hit> {
        let (c, h) = self.foam_box(i);
        let (t, n) = ray_box(sub(o, c), d, h)?;
        let p = at(o, d, t);
        let hit = Hit {
            t,
            point: p,
            normal: n,
            kind: HitKind::Foam(i),
            reflective: false,
        };
        let dents: Vec<&Dent> = self.dents.iter().filter(|x| x.foam == i).collect();
        if n[2] < 0.5 || dents.is_empty() || d[2] >= 0.0 {
            return Some(hit);
        }
        // A dented top: march the height field down from the flat top's entry.
        let Some(m) = self.foams[i].mechanics() else {
            return Some(hit);
        };
        let deepest: f64 = dents.iter().map(|x| x.depth_m).sum::<f64>().min(2.0 * h[2]);
        let horiz = d[0].hypot(d[1]) / -d[2];
        let near = dents.iter().any(|x| {
            (p[0] - x.centre[0]).hypot(p[1] - x.centre[1])
                < m.influence_radius_m(x.contact_radius_m) + deepest * horiz
        });
        if !near {
            return Some(hit);
        }
        let f = |tt: f64| {
            let q = at(o, d, tt);
            q[2] - self.foam_top(i, q[0], q[1])
        };
        let dt = MARCH_STEP_M / -d[2];
        let t_end = t + (deepest + MARCH_STEP_M) / -d[2];
        let (mut lo, mut hi) = (t, t);
        let mut found = f(t) < 0.0;
        while !found && hi < t_end {
            lo = hi;
            hi = (hi + dt).min(t_end);
            found = f(hi) < 0.0;
        }
        if !found {
            return None;
        }
        for _ in 0..30 {
            let mid = 0.5 * (lo + hi);
            if f(mid) < 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        let q = at(o, d, hi);
        if !self.foams[i].covers(q[0], q[1]) {
            // Out through a side while below the flat top: the side wall, as the flat box.
            return Some(hit);
        }
        let e = 1e-4;
        let gx = (self.foam_top(i, q[0] + e, q[1]) - self.foam_top(i, q[0] - e, q[1])) / (2.0 * e);
        let gy = (self.foam_top(i, q[0], q[1] + e) - self.foam_top(i, q[0], q[1] - e)) / (2.0 * e);
        Some(Hit {
            t: hi,
            point: q,
            normal: unit([-gx, -gy, 1.0]).unwrap_or([0.0, 0.0, 1.0]),
            kind: HitKind::Foam(i),
            reflective: false,
        })
    }

    /// Signed distance to the table block (1 m thick, holes cut out of it), m.
    fn sdf_table(&self, p: V3) -> f64 {
        let t = &self.table;
        let block = sdf_box(
            [p[0] - t.centre[0], p[1] - t.centre[1], p[2] - (t.z - 0.5)],
            [t.size[0] / 2.0, t.size[1] / 2.0, 0.5],
        );
        let mut s = block;
        for h in &self.holes {
            let s2 = h.footprint.sdf([p[0] - h.centre[0], p[1] - h.centre[1]]);
            // The hole's prism: over its footprint, from its bottom up (bottomless: all of z).
            let prism = match h.depth_m {
                Some(dep) => {
                    let dz = t.z - dep - p[2];
                    s2.max(dz).min(0.0) + s2.max(0.0).hypot(dz.max(0.0))
                }
                None => s2,
            };
            s = s.max(-prism);
        }
        s
    }

    fn sdf_part(&self, part: Part, p: V3) -> f64 {
        match part {
            Part::Table => self.sdf_table(p),
            Part::Solid(i) => self.solids[i].sdf(p),
            Part::Foam(i) => {
                let (c, h) = self.foam_box(i);
                sdf_box(sub(p, c), h)
            }
        }
    }

    /// The spherical tip (centre `tip`, radius `tip_radius_m`) against the scene: the contact
    /// with the primitive pushing hardest, or `None` out of contact (or on bad input).
    pub fn contact(&self, tip: [f64; 3], tip_radius_m: f64) -> Option<Contact> {
        if !finite(tip) || tip_radius_m.is_nan() || tip_radius_m < 0.0 {
            return None;
        }
        let parts = std::iter::once(Part::Table)
            .chain((0..self.solids.len()).map(Part::Solid))
            .chain((0..self.foams.len()).map(Part::Foam));
        let mut best: Option<(f64, Contact)> = None;
        for part in parts {
            let s = self.sdf_part(part, tip);
            let depth = tip_radius_m - s;
            if depth.is_nan() || depth <= 0.0 {
                continue;
            }
            let e = 1e-6;
            let g: V3 = core::array::from_fn(|k| {
                let mut a = tip;
                let mut b = tip;
                a[k] += e;
                b[k] -= e;
                (self.sdf_part(part, a) - self.sdf_part(part, b)) / (2.0 * e)
            });
            let normal = unit(g).unwrap_or([0.0, 0.0, 1.0]);
            let (stiffness, foam) = match part {
                Part::Foam(i) => match self.foams[i].mechanics() {
                    Some(m) => (m.tip_stiffness_npm(tip_radius_m, depth), Some(i)),
                    None => (RIGID_STIFFNESS_NPM, Some(i)),
                },
                _ => (RIGID_STIFFNESS_NPM, None),
            };
            let c = Contact {
                depth_m: depth,
                normal,
                stiffness_npm: stiffness,
                point: sub(tip, scale(normal, s)),
                foam,
            };
            let force = stiffness * depth;
            if best.is_none_or(|(f, _)| force > f) {
                best = Some((force, c));
            }
        }
        best.map(|(_, c)| c)
    }

    /// The scene with a dent of `depth_m` pushed at `point` into the foam under it by a tip of
    /// radius `tip_radius_m` (the camera's view while the tip pushes). No foam there, a rigid
    /// one or a depth ≤ 0: the scene unchanged.
    pub fn with_indent(&self, point: [f64; 3], depth_m: f64, tip_radius_m: f64) -> Scene {
        let mut s = self.clone();
        if !(finite(point) && depth_m > 0.0 && depth_m.is_finite()) {
            return s;
        }
        if let Some(i) = self.foam_at(point[0], point[1])
            && self.foams[i].mechanics().is_some()
        {
            s.dents.push(Dent {
                foam: i,
                centre: [point[0], point[1]],
                depth_m: depth_m.min(self.foams[i].thickness_m),
                contact_radius_m: FoamMechanics::contact_radius_m(tip_radius_m, depth_m),
            });
        }
        s
    }

    /// The scene with the dent of a tip contact (its point and depth).
    pub fn with_contact_indent(&self, c: &Contact, tip_radius_m: f64) -> Scene {
        self.with_indent(c.point, c.depth_m, tip_radius_m)
    }
}

/// The scene as the arm's tool tip (a sphere) touches it.
#[derive(Debug, Clone)]
pub struct SceneContact {
    /// The scene.
    pub scene: Scene,
    /// The tip's radius, m.
    pub tip_radius_m: f64,
}

impl crate::arm::ContactModel for SceneContact {
    fn contact(&self, tip: [f64; 3]) -> Option<Contact> {
        self.scene.contact(tip, self.tip_radius_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene() -> Scene {
        let mut s = Scene::new([0.0, -0.5], [0.7, 0.6], 0.15);
        s.add_hole([-0.2, -0.5], Footprint::Disc { radius: 0.04 }, Some(0.06));
        s.add_hole(
            [0.2, -0.5],
            Footprint::Rect {
                half: [0.04, 0.03],
                yaw_rad: 0.3,
            },
            None,
        );
        s.add_box([0.0, -0.35], [0.1, 0.1, 0.12], 0.2);
        s
    }

    const DOWN: [f64; 3] = [0.0, 0.0, -1.0];

    #[test]
    fn ray_down_hits_table_box_and_hole_bottom() {
        let s = scene();
        let h = s.raycast([0.1, -0.6, 1.0], DOWN).expect("table");
        assert_eq!(h.kind, HitKind::Table);
        assert!((h.point[2] - 0.15).abs() < 1e-12 && (h.t - 0.85).abs() < 1e-12);
        let h = s.raycast([0.0, -0.35, 1.0], DOWN).expect("box");
        assert_eq!(h.kind, HitKind::Solid(0));
        assert!((h.point[2] - 0.27).abs() < 1e-12);
        assert_eq!(h.normal, [0.0, 0.0, 1.0]);
        let h = s.raycast([-0.2, -0.5, 1.0], DOWN).expect("bottom");
        assert_eq!(h.kind, HitKind::HoleBottom(0));
        assert!((h.point[2] - 0.09).abs() < 1e-12);
        // The bottomless hole: nothing.
        assert!(s.raycast([0.2, -0.5, 1.0], DOWN).is_none());
        // Off the table: nothing.
        assert!(s.raycast([0.5, -0.5, 1.0], DOWN).is_none());
        assert!(s.raycast([0.0, -0.5, 1.0], [0.0; 3]).is_none());
        assert!(s.raycast([f64::NAN, -0.5, 1.0], DOWN).is_none());
    }

    #[test]
    fn slanted_ray_into_a_hole_hits_its_wall() {
        let s = scene();
        // Into the disc hole at its centre, slanted towards +x: the wall at x = -0.16.
        let o = [-1.2, -0.5, 1.15];
        let d = [1.0, 0.0, -1.0];
        let h = s.raycast(o, d).expect("wall");
        assert_eq!(h.kind, HitKind::HoleWall(0));
        assert!((h.point[0] - -0.16).abs() < 1e-9, "{:?}", h.point);
        assert!(h.point[2] < 0.15 && h.point[2] > 0.09);
        assert!((h.normal[0] + 1.0).abs() < 1e-9);
    }

    #[test]
    fn height_field() {
        let mut s = scene();
        s.add_ball([0.1, -0.7], 0.03);
        assert_eq!(s.height_at(0.1, -0.6), Some(0.15));
        assert!((s.height_at(0.0, -0.35).expect("box") - 0.27).abs() < 1e-12);
        assert!((s.height_at(-0.2, -0.5).expect("bottom") - 0.09).abs() < 1e-12);
        assert_eq!(s.height_at(0.2, -0.5), None);
        assert!((s.height_at(0.1, -0.7).expect("ball") - 0.21).abs() < 1e-12);
        assert_eq!(s.height_at(2.0, 0.0), None);
    }

    #[test]
    fn open_box_is_open_on_its_side() {
        let mut s = Scene::new([0.0, -0.5], [0.7, 0.6], 0.15);
        let ids = s.add_open_box([0.0, -0.5], [0.12, 0.12, 0.12], 0.0, OpenSide::PlusY, 0.01);
        assert_eq!(ids.len(), 5);
        // A horizontal ray into the open side at mid-height meets the inside of the far wall.
        let h = s
            .raycast([0.0, 0.0, 0.21], [0.0, -1.0, 0.0])
            .expect("inside");
        assert!((h.point[1] - (-0.56 + 0.01)).abs() < 1e-9, "{:?}", h.point);
        // From the closed side it meets the outside of the -y wall.
        let h = s
            .raycast([0.0, -1.0, 0.21], [0.0, 1.0, 0.0])
            .expect("outside");
        assert!((h.point[1] - -0.56).abs() < 1e-9);
        // The top is there: straight down hits it.
        let h = s.raycast([0.0, -0.5, 1.0], DOWN).expect("top");
        assert!((h.point[2] - 0.27).abs() < 1e-9);
    }

    #[test]
    fn tip_contacts() {
        let s = scene();
        let r = OPTOFORCE_TIP_RADIUS_M;
        // Above the table: none; 2 mm in: 2 mm deep, normal up, rigid.
        assert!(s.contact([0.1, -0.6, 0.15 + r + 1e-4], r).is_none());
        let c = s
            .contact([0.1, -0.6, 0.15 + r - 0.002], r)
            .expect("contact");
        assert!((c.depth_m - 0.002).abs() < 1e-9);
        assert!((c.normal[2] - 1.0).abs() < 1e-6);
        assert_eq!(c.stiffness_npm, RIGID_STIFFNESS_NPM);
        assert!((c.point[2] - 0.15).abs() < 1e-9);
        // Over the bottomless hole's middle, below the table: nothing.
        assert!(s.contact([0.2, -0.5, 0.10], r).is_none());
        // In the disc hole against its wall: the normal points into the hole (+x here).
        let c = s.contact([-0.24 + r - 0.001, -0.5, 0.12], r).expect("wall");
        assert!(
            (c.depth_m - 0.001).abs() < 1e-6 && c.normal[0] > 0.99,
            "{c:?}"
        );
        // On its bottom.
        let c = s
            .contact([-0.2, -0.5, 0.09 + r - 0.001], r)
            .expect("bottom");
        assert!((c.depth_m - 0.001).abs() < 1e-6 && c.normal[2] > 0.99);
        // On the box top.
        let c = s.contact([0.0, -0.35, 0.27 + r - 0.001], r).expect("box");
        assert!((c.depth_m - 0.001).abs() < 1e-6 && c.normal[2] > 0.99);
        assert!(s.contact([f64::NAN, 0.0, 0.0], r).is_none());
    }

    #[test]
    fn foam_contact_and_dent() {
        let mut s = Scene::new([0.0, -0.5], [0.8, 0.6], 0.15);
        let soft = s.add_foam([-0.15, -0.5], [0.3, 0.4], 0.05, Hardness::Newtons(60.0));
        let hard = s.add_foam([0.15, -0.5], [0.3, 0.4], 0.05, Hardness::Newtons(150.0));
        let r = OPTOFORCE_TIP_RADIUS_M;
        let top = 0.2;
        let cs = s.contact([-0.15, -0.5, top + r - 0.01], r).expect("soft");
        let ch = s.contact([0.15, -0.5, top + r - 0.01], r).expect("hard");
        assert_eq!((cs.foam, ch.foam), (Some(soft), Some(hard)));
        assert!(cs.stiffness_npm < ch.stiffness_npm);
        assert!(cs.stiffness_npm < RIGID_STIFFNESS_NPM / 10.0);
        // The dent: its depth at its centre, 0 far away, seen by a ray.
        let d = s.with_indent(cs.point, 0.01, r);
        assert_eq!(d.dents.len(), 1);
        assert!((d.height_at(-0.15, -0.5).expect("dent") - (top - 0.01)).abs() < 1e-9);
        assert!((d.height_at(-0.15, -0.35).expect("far") - top).abs() < 1e-4);
        let h = d
            .raycast([-0.15, -0.9, 0.6], [0.0, 0.4, -0.4 + 1e-9])
            .expect("ray");
        // The slanted ray aimed at the dent's centre on the flat top passes over the centre
        // and meets the dent's far slope.
        assert!(h.point[2] < top && h.point[2] > top - 0.01, "{:?}", h.point);
        assert!(h.point[1] > -0.5, "{:?}", h.point);
        assert!(
            h.normal[1] < 0.0,
            "the slope faces the camera: {:?}",
            h.normal
        );
        let h = d.raycast([-0.15, -0.5, 1.0], DOWN).expect("down");
        assert!((h.point[2] - (top - 0.01)).abs() < 1e-6);
        // No dent on a rigid slab or off the foams.
        let mut r2 = s.clone();
        r2.foams[hard].hardness = Hardness::Rigid;
        assert!(r2.with_indent([0.15, -0.5, top], 0.01, r).dents.is_empty());
        assert!(s.with_indent([0.39, -0.5, 0.15], 0.01, r).dents.is_empty());
    }
}
