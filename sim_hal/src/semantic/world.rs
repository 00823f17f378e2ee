//! Generation of the district: streets on a grid with randomised block sizes, buildings on lots,
//! hedges and fences on block edges, parked cars, street trees, poles and signs.

use nalgebra::Point3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::SemanticClass;
use super::layout::StreetGrid;
use super::solid::Solid;

/// Parameters of a generated district. All sizes in metres; densities per 100 m of street side.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldConfig {
    /// Blocks along x.
    pub blocks_x: usize,
    /// Blocks along y.
    pub blocks_y: usize,
    /// Block side (between the street edges) drawn uniformly from this range.
    pub block_size_m: [f64; 2],
    /// Carriageway width.
    pub street_width_m: f64,
    /// Pavement width on each side.
    pub sidewalk_width_m: f64,
    /// Building height drawn uniformly from this range.
    pub building_height_m: [f64; 2],
    /// Parked cars per 100 m of street side.
    pub cars_per_100m: f64,
    /// Street trees per 100 m of pavement.
    pub trees_per_100m: f64,
    /// Lamp poles and signs per 100 m of pavement.
    pub poles_per_100m: f64,
    /// Probability that a block side gets a hedge.
    pub hedge_probability: f64,
    /// Probability that a block side gets a fence.
    pub fence_probability: f64,
}

impl Default for WorldConfig {
    /// A 4×4-block district of about 300 m × 300 m; our choice, a town centre in the spirit of
    /// SYNTHIA's sequence 4 and the Airsim village of annex G.
    fn default() -> Self {
        Self {
            blocks_x: 4,
            blocks_y: 4,
            block_size_m: [40.0, 80.0],
            street_width_m: 12.0,
            sidewalk_width_m: 3.0,
            building_height_m: [6.0, 30.0],
            cars_per_100m: 5.0,
            trees_per_100m: 4.0,
            poles_per_100m: 3.0,
            hedge_probability: 0.4,
            fence_probability: 0.3,
        }
    }
}

/// One object of the world.
#[derive(Debug, Clone, PartialEq)]
pub struct Instance {
    /// Instance id, unique, ≥ 1 (0 is the ground's "stuff").
    pub id: u32,
    /// Its class.
    pub class: SemanticClass,
    /// Its solids (a tree is a trunk and a crown, a sign a pole and a plate).
    pub solids: Vec<Solid>,
}

impl Instance {
    /// Centre of the bounds of its solids.
    pub fn centre(&self) -> Point3<f64> {
        let (lo, hi) = self.bounds();
        Point3::new(
            (lo[0] + hi[0]) / 2.0,
            (lo[1] + hi[1]) / 2.0,
            (lo[2] + hi[2]) / 2.0,
        )
    }

    /// Axis-aligned bounds of all its solids.
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for s in &self.solids {
            let (a, b) = s.bounds();
            for k in 0..3 {
                lo[k] = lo[k].min(a[k]);
                hi[k] = hi[k].max(b[k]);
            }
        }
        (lo, hi)
    }
}

/// A generated district: its street grid and its instances.
#[derive(Debug, Clone, PartialEq)]
pub struct SemanticWorld {
    pub(crate) grid: StreetGrid,
    instances: Vec<Instance>,
}

impl SemanticWorld {
    /// Generates a district; the same seed and config give the same world.
    pub fn generate(seed: u64, config: &WorldConfig) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let grid = street_grid(&mut rng, config);
        let mut b = Builder {
            instances: Vec::new(),
        };
        for block in grid.blocks() {
            lots(&mut rng, config, block, &mut b);
            edges(&mut rng, config, block, &mut b);
        }
        street_furniture(&mut rng, config, &grid, &mut b);
        Self {
            grid,
            instances: b.instances,
        }
    }

    /// All instances; `instances()[i].id == i + 1`.
    pub fn instances(&self) -> &[Instance] {
        &self.instances
    }

    /// The instance with this id (0, the ground, has none).
    pub fn instance(&self, id: u32) -> Option<&Instance> {
        self.instances.get((id as usize).checked_sub(1)?)
    }

    /// x of the streets that run along y, metres.
    pub fn streets_x(&self) -> &[f64] {
        &self.grid.xs
    }

    /// y of the streets that run along x, metres.
    pub fn streets_y(&self) -> &[f64] {
        &self.grid.ys
    }

    /// Class of the ground at (x, y).
    pub fn ground_class(&self, x: f64, y: f64) -> SemanticClass {
        self.grid.ground_class(x, y)
    }
}

struct Builder {
    instances: Vec<Instance>,
}

impl Builder {
    fn push(&mut self, class: SemanticClass, solids: Vec<Solid>) {
        let id = self.instances.len() as u32 + 1;
        self.instances.push(Instance { id, class, solids });
    }
}

fn uniform(rng: &mut ChaCha8Rng, range: [f64; 2]) -> f64 {
    if range[1] > range[0] {
        rng.random_range(range[0]..range[1])
    } else {
        range[0]
    }
}

fn street_grid(rng: &mut ChaCha8Rng, c: &WorldConfig) -> StreetGrid {
    let pitch = c.street_width_m + 2.0 * c.sidewalk_width_m;
    let mut lines = |n: usize| {
        let mut v = vec![0.0];
        for _ in 0..n {
            let last = v.last().copied().unwrap_or(0.0);
            v.push(last + pitch + uniform(rng, c.block_size_m));
        }
        v
    };
    let xs = lines(c.blocks_x);
    let ys = lines(c.blocks_y);
    StreetGrid {
        xs,
        ys,
        street_width: c.street_width_m,
        sidewalk_width: c.sidewalk_width_m,
    }
}

/// Buildings: the block split into 1-3 lots each way, a building on most lots with a random
/// setback (a yard of terrain around it).
fn lots(rng: &mut ChaCha8Rng, c: &WorldConfig, block: [f64; 4], b: &mut Builder) {
    let [x0, y0, x1, y1] = block;
    let nx = rng.random_range(1..=3usize);
    let ny = rng.random_range(1..=2usize);
    let (wx, wy) = ((x1 - x0) / nx as f64, (y1 - y0) / ny as f64);
    for i in 0..nx {
        for j in 0..ny {
            if rng.random::<f64>() < 0.15 {
                continue; // an empty lot: a yard
            }
            let lx = x0 + i as f64 * wx;
            let ly = y0 + j as f64 * wy;
            let sx = [rng.random_range(1.5..5.0), rng.random_range(1.5..5.0)];
            let sy = [rng.random_range(1.5..5.0), rng.random_range(1.5..5.0)];
            let (bx0, bx1) = (lx + sx[0], lx + wx - sx[1]);
            let (by0, by1) = (ly + sy[0], ly + wy - sy[1]);
            if bx1 - bx0 < 6.0 || by1 - by0 < 6.0 {
                continue;
            }
            let h = uniform(rng, c.building_height_m);
            b.push(
                SemanticClass::Building,
                vec![Solid::Box {
                    min: [bx0, by0, 0.0],
                    max: [bx1, by1, h],
                }],
            );
        }
    }
}

/// Hedges and fences along some of the block's four sides, just inside the pavement.
fn edges(rng: &mut ChaCha8Rng, c: &WorldConfig, block: [f64; 4], b: &mut Builder) {
    let [x0, y0, x1, y1] = block;
    // (start, end) of each side; the solid lies on the block side of the line.
    let sides = [
        ([x0, y0], [x1, y0]),
        ([x1, y0], [x1, y1]),
        ([x0, y1], [x1, y1]),
        ([x0, y0], [x0, y1]),
    ];
    for (k, (p, q)) in sides.into_iter().enumerate() {
        let roll: f64 = rng.random();
        let (class, thick, height) = if roll < c.hedge_probability {
            (SemanticClass::Hedge, 1.5, 1.6)
        } else if roll < c.hedge_probability + c.fence_probability {
            (SemanticClass::Fence, 0.4, 2.0)
        } else {
            continue;
        };
        // A stretch of 40-90 % of the side, somewhere along it.
        let len_frac = rng.random_range(0.4..0.9);
        let start = rng.random_range(0.0..(1.0 - len_frac));
        let a = [p[0] + (q[0] - p[0]) * start, p[1] + (q[1] - p[1]) * start];
        let e = [
            p[0] + (q[0] - p[0]) * (start + len_frac),
            p[1] + (q[1] - p[1]) * (start + len_frac),
        ];
        let (min, max) = match k {
            0 => ([a[0], a[1], 0.0], [e[0], a[1] + thick, height]),
            1 => ([a[0] - thick, a[1], 0.0], [a[0], e[1], height]),
            2 => ([a[0], a[1] - thick, 0.0], [e[0], a[1], height]),
            _ => ([a[0], a[1], 0.0], [a[0] + thick, e[1], height]),
        };
        b.push(class, vec![Solid::Box { min, max }]);
    }
}

/// Parked cars at the kerbs, trees, lamp poles and signs on the pavements, along every street
/// segment between intersections.
fn street_furniture(rng: &mut ChaCha8Rng, c: &WorldConfig, g: &StreetGrid, b: &mut Builder) {
    let half = c.street_width_m / 2.0;
    let clear = half + c.sidewalk_width_m; // keep intersections free
    // Segments: (fixed coordinate, along from, along to, runs along x?)
    let mut segments = Vec::new();
    for &y in &g.ys {
        for w in g.xs.windows(2) {
            segments.push((y, w[0] + clear, w[1] - clear, true));
        }
    }
    for &x in &g.xs {
        for w in g.ys.windows(2) {
            segments.push((x, w[0] + clear, w[1] - clear, false));
        }
    }
    // A point (along, across) of a segment in world x, y.
    let at = |along_x: bool, fixed: f64, s: f64, off: f64| {
        if along_x {
            [s, fixed + off]
        } else {
            [fixed + off, s]
        }
    };
    for (fixed, s0, s1, along_x) in segments {
        let len = s1 - s0;
        for side in [-1.0, 1.0] {
            // Cars in the parking lane, 1.2 m from the kerb.
            let n = poisson_like(rng, len * c.cars_per_100m / 100.0);
            for _ in 0..n {
                let s = rng.random_range(s0 + 3.0..s1 - 3.0);
                let [cx, cy] = at(along_x, fixed, s, side * (half - 1.2));
                let (hx, hy) = if along_x { (2.2, 0.9) } else { (0.9, 2.2) };
                b.push(
                    SemanticClass::Car,
                    vec![Solid::Box {
                        min: [cx - hx, cy - hy, 0.0],
                        max: [cx + hx, cy + hy, 1.5],
                    }],
                );
            }
            let pavement = side * (half + 0.8);
            let n = poisson_like(rng, len * c.trees_per_100m / 100.0);
            for _ in 0..n {
                let s = rng.random_range(s0..s1);
                let [tx, ty] = at(along_x, fixed, s, pavement);
                let r = rng.random_range(1.8..3.0);
                let top = rng.random_range(6.0..10.0);
                b.push(
                    SemanticClass::Tree,
                    vec![
                        Solid::Cylinder {
                            centre: [tx, ty],
                            radius: 0.25,
                            z: [0.0, 2.5],
                        },
                        Solid::Cylinder {
                            centre: [tx, ty],
                            radius: r,
                            z: [2.5, top],
                        },
                    ],
                );
            }
            let n = poisson_like(rng, len * c.poles_per_100m / 100.0);
            for _ in 0..n {
                let s = rng.random_range(s0..s1);
                let [px, py] = at(along_x, fixed, s, pavement);
                if rng.random::<f64>() < 0.5 {
                    b.push(
                        SemanticClass::Pole,
                        vec![Solid::Cylinder {
                            centre: [px, py],
                            radius: 0.15,
                            z: [0.0, 7.0],
                        }],
                    );
                } else {
                    b.push(
                        SemanticClass::Sign,
                        vec![
                            Solid::Cylinder {
                                centre: [px, py],
                                radius: 0.05,
                                z: [0.0, 2.2],
                            },
                            Solid::Box {
                                min: [px - 0.35, py - 0.35, 2.2],
                                max: [px + 0.35, py + 0.35, 2.9],
                            },
                        ],
                    );
                }
            }
        }
    }
}

/// A count with the given mean: the integer part plus one with the fractional probability
/// (enough variety for a district; not a Poisson law).
fn poisson_like(rng: &mut ChaCha8Rng, mean: f64) -> usize {
    let base = mean.floor();
    let extra = usize::from(rng.random::<f64>() < mean - base);
    // Vary the count by ±1 around the mean so that segments differ.
    let jitter = rng.random_range(0..3usize);
    (base as usize + extra + jitter).saturating_sub(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn generation_is_seeded_and_varied() {
        let cfg = WorldConfig::default();
        let a = SemanticWorld::generate(1, &cfg);
        assert_eq!(a, SemanticWorld::generate(1, &cfg));
        assert_ne!(a, SemanticWorld::generate(2, &cfg));
        for class in [
            SemanticClass::Building,
            SemanticClass::Car,
            SemanticClass::Tree,
            SemanticClass::Hedge,
            SemanticClass::Fence,
            SemanticClass::Pole,
            SemanticClass::Sign,
        ] {
            assert!(
                a.instances().iter().any(|i| i.class == class),
                "no {class:?} in the district"
            );
        }
        for (k, i) in a.instances().iter().enumerate() {
            assert_eq!(i.id as usize, k + 1);
            assert_eq!(a.instance(i.id), Some(i));
        }
    }

    #[test]
    fn buildings_stand_off_the_streets() {
        let w = SemanticWorld::generate(5, &WorldConfig::default());
        for b in w
            .instances()
            .iter()
            .filter(|i| i.class == SemanticClass::Building)
        {
            let (lo, hi) = b.bounds();
            for (x, y) in [
                (lo[0], lo[1]),
                (hi[0], hi[1]),
                (lo[0], hi[1]),
                (hi[0], lo[1]),
            ] {
                assert_eq!(w.ground_class(x, y), SemanticClass::Terrain, "{b:?}");
            }
        }
    }
}
