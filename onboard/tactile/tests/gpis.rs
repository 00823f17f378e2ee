//! The implicit surface on its own: signs about a table, Algorithm 1's test set, grid limits.

mod common;

use std::sync::Arc;

use common::{SPACING, Square, TABLE, table};
use tactile::gpis::test_set;
use tactile::{Error, Gpis, GpisConfig, GrfConfig, TerrainGrf, Volume};

fn fitted(points: &[[f64; 3]]) -> Arc<TerrainGrf> {
    Arc::new(TerrainGrf::fit(points, &GrfConfig::default()).expect("grf"))
}

#[test]
fn psi_is_positive_above_the_table_and_negative_below() {
    let points = table(TABLE, SPACING, &[], &[], 9);
    let gpis = Gpis::new(&points, fitted(&points), &GpisConfig::default()).expect("gpis");
    assert_eq!(
        gpis.len(),
        points.len() + 2 * (points.len() as f64 * 0.2).round() as usize
    );
    for xy in [[0.1, 0.1], [0.35, 0.3], [0.6, 0.5]] {
        let above = gpis.mean(&[xy[0], xy[1], 0.01]);
        let on = gpis.mean(&[xy[0], xy[1], 0.0]);
        let below = gpis.mean(&[xy[0], xy[1], -0.01]);
        assert!(
            above > 0.2 && below < -0.2 && on.abs() < 0.1,
            "{above} {on} {below}"
        );
        // Far above and below: the prior's ±1.
        assert!((gpis.mean(&[xy[0], xy[1], 0.3]) - 1.0).abs() < 1e-9);
        assert!((gpis.mean(&[xy[0], xy[1], -0.3]) + 1.0).abs() < 1e-9);
    }
}

#[test]
fn algorithm_1_spans_the_random_fields_confidence() {
    let gap = Square {
        centre: [0.35, 0.3],
        side: 0.1,
    };
    let points = table(TABLE, SPACING, &[gap], &[], 2);
    let grf = fitted(&points);
    let (spacing, m, tau, dy) = (0.02, 1e4, 0.01, 0.002);
    let set = test_set(&grf, spacing, m, tau, dy).expect("test set");
    // One column per node of the 2-D grid over the points' xy.
    let [lo, hi] = grf.bounds();
    let nodes = (((hi[0] - lo[0]) / spacing).floor() as usize + 1)
        * (((hi[1] - lo[1]) / spacing).floor() as usize + 1);
    // Algorithm 1 emits column by column: split the set into runs of one xy.
    let mut columns: Vec<(f64, f64, Vec<f64>)> = Vec::new();
    for p in &set {
        match columns.last_mut() {
            Some(c) if c.0 == p[0] && c.1 == p[1] => c.2.push(p[2]),
            _ => columns.push((p[0], p[1], vec![p[2]])),
        }
    }
    assert_eq!(columns.len(), nodes);
    // Each column: from f − (m V + τ), while below f + (m V + τ), in steps Δy.
    for (x, y, col) in &columns {
        let p = grf.mean_var(*x, *y);
        let half = m * p.var + tau;
        assert!((col[0] - (p.mean - half)).abs() < 1e-12);
        let last = *col.last().expect("a height");
        assert!(last < p.mean + half && last + dy >= p.mean + half - 1e-12);
        for w in col.windows(2) {
            assert!((w[1] - w[0] - dy).abs() < 1e-12);
        }
    }
    // The gap's columns are taller than the table's.
    let height = |x: f64, y: f64| {
        let near: Vec<&[f64; 3]> = set
            .iter()
            .filter(|p| (p[0] - x).abs() < spacing / 2.0 && (p[1] - y).abs() < spacing / 2.0)
            .collect();
        near.len()
    };
    assert!(
        height(0.35, 0.3) > height(0.1, 0.1),
        "{} {}",
        height(0.35, 0.3),
        height(0.1, 0.1)
    );
    assert!(matches!(
        test_set(&grf, 0.0, m, tau, dy),
        Err(Error::BadParameter { .. })
    ));
    assert!(matches!(
        test_set(&grf, 1e-5, m, tau, dy),
        Err(Error::GridTooLarge { .. })
    ));
}

#[test]
fn bad_volumes_are_errors() {
    let points = table([0.1, 0.1], 0.01, &[], &[], 1);
    let gpis = Gpis::new(&points, fitted(&points), &GpisConfig::default()).expect("gpis");
    let huge = Volume {
        min: [0.0; 3],
        max: [10.0; 3],
        cell_m: 0.001,
    };
    assert!(matches!(
        tactile::isosurface::extract(&gpis, &huge),
        Err(Error::GridTooLarge { .. })
    ));
    let flat = Volume {
        min: [0.0; 3],
        max: [0.1, 0.1, 0.0],
        cell_m: 0.01,
    };
    assert!(matches!(
        tactile::isosurface::extract(&gpis, &flat),
        Err(Error::BadParameter { .. })
    ));
    let nan = Volume {
        min: [f64::NAN, 0.0, 0.0],
        max: [0.1; 3],
        cell_m: 0.01,
    };
    assert!(tactile::isosurface::extract(&gpis, &nan).is_err());
}
