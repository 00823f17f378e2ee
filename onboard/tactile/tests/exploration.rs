//! Annex D's exploration on synthetic tables: the ROI selector finds the gap, touches decide
//! flat or hole, a box is an object, and the iso-surface lies on the table.

mod common;

use std::time::Instant;

use common::{SPACING, Square, TABLE, table, three_fingers};
use tactile::explore::{Model, plan_step};
use tactile::{ExploreConfig, TerrainClass, Volume};

const GAP: Square = Square {
    centre: [0.45, 0.3],
    side: 0.1,
};

fn gap_scene() -> Vec<[f64; 3]> {
    table(TABLE, SPACING, &[GAP], &[], 3)
}

#[test]
fn the_most_uncertain_target_is_in_the_gap() {
    let points = gap_scene();
    let config = ExploreConfig::default();
    let step = plan_step(&points, &config).expect("step");
    println!(
        "{} points, {} triangles, {} candidates, kernel {:?}, times {:?}",
        points.len(),
        step.triangles,
        step.candidates,
        step.grf.kernel(),
        step.times
    );
    assert!(!step.targets.is_empty());
    let best = step.targets[0];
    println!("targets {:?}", step.targets);
    assert!(
        GAP.contains(best.point[0], best.point[1]),
        "best target {best:?} outside the gap"
    );
    // The gap is flat: its target at the table's height, approached straight down.
    assert!(best.point[2].abs() < 0.005, "{best:?}");
    assert!(best.approach[2] < -0.99, "{best:?}");
    // Most uncertain first, none closer than the separation, all above the area constraint.
    for w in step.targets.windows(2) {
        assert!(w[0].variance >= w[1].variance);
    }
    for (i, a) in step.targets.iter().enumerate() {
        assert!(a.area_m2 >= config.roi.min_area_m2);
        for b in &step.targets[i + 1..] {
            let d = ((a.point[0] - b.point[0]).powi(2) + (a.point[1] - b.point[1]).powi(2)).sqrt();
            assert!(d >= config.roi.min_separation_m, "{a:?} {b:?}");
        }
    }
    // A table point far from the gap is far less uncertain than the gap's centre.
    let at_gap = step.grf.mean_var(GAP.centre[0], GAP.centre[1]).var;
    let on_table = step.grf.mean_var(0.2, 0.3).var;
    assert!(at_gap > 10.0 * on_table, "gap {at_gap}, table {on_table}");
    assert!(step.times.total_ms > 0.0 && step.times.roi_ms > 0.0);
}

#[test]
fn a_touch_on_the_gap_floor_is_flat() {
    let points = gap_scene();
    let config = ExploreConfig::default();
    let step = plan_step(&points, &config).expect("step");
    let mut model = Model::new(&points, step.grf.clone(), &config).expect("model");
    for finger in three_fingers(GAP.centre, 0.1, 0.0, true) {
        let report = model.touch(&finger).expect("touch");
        assert!(report.points > 0);
    }
    let c = model.classify(GAP.centre, 0.02).expect("classify");
    println!("{c:?}");
    assert_eq!(c.class, TerrainClass::Flat);
    assert!(c.mean_height_m.abs() < 0.01, "{c:?}");
    assert!(c.crossings == c.samples, "{c:?}");
}

#[test]
fn a_descent_without_contact_to_minus_8_cm_is_a_hole() {
    let points = gap_scene();
    let config = ExploreConfig::default();
    let step = plan_step(&points, &config).expect("step");
    let mut model = Model::new(&points, step.grf.clone(), &config).expect("model");
    // Before the touch the model only has the random field's interpolation: flat.
    let before = model.classify(GAP.centre, 0.02).expect("classify");
    assert_eq!(before.class, TerrainClass::Flat, "{before:?}");
    for finger in three_fingers(GAP.centre, 0.1, -0.08, false) {
        model.touch(&finger).expect("touch");
    }
    let after = model.classify(GAP.centre, 0.02).expect("classify");
    println!("before {before:?}\nafter {after:?}");
    assert_eq!(after.class, TerrainClass::Hole, "{after:?}");
    assert!(after.mean_height_m < -0.05, "{after:?}");
    // The table beside the gap stays flat.
    let beside = model.classify([0.2, 0.3], 0.02).expect("classify");
    assert_eq!(beside.class, TerrainClass::Flat, "{beside:?}");
}

#[test]
fn a_box_10_cm_high_is_an_object() {
    let bx = Square {
        centre: [0.25, 0.3],
        side: 0.12,
    };
    let points = table(TABLE, SPACING, &[], &[(bx, 0.1)], 5);
    let config = ExploreConfig::default();
    let step = plan_step(&points, &config).expect("step");
    let model = Model::new(&points, step.grf.clone(), &config).expect("model");
    let c = model.classify(bx.centre, 0.03).expect("classify");
    println!("{c:?}");
    assert_eq!(c.class, TerrainClass::Object);
    assert!((c.mean_height_m - 0.1).abs() < 0.01, "{c:?}");
    assert_eq!(
        model.classify([0.55, 0.3], 0.03).expect("classify").class,
        TerrainClass::Flat
    );
}

#[test]
fn the_iso_surface_lies_on_the_table_and_round_trips_as_ply() {
    let points = gap_scene();
    let config = ExploreConfig::default();
    let step = plan_step(&points, &config).expect("step");
    let mut model = Model::new(&points, step.grf.clone(), &config).expect("model");
    for finger in three_fingers(GAP.centre, 0.1, -0.08, false) {
        model.touch(&finger).expect("touch");
    }
    let volume = Volume {
        min: [0.0, 0.0, -0.15],
        max: [0.7, 0.6, 0.15],
        cell_m: 0.01,
    };
    let t = Instant::now();
    let mesh = model.mesh(&volume).expect("mesh");
    println!(
        "{} vertices, {} triangles in {:?}",
        mesh.positions.len(),
        mesh.triangles.len(),
        t.elapsed()
    );
    assert!(mesh.triangles.len() > 1000);
    // Vertices over the table, clear of the gap and the table's rim: at z ≈ 0.
    let clear = |p: &[f64; 3]| {
        p[0] > 0.03
            && p[0] < 0.67
            && p[1] > 0.03
            && p[1] < 0.57
            && !Square { side: 0.2, ..GAP }.contains(p[0], p[1])
    };
    let on_table: Vec<f64> = mesh
        .positions
        .iter()
        .filter(|p| clear(p))
        .map(|p| p[2])
        .collect();
    assert!(on_table.len() > 2000, "{}", on_table.len());
    let worst = on_table.iter().fold(0.0f64, |m, z| m.max(z.abs()));
    assert!(worst < 0.004, "a table vertex at z = {worst}");
    // The hole carved by the touch: vertices below −5 cm at the gap's centre.
    let deep = mesh
        .positions
        .iter()
        .filter(|p| Square { side: 0.03, ..GAP }.contains(p[0], p[1]) && p[2] < -0.05)
        .count();
    assert!(deep > 0, "no vertex in the carved hole");
    // Every triangle indexes a vertex.
    assert!(
        mesh.triangles
            .iter()
            .flatten()
            .all(|&i| (i as usize) < mesh.positions.len())
    );

    let path = std::env::temp_dir().join(format!("tactile-mesh-{}.ply", std::process::id()));
    tactile::isosurface::write_mesh_ply(&path, &mesh).expect("write");
    let mut reader = std::io::BufReader::new(std::fs::File::open(&path).expect("open"));
    let ply = ply_rs_bw::parser::Parser::<ply_rs_bw::ply::DefaultElement>::new()
        .read_ply(&mut reader)
        .expect("read back");
    std::fs::remove_file(&path).ok();
    assert_eq!(ply.payload["vertex"].len(), mesh.positions.len());
    assert_eq!(ply.payload["face"].len(), mesh.triangles.len());
}

#[test]
fn bad_clouds_are_errors() {
    let config = ExploreConfig::default();
    assert!(plan_step(&[], &config).is_err());
    assert!(
        plan_step(
            &[[0.0, 0.0, 0.0], [f64::NAN, 0.0, 0.0], [1.0, 1.0, 0.0]],
            &config
        )
        .is_err()
    );
    assert!(plan_step(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], &config).is_err());
}
