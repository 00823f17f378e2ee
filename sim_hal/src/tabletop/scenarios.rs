//! The seeded table-top scenarios and their truth: annex D table I (reflective shapes and
//! holes, §V-B.1), annex D table II (occluded areas, §V-B.2) and annex E table I (homogeneous
//! and heterogeneous foams, §IV-B).
//!
//! Every range below was fixed before any algorithm ran on these scenes (and is not to be
//! tuned after); all are our choices unless said otherwise. The table is centred at (0, −0.5)
//! in the arm's base frame, its top at `table_z`. A region is reachable when its outline lies
//! within [`REACH_M`] (horizontally) of the arm's base.
//!
//! - Table I (0.7 × 0.6 m table, annex D): two regions, one left (x ∈ [−0.20, −0.10]) and one
//!   right (x ∈ [0.10, 0.20]), y ∈ [−0.60, −0.40] each; which of the case's two shapes goes
//!   left is a coin flip. Shapes: S1 a square of side 7–9 cm turned ±0.3 rad; S2 a disc of
//!   8–11 cm diameter; S3 a rectangle of 10–12 × 6–7 cm turned ±0.5 rad. RSk is a reflective
//!   patch of shape Sk (truth: Flat), Hk a hole of shape Sk 4–10 cm deep (truth: Hole).
//! - Table II (same table): a cube of side 10–14 cm, axis-aligned, its centre at
//!   x ∈ [−0.05, 0.05], y ∈ [−0.60, −0.52], seen by the annex-D camera from −y; the occluded
//!   region is the box's shadow on the table behind it (+y), from its rear face to where the
//!   camera's ray over its top rear edge meets the table, as wide as the box. Case 2 hides a
//!   ball of radius 2–3 cm, 0.5–1.5 cm behind the box, ±1 cm across from its centre; case 3's
//!   box is open on its +y side (away from the camera), walls 1 cm.
//! - Annex E table I: foams covering 60 × 40 cm (on a 0.8 × 0.6 m table), all of one thickness
//!   4–6 cm; one slab, or two slabs split at x ∈ [−0.05, 0.05], or three split at
//!   x ∈ −0.10 ± 0.03 and 0.10 ± 0.03, their order along x shuffled; each foam's hardness the
//!   nominal ±10 % (the seed's), "rigid" a rigid board of the same thickness.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use super::camera::{CameraPose, CropBox};
use super::scene::{Footprint, Hardness, OpenSide, Scene};

/// The workspace's centre in the arm's base frame, m (config/robots/arm.toml's tool home is
/// over it).
pub const WORKSPACE_CENTRE: [f64; 2] = [0.0, -0.5];
/// The table top's default height in the base frame, m (config/missions/arm_touch.toml).
pub const DEFAULT_TABLE_Z: f64 = 0.15;
/// Annex D's table (its VRS is 0.7 × 0.6 m), m.
pub const TABLE_D_SIZE: [f64; 2] = [0.7, 0.6];
/// Annex E's foam-covered surface, m.
pub const FOAM_SURFACE_SIZE: [f64; 2] = [0.6, 0.4];
/// The table under annex E's foams (our choice), m.
pub const TABLE_E_SIZE: [f64; 2] = [0.8, 0.6];
/// Horizontal reach of the tool tip from the base, m (a Jaco2 reaches 0.9 m; pointing down
/// with the tool, 0.8 m: our choice).
pub const REACH_M: f64 = 0.8;

/// A region's terrain class (annex D tables I and II: hole / flat / object).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum TerrainLabel {
    /// A hole.
    Hole,
    /// Flat table (a reflective patch is flat).
    Flat,
    /// An object on the table.
    Object,
}

/// A region of interest and its truth.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Region {
    /// The table's name for it ("RS1", "H2", "box", "behind").
    pub name: String,
    /// Centre, m.
    pub centre: [f64; 2],
    /// Its outline about the centre.
    pub footprint: Footprint,
    /// Half sizes of its axis-aligned bounding rectangle, m.
    pub half_extent: [f64; 2],
    /// Its class.
    pub label: TerrainLabel,
}

/// A surface-exploration scenario (annex D).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExploreScenario {
    /// Annex D's table: 1 or 2.
    pub table: u8,
    /// The case (row of the table).
    pub case: u8,
    /// The seed.
    pub seed: u64,
    /// The world.
    pub scene: Scene,
    /// The two regions, in the table's column order.
    pub regions: Vec<Region>,
}

/// A foam region's truth (annex E).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FoamRegion {
    /// Its slab in [`Scene::foams`].
    pub foam: usize,
    /// Centre, m.
    pub centre: [f64; 2],
    /// Half sizes, m.
    pub half: [f64; 2],
    /// Table I's hardness, N (`None`: rigid).
    pub nominal_hardness_n: Option<f64>,
    /// This seed's, N (`None`: rigid).
    pub hardness_n: Option<f64>,
}

/// A deformability scenario (annex E table I).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeformScenario {
    /// The case (row of the table).
    pub case: u8,
    /// The seed.
    pub seed: u64,
    /// The world.
    pub scene: Scene,
    /// The foams, along +x.
    pub regions: Vec<FoamRegion>,
    /// How many distinct regions (table I's β-regions: 1, 1, 2, 2, 2, 3).
    pub distinct_regions: usize,
}

/// A case that is not in the table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NoSuchCase(pub u8);

impl std::fmt::Display for NoSuchCase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "no such case: {}", self.0)
    }
}

impl std::error::Error for NoSuchCase {}

fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.random::<f64>()
}

/// Shape k (1..=3) of table I.
fn shape(rng: &mut ChaCha8Rng, k: u8) -> Footprint {
    match k {
        1 => {
            let s = uniform(rng, 0.07, 0.09) / 2.0;
            Footprint::Rect {
                half: [s, s],
                yaw_rad: uniform(rng, -0.3, 0.3),
            }
        }
        2 => Footprint::Disc {
            radius: uniform(rng, 0.08, 0.11) / 2.0,
        },
        _ => Footprint::Rect {
            half: [
                uniform(rng, 0.10, 0.12) / 2.0,
                uniform(rng, 0.06, 0.07) / 2.0,
            ],
            yaw_rad: uniform(rng, -0.5, 0.5),
        },
    }
}

/// Annex D's camera on a scenario's scene: 60 cm above the workspace centre, 35°.
pub fn annex_d_camera(table_z: f64) -> Option<CameraPose> {
    CameraPose::annex_d([WORKSPACE_CENTRE[0], WORKSPACE_CENTRE[1], table_z])
}

/// Annex E's camera: 80 cm above, 45°.
pub fn annex_e_camera(table_z: f64) -> Option<CameraPose> {
    CameraPose::annex_e([WORKSPACE_CENTRE[0], WORKSPACE_CENTRE[1], table_z])
}

/// Annex D table I, case 1..=5: (RS1, H1), (RS2, H2), (RS3, H3), (RS1, RS2), (H1, H2).
pub fn explore_table1(case: u8, seed: u64) -> Result<ExploreScenario, NoSuchCase> {
    explore_table1_at(case, seed, DEFAULT_TABLE_Z)
}

/// As [`explore_table1`], the table top at `table_z` (base frame, m).
pub fn explore_table1_at(case: u8, seed: u64, table_z: f64) -> Result<ExploreScenario, NoSuchCase> {
    // (is a hole, shape) of the first and the second region.
    let pair = match case {
        1 => [(false, 1), (true, 1)],
        2 => [(false, 2), (true, 2)],
        3 => [(false, 3), (true, 3)],
        4 => [(false, 1), (false, 2)],
        5 => [(true, 1), (true, 2)],
        _ => return Err(NoSuchCase(case)),
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xD1_0000 ^ u64::from(case) << 32);
    let mut scene = Scene::new(WORKSPACE_CENTRE, TABLE_D_SIZE, table_z);
    let first_left = rng.random::<bool>();
    let mut regions = Vec::new();
    for (k, (hole, s)) in pair.into_iter().enumerate() {
        let left = (k == 0) == first_left;
        let x = uniform(&mut rng, 0.10, 0.20) * if left { -1.0 } else { 1.0 };
        let centre = [x, uniform(&mut rng, -0.60, -0.40)];
        let footprint = shape(&mut rng, s);
        let depth = uniform(&mut rng, 0.04, 0.10);
        let (name, label) = if hole {
            scene.add_hole(centre, footprint, Some(depth));
            (format!("H{s}"), TerrainLabel::Hole)
        } else {
            scene.add_reflective(centre, footprint);
            (format!("RS{s}"), TerrainLabel::Flat)
        };
        regions.push(Region {
            name,
            centre,
            footprint,
            half_extent: footprint.bounding_half(),
            label,
        });
    }
    Ok(ExploreScenario {
        table: 1,
        case,
        seed,
        scene,
        regions,
    })
}

/// Annex D table II, case 1..=3: a full box; a box hiding a ball; an empty box open away from
/// the camera. Regions: the box (Object) and the area it occludes (Flat, Object, Flat).
pub fn explore_table2(case: u8, seed: u64) -> Result<ExploreScenario, NoSuchCase> {
    explore_table2_at(case, seed, DEFAULT_TABLE_Z)
}

/// As [`explore_table2`], the table top at `table_z` (base frame, m).
pub fn explore_table2_at(case: u8, seed: u64, table_z: f64) -> Result<ExploreScenario, NoSuchCase> {
    if !(1..=3).contains(&case) {
        return Err(NoSuchCase(case));
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xD2_0000 ^ u64::from(case) << 32);
    let mut scene = Scene::new(WORKSPACE_CENTRE, TABLE_D_SIZE, table_z);
    let side = uniform(&mut rng, 0.10, 0.14);
    let h = side / 2.0;
    let centre = [
        uniform(&mut rng, -0.05, 0.05),
        uniform(&mut rng, -0.60, -0.52),
    ];
    if case == 3 {
        scene.add_open_box(centre, [side; 3], 0.0, OpenSide::PlusY, 0.01);
    } else {
        scene.add_box(centre, [side; 3], 0.0);
    }
    // The shadow behind the box: the camera's ray over the top rear edge meets the table at
    // y_far (the camera looks along +y from x = 0).
    let rear = centre[1] + h;
    let far = match annex_d_camera(table_z) {
        Some(cam) => {
            let [_, cy, cz] = cam.position;
            let top = table_z + side;
            cy + (rear - cy) * (cz - table_z) / (cz - top).max(1e-3)
        }
        None => rear + side,
    };
    // A tall box's shadow may run off the table: the region stops 1 cm short of its edge.
    let far = far.min(scene.table.centre[1] + scene.table.size[1] / 2.0 - 0.01);
    if case == 2 {
        let r = uniform(&mut rng, 0.02, 0.03);
        let gap = uniform(&mut rng, 0.005, 0.015);
        scene.add_ball(
            [centre[0] + uniform(&mut rng, -0.01, 0.01), rear + gap + r],
            r,
        );
    }
    let boxed = Footprint::Rect {
        half: [h, h],
        yaw_rad: 0.0,
    };
    let behind_half = [h, ((far - rear) / 2.0).max(0.0)];
    let behind = Footprint::Rect {
        half: behind_half,
        yaw_rad: 0.0,
    };
    let regions = vec![
        Region {
            name: "box".into(),
            centre,
            footprint: boxed,
            half_extent: [h, h],
            label: TerrainLabel::Object,
        },
        Region {
            name: "behind".into(),
            centre: [centre[0], rear + behind_half[1]],
            footprint: behind,
            half_extent: behind_half,
            label: if case == 2 {
                TerrainLabel::Object
            } else {
                TerrainLabel::Flat
            },
        },
    ];
    Ok(ExploreScenario {
        table: 2,
        case,
        seed,
        scene,
        regions,
    })
}

/// Annex E table I, case 1..=6: homogeneous 60; homogeneous 110; 60/150; 110/150;
/// 150/rigid; 60/110/rigid (hardness in N).
pub fn deform_table1(case: u8, seed: u64) -> Result<DeformScenario, NoSuchCase> {
    deform_table1_at(case, seed, DEFAULT_TABLE_Z)
}

/// As [`deform_table1`], the table top at `table_z` (base frame, m).
pub fn deform_table1_at(case: u8, seed: u64, table_z: f64) -> Result<DeformScenario, NoSuchCase> {
    let list: &[Option<f64>] = match case {
        1 => &[Some(60.0)],
        2 => &[Some(110.0)],
        3 => &[Some(60.0), Some(150.0)],
        4 => &[Some(110.0), Some(150.0)],
        5 => &[Some(150.0), None],
        6 => &[Some(60.0), Some(110.0), None],
        _ => return Err(NoSuchCase(case)),
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xE1_0000 ^ u64::from(case) << 32);
    let mut scene = Scene::new(WORKSPACE_CENTRE, TABLE_E_SIZE, table_z);
    let thickness = uniform(&mut rng, 0.04, 0.06);
    let x0 = WORKSPACE_CENTRE[0] - FOAM_SURFACE_SIZE[0] / 2.0;
    let x1 = WORKSPACE_CENTRE[0] + FOAM_SURFACE_SIZE[0] / 2.0;
    let cuts: Vec<f64> = match list.len() {
        1 => vec![],
        2 => vec![uniform(&mut rng, -0.05, 0.05)],
        _ => vec![
            -0.10 + uniform(&mut rng, -0.03, 0.03),
            0.10 + uniform(&mut rng, -0.03, 0.03),
        ],
    };
    // Fisher–Yates on the order along x.
    let mut order: Vec<Option<f64>> = list.to_vec();
    for i in (1..order.len()).rev() {
        let j = rng.random_range(0..=i);
        order.swap(i, j);
    }
    let edges: Vec<f64> = std::iter::once(x0)
        .chain(cuts)
        .chain(std::iter::once(x1))
        .collect();
    let mut regions = Vec::new();
    for (k, nominal) in order.into_iter().enumerate() {
        let (a, b) = (edges[k], edges[k + 1]);
        let centre = [(a + b) / 2.0, WORKSPACE_CENTRE[1]];
        let size = [b - a, FOAM_SURFACE_SIZE[1]];
        let actual = nominal.map(|h| h * (1.0 + uniform(&mut rng, -0.1, 0.1)));
        let hardness = actual.map_or(Hardness::Rigid, Hardness::Newtons);
        let foam = scene.add_foam(centre, size, thickness, hardness);
        regions.push(FoamRegion {
            foam,
            centre,
            half: [size[0] / 2.0, size[1] / 2.0],
            nominal_hardness_n: nominal,
            hardness_n: actual,
        });
    }
    Ok(DeformScenario {
        case,
        seed,
        scene,
        distinct_regions: regions.len(),
        regions,
    })
}

impl ExploreScenario {
    /// Annex D's camera pose over this scene (60 cm above the table, 35°).
    pub fn camera_pose(&self) -> Option<CameraPose> {
        annex_d_camera(self.scene.table.z)
    }

    /// The crop of the visible reachable surface: over the table, 15 cm below to 45 cm above.
    pub fn crop(&self) -> CropBox {
        CropBox::over_table(&self.scene)
    }
}

impl DeformScenario {
    /// Annex E's camera pose over this scene (80 cm above the table, 45°).
    pub fn camera_pose(&self) -> Option<CameraPose> {
        annex_e_camera(self.scene.table.z)
    }

    /// The crop of the analysed surface: over the foams' 60 × 40 cm, 10 cm below the table
    /// top to 30 cm above it (our choice).
    pub fn crop(&self) -> CropBox {
        let z = self.scene.table.z;
        let (c, s) = (WORKSPACE_CENTRE, FOAM_SURFACE_SIZE);
        CropBox {
            min: [c[0] - s[0] / 2.0, c[1] - s[1] / 2.0, z - 0.10],
            max: [c[0] + s[0] / 2.0, c[1] + s[1] / 2.0, z + 0.30],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inside_reach(r: &Region, table: &super::super::scene::Table) -> bool {
        let [hx, hy] = r.half_extent;
        let corners = [[-hx, -hy], [hx, -hy], [-hx, hy], [hx, hy]];
        corners.iter().all(|c| {
            let (x, y) = (r.centre[0] + c[0], r.centre[1] + c[1]);
            table.covers(x, y) && x.hypot(y) <= REACH_M
        })
    }

    fn overlap(a: &Region, b: &Region) -> bool {
        // Sharing an edge (the box and its shadow) is not overlapping.
        (a.centre[0] - b.centre[0]).abs() < a.half_extent[0] + b.half_extent[0] - 1e-9
            && (a.centre[1] - b.centre[1]).abs() < a.half_extent[1] + b.half_extent[1] - 1e-9
    }

    #[test]
    fn table1_cases_for_many_seeds() {
        use TerrainLabel::{Flat, Hole};
        let want = [
            (["RS1", "H1"], [Flat, Hole]),
            (["RS2", "H2"], [Flat, Hole]),
            (["RS3", "H3"], [Flat, Hole]),
            (["RS1", "RS2"], [Flat, Flat]),
            (["H1", "H2"], [Hole, Hole]),
        ];
        for case in 1..=5u8 {
            for seed in 0..50 {
                let s = explore_table1_at(case, seed, DEFAULT_TABLE_Z).expect("case");
                let (names, labels) = want[usize::from(case - 1)];
                assert_eq!(s.regions.len(), 2);
                for (k, r) in s.regions.iter().enumerate() {
                    assert_eq!((r.name.as_str(), r.label), (names[k], labels[k]));
                    assert!(inside_reach(r, &s.scene.table), "{case} {seed} {r:?}");
                    let [hx, hy] = r.half_extent;
                    assert!(hx.max(hy) >= 0.03 && hx.max(hy) <= 0.07, "{r:?}");
                }
                assert!(!overlap(&s.regions[0], &s.regions[1]));
                let holes = labels.iter().filter(|l| **l == Hole).count();
                assert_eq!(s.scene.holes.len(), holes);
                assert_eq!(s.scene.reflective.len(), 2 - holes);
                for h in &s.scene.holes {
                    let d = h.depth_m.expect("a bottom");
                    assert!((0.04..=0.10).contains(&d));
                }
            }
        }
        assert_eq!(explore_table1_at(0, 1, 0.15), Err(NoSuchCase(0)));
        assert_eq!(explore_table1_at(6, 1, 0.15), Err(NoSuchCase(6)));
        // Deterministic per seed, different across seeds.
        assert_eq!(explore_table1_at(1, 7, 0.15), explore_table1_at(1, 7, 0.15));
        assert_ne!(explore_table1_at(1, 7, 0.15), explore_table1_at(1, 8, 0.15));
    }

    #[test]
    fn table2_cases_for_many_seeds() {
        use TerrainLabel::{Flat, Object};
        for case in 1..=3u8 {
            for seed in 0..50 {
                let s = explore_table2_at(case, seed, DEFAULT_TABLE_Z).expect("case");
                let behind = if case == 2 { Object } else { Flat };
                let labels: Vec<_> = s.regions.iter().map(|r| r.label).collect();
                assert_eq!(labels, vec![Object, behind]);
                for r in &s.regions {
                    assert!(inside_reach(r, &s.scene.table), "{case} {seed} {r:?}");
                }
                assert!(!overlap(&s.regions[0], &s.regions[1]));
                // The occluded area is a real strip (several cm deep).
                assert!(s.regions[1].half_extent[1] > 0.05, "{:?}", s.regions[1]);
                let n = s.scene.solids.len();
                assert_eq!(n, [1, 2, 5][usize::from(case - 1)]);
                if case == 2 {
                    // The ball lies in the occluded region.
                    let super::super::scene::Solid::Ball { centre, radius } = s.scene.solids[1]
                    else {
                        panic!("a ball");
                    };
                    let b = &s.regions[1];
                    assert!((centre[1] - b.centre[1]).abs() + radius <= b.half_extent[1]);
                    assert!((centre[0] - b.centre[0]).abs() + radius <= b.half_extent[0]);
                }
            }
        }
        assert!(explore_table2_at(4, 0, 0.15).is_err());
        // The table's height is the caller's: everything stands on it.
        let s = explore_table2_at(2, 3, 0.3).expect("case");
        assert_eq!(s.scene.table.z, 0.3);
        let super::super::scene::Solid::Ball { centre, radius } = s.scene.solids[1] else {
            panic!("a ball");
        };
        assert!((centre[2] - 0.3 - radius).abs() < 1e-12);
    }

    #[test]
    fn deform_cases_for_many_seeds() {
        let nominal: [&[Option<f64>]; 6] = [
            &[Some(60.0)],
            &[Some(110.0)],
            &[Some(60.0), Some(150.0)],
            &[Some(110.0), Some(150.0)],
            &[Some(150.0), None],
            &[Some(60.0), Some(110.0), None],
        ];
        for case in 1..=6u8 {
            for seed in 0..50 {
                let s = deform_table1_at(case, seed, DEFAULT_TABLE_Z).expect("case");
                assert_eq!(
                    s.distinct_regions,
                    [1, 1, 2, 2, 2, 3][usize::from(case - 1)]
                );
                let mut got: Vec<Option<f64>> =
                    s.regions.iter().map(|r| r.nominal_hardness_n).collect();
                let mut want = nominal[usize::from(case - 1)].to_vec();
                let key = |h: &Option<f64>| h.unwrap_or(f64::INFINITY);
                got.sort_by(|a, b| key(a).total_cmp(&key(b)));
                want.sort_by(|a, b| key(a).total_cmp(&key(b)));
                assert_eq!(got, want);
                // The foams tile 60 × 40 cm without overlap, all reachable, ±10 % hardness.
                let area: f64 = s.regions.iter().map(|r| 4.0 * r.half[0] * r.half[1]).sum();
                assert!((area - 0.24).abs() < 1e-9);
                for w in s.regions.windows(2) {
                    let edge = w[0].centre[0] + w[0].half[0];
                    assert!((edge - (w[1].centre[0] - w[1].half[0])).abs() < 1e-12);
                    assert!(w[0].half[0] > 0.05);
                }
                for r in &s.regions {
                    let (x, y) = (r.centre[0].abs() + r.half[0], r.centre[1].abs() + r.half[1]);
                    assert!(x.hypot(y) <= REACH_M && s.scene.table.covers(x, -y));
                    if let (Some(n), Some(h)) = (r.nominal_hardness_n, r.hardness_n) {
                        assert!((h / n - 1.0).abs() <= 0.1);
                    }
                    assert_eq!(r.hardness_n.is_none(), r.nominal_hardness_n.is_none());
                }
            }
        }
        assert!(deform_table1_at(7, 0, 0.15).is_err());
        let (a, b) = (
            deform_table1_at(3, 1, 0.15).expect("a"),
            deform_table1_at(3, 2, 0.15).expect("b"),
        );
        assert_ne!(a.regions[0].hardness_n, b.regions[0].hardness_n);
    }
}
