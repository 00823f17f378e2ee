//! Terrain construction, costs and queries.

use super::*;
use crate::geom::dist;

const SPEC: &str = r#"{
    "size_m": [20.0, 10.0],
    "resolution_m": 0.25,
    "primitives": [
        {"shape": "rect", "min_m": [2.0, 2.0], "max_m": [4.0, 4.0], "class": "grass"},
        {"shape": "circle", "center_m": [7.0, 3.0], "radius_m": 1.0, "class": "rubble", "roughness_m": 0.05},
        {"shape": "wall", "from_m": [10.0, 0.0], "to_m": [10.0, 8.0], "thickness_m": 0.2}
    ]
}"#;

#[test]
fn parses_and_paints_primitives() {
    let t = Terrain::from_json(SPEC).expect("valid spec");
    assert_eq!(t.grid().nx, 80);
    assert_eq!(t.grid().ny, 40);
    assert_eq!(t.class_at([3.0, 3.0]), Some(CellClass::Grass));
    assert_eq!(t.class_at([7.0, 3.0]), Some(CellClass::Rubble));
    assert_eq!(t.class_at([10.0, 4.0]), Some(CellClass::Obstacle));
    assert_eq!(t.class_at([15.0, 4.0]), Some(CellClass::Flat));
    assert_eq!(t.class_at([25.0, 4.0]), None);
    assert!(t.is_obstacle([10.0, 4.0]));
}

#[test]
fn costs_follow_class_clearance_and_roughness() {
    let t = Terrain::from_json(SPEC).expect("valid spec");
    let flat = t.trav([15.0, 5.0]).expect("open ground is traversable");
    let grass = t.trav([3.0, 3.0]).expect("grass is traversable");
    let rubble = t.trav([7.0, 3.0]).expect("rubble is traversable");
    assert!(
        (flat - 1.0).abs() < 1e-12,
        "clean flat ground costs w_L = 1, got {flat}"
    );
    assert!((grass - 1.5).abs() < 1e-12);
    // w_L = 3 times (1 + roughness 0.05 / 0.05).
    assert!((rubble - 6.0).abs() < 1e-12, "{rubble}");
    // Near the wall: clearance cost, and no traversability within the robot radius.
    let near = t
        .trav([10.8, 4.0])
        .expect("0.7 m from the wall is traversable");
    assert!(near > flat, "{near}");
    assert!(t.trav([10.3, 4.0]).is_none());
    let (lo, hi) = t.trav_range();
    assert!(lo <= flat && hi >= rubble);
    assert!(
        (t.clearance([15.0, 5.0]) - 4.875).abs() < 0.2,
        "{}",
        t.clearance([15.0, 5.0])
    );
}

#[test]
fn segments_and_geodesics_respect_walls() {
    let t = Terrain::from_json(SPEC).expect("valid spec");
    let (a, b) = ([8.0, 4.0], [12.0, 4.0]);
    assert!(!t.segment_free(a, b));
    assert!(t.segment_free([12.0, 1.0], [18.0, 7.0]));
    let d = t.geodesic_from(a);
    let (i, j) = t.grid().cell_of(b).expect("inside");
    let around = d[t.grid().index(i, j)];
    assert!(
        around.is_finite(),
        "reachable around the wall's end at y = 8"
    );
    assert!(around > dist(a, b) + 4.0, "{around}");
    assert!(t.geodesic_from([10.0, 4.0]).iter().all(|v| v.is_infinite()));
}

#[test]
fn map_updates_bump_the_version() {
    let mut t = Terrain::from_json(SPEC).expect("valid spec");
    assert!(t.is_traversable([15.0, 5.0]));
    t.apply(&Primitive::Circle {
        center_m: [15.0, 5.0],
        radius_m: 1.0,
        class: CellClass::Obstacle,
        height_m: None,
        roughness_m: None,
    })
    .expect("valid primitive");
    assert_eq!(t.version(), 1);
    assert!(!t.is_traversable([15.0, 5.0]));
    let bad = Primitive::Wall {
        from_m: [0.0, 0.0],
        to_m: [1.0, 1.0],
        thickness_m: -1.0,
    };
    assert!(t.apply(&bad).is_err());
}

#[test]
fn slopes_limit_traversability() {
    let spec = r#"{"size_m": [10.0, 4.0], "resolution_m": 0.5, "primitives": [
        {"shape": "rect", "min_m": [5.0, 0.0], "max_m": [10.0, 4.0], "class": "flat", "height_m": 2.0}
    ]}"#;
    let t = Terrain::from_json(spec).expect("valid spec");
    // A 2 m step over one cell is far steeper than 0.6.
    assert!(!t.is_traversable([5.1, 2.0]));
    assert!(t.is_traversable([8.0, 2.0]));
}

#[test]
fn bad_specs_name_the_key() {
    let unknown = r#"{"size_m": [1.0, 1.0], "resolution_m": 0.1, "colour": "red"}"#;
    let e = Terrain::from_json(unknown).expect_err("must fail");
    assert!(e.to_string().contains("colour"), "{e}");
    let unknown_in_primitive = r#"{"size_m": [1.0, 1.0], "resolution_m": 0.1,
        "primitives": [{"shape": "circle", "center_m": [0, 0], "radius_m": 1, "class": "flat", "colour": 1}]}"#;
    assert!(
        Terrain::from_json(unknown_in_primitive)
            .expect_err("must fail")
            .to_string()
            .contains("colour")
    );
    let zero = r#"{"size_m": [1.0, 1.0], "resolution_m": 0.0}"#;
    match Terrain::from_json(zero) {
        Err(TerrainError::Invalid { field, .. }) => assert_eq!(field, "resolution_m"),
        other => panic!("expected an invalid resolution, got {other:?}"),
    }
    let huge = r#"{"size_m": [1e5, 1e5], "resolution_m": 0.01}"#;
    assert!(matches!(
        Terrain::from_json(huge),
        Err(TerrainError::Invalid { .. })
    ));
    let bad_rect = r#"{"size_m": [1.0, 1.0], "resolution_m": 0.1,
        "primitives": [{"shape": "rect", "min_m": [1, 1], "max_m": [0, 0], "class": "flat"}]}"#;
    match Terrain::from_json(bad_rect) {
        Err(TerrainError::Invalid { field, .. }) => assert_eq!(field, "primitives[0]"),
        other => panic!("expected an invalid rect, got {other:?}"),
    }
}
