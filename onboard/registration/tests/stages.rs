//! The stages on their own: PLY in and out, bad files, ground removal, down-sampling,
//! transforms, estimators, ICP, key-points, descriptor invariance, matching searches.

mod common;

use std::io::Cursor;
use std::path::Path;

use nalgebra::{Isometry3, Matrix4, Point3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use registration::descriptors::{Descriptors, fpfh, shot};
use registration::estimation::fgr::{FgrOptions, fgr};
use registration::estimation::kabsch;
use registration::estimation::ransac::{RansacOptions, ransac};
use registration::ground::{GroundOptions, fit_ground, remove_ground};
use registration::icp::{IcpKind, IcpOptions, evaluate, icp};
use registration::keypoints::{IssOptions, iss};
use registration::matching::{MatchOptions, Search, match_descriptors, nearest_k};
use registration::search::Tree3;
use registration::{Error, Method, PointCloud, normals, ply, register};

fn read_bytes(bytes: &[u8]) -> Result<PointCloud, Error> {
    ply::read_from(&mut Cursor::new(bytes), Path::new("test.ply"))
}

#[test]
fn ply_binary_round_trip_keeps_points_and_normals() {
    let pts = [[1.0, 2.0, 3.0], [-0.5, 0.25, 1e6], [0.0, 0.0, -7.125]];
    let normals = [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]];
    let cloud = PointCloud::with_normals(&pts, &normals).expect("same lengths");
    let mut bytes = Vec::new();
    ply::write_to(&mut bytes, &cloud).expect("in memory");
    assert!(bytes.starts_with(b"ply\nformat binary_little_endian 1.0"));
    assert_eq!(read_bytes(&bytes).expect("reads back"), cloud);
    let dir = std::env::temp_dir().join(format!("registration-ply-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("cloud.ply");
    let plain = PointCloud::from_points(&pts);
    ply::write(&path, &plain).expect("writes");
    assert_eq!(ply::read(&path).expect("reads"), plain);
    std::fs::remove_dir_all(&dir).expect("cleans up");
}

#[test]
fn ply_reads_ascii_and_double_and_skips_other_elements() {
    let ascii = b"ply\nformat ascii 1.0\ncomment made by hand\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n1 2 3 255\n4.5 5 6 0\n3 0 1 0\n";
    let c = read_bytes(ascii).expect("ascii reads");
    assert_eq!(c.points(), vec![[1.0, 2.0, 3.0], [4.5, 5.0, 6.0]]);
    assert!(c.normals().is_none());
    let mut binary = b"ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty double x\nproperty double y\nproperty double z\nend_header\n".to_vec();
    for v in [0.5f64, -1.25, 2.0] {
        binary.extend_from_slice(&v.to_le_bytes());
    }
    assert_eq!(
        read_bytes(&binary).expect("double reads").points(),
        vec![[0.5, -1.25, 2.0]]
    );
}

#[test]
fn bad_ply_files_give_errors_that_say_why() {
    let cases: [(&[u8], &str); 6] = [
        (b"not a ply file at all", "header"),
        (b"ply\nformat ascii 1.0\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n", "no `vertex` element"),
        (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n", "property `z`"),
        (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty int x\nproperty int y\nproperty int z\nend_header\n1 2 3\n", "property `x`"),
        (b"ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n\0\0\0\0", "data"),
        (b"ply\nformat ascii 1.0\nelement vertex 1\nproperty double x\nproperty double y\nproperty double z\nend_header\n1e300 0 0\n", "not finite"),
    ];
    for (bytes, why) in cases {
        match read_bytes(bytes) {
            Err(e @ Error::BadPly { .. }) => {
                let text = e.to_string();
                assert!(text.starts_with("test.ply: "), "{text}");
                assert!(!text.contains('\n'), "one line: {text:?}");
                assert!(text.contains(why), "{text:?} should say {why:?}");
            }
            other => panic!("{why}: {other:?}"),
        }
    }
    assert!(matches!(
        ply::read(Path::new("/nonexistent/x.ply")),
        Err(Error::Io { .. })
    ));
}

#[test]
fn ground_removal_removes_the_plane_and_keeps_the_objects() {
    let scene = common::Scene::new(16.0, 6, 2, 3);
    let pts = scene.sample(30.0, 0.01, 4, |_| true);
    let cloud = PointCloud::from_points(&pts);
    let on_ground = pts.iter().filter(|p| p[2].abs() < 0.05).count();
    let (plane, inliers) = fit_ground(&cloud, &GroundOptions::default(), 1).expect("a ground");
    assert!(plane.normal.z > 0.999, "{:?}", plane.normal);
    assert!(plane.d.abs() < 0.03, "{}", plane.d);
    let (rest, removed) = remove_ground(&cloud, &GroundOptions::default(), 1);
    assert_eq!(removed, inliers.len());
    assert_eq!(rest.len() + removed, cloud.len());
    // All of the ground goes; of the objects only their lowest 0.15 m.
    assert!(removed >= on_ground, "{removed} < {on_ground}");
    assert!(rest.zs().iter().all(|&z| z > 0.1));
    let tall = pts.iter().filter(|p| p[2] > 0.2).count();
    assert!(rest.len() >= tall, "{} < {tall}", rest.len());
}

#[test]
fn voxel_down_sampling_keeps_one_mean_per_voxel() {
    let pts = [
        [0.1, 0.1, 0.1],
        [0.3, 0.3, 0.3],
        [1.1, 0.1, 0.1],
        [1.2, 0.2, 0.2],
        [1.3, 0.3, 0.3],
    ];
    let d = PointCloud::from_points(&pts).voxel_down_sample(1.0);
    assert_eq!(d.len(), 2);
    let p0 = d.point(0);
    let p1 = d.point(1);
    for (a, b) in p0.iter().zip([0.2, 0.2, 0.2]) {
        assert!((a - b).abs() < 1e-6);
    }
    for (a, b) in p1.iter().zip([1.2, 0.2, 0.2]) {
        assert!((a - b).abs() < 1e-6);
    }
}

#[test]
fn transforms_move_points_and_carry_normals() {
    let cloud = PointCloud::with_normals(&[[1.0, 0.0, 0.0]], &[[1.0, 0.0, 0.0]]).expect("lengths");
    let iso = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 2.0),
        UnitQuaternion::from_euler_angles(0.0, 0.0, std::f32::consts::FRAC_PI_2),
    );
    let t = cloud.transformed_isometry(&iso);
    let p = t.point(0);
    assert!((p[0]).abs() < 1e-6 && (p[1] - 1.0).abs() < 1e-6 && (p[2] - 2.0).abs() < 1e-6);
    let n = t.normals().expect("kept").get(0);
    assert!((n[1] - 1.0).abs() < 1e-6);
    let s = cloud.scaled(2.5);
    assert_eq!(s.point(0), [2.5, 0.0, 0.0]);
    assert_eq!(s.normals().expect("kept").get(0), [1.0, 0.0, 0.0]);
    // Non-uniform scale: the normal of the plane x = y stays perpendicular to it.
    let plane = PointCloud::with_normals(
        &[[1.0, 1.0, 0.0]],
        &[[0.5f32.sqrt(), -(0.5f32.sqrt()), 0.0]],
    )
    .expect("lengths");
    let m = Matrix4::new_nonuniform_scaling(&Vector3::new(2.0, 1.0, 1.0));
    let n = plane.transformed(&m).normals().expect("kept").get(0);
    let along = Vector3::new(2.0, 1.0, 0.0).normalize();
    assert!(Vector3::from(n).dot(&along).abs() < 1e-6);
}

fn random_pairs(
    n: usize,
    outliers: f64,
    seed: u64,
) -> (Vec<Vector3<f64>>, Vec<Vector3<f64>>, Isometry3<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let t = common::true_transform();
    let mut s = Vec::new();
    let mut dst = Vec::new();
    let draw = |rng: &mut ChaCha8Rng| {
        Vector3::new(
            rng.random_range(-10.0..10.0),
            rng.random_range(-10.0..10.0),
            rng.random_range(0.0..3.0),
        )
    };
    for _ in 0..n {
        let p = draw(&mut rng);
        let d = if rng.random_bool(outliers) {
            draw(&mut rng)
        } else {
            (t * Point3::from(p)).coords
        };
        s.push(p);
        dst.push(d);
    }
    (s, dst, t)
}

#[test]
fn kabsch_recovers_an_exact_transform_and_refuses_collinear_points() {
    let (s, d, t) = random_pairs(20, 0.0, 1);
    let k = kabsch(&s, &d, None).expect("fits");
    let (e_t, e_r) = common::errors(&k.to_homogeneous(), &t);
    assert!(e_t < 1e-9 && e_r < 1e-6, "{e_t} {e_r}");
    let line: Vec<Vector3<f64>> = (0..5)
        .map(|i| Vector3::new(f64::from(i), 0.0, 0.0))
        .collect();
    assert!(kabsch(&line, &line, None).is_none());
}

#[test]
fn ransac_and_fgr_find_the_transform_among_70_percent_outliers() {
    let (s, d, t) = random_pairs(400, 0.7, 2);
    let true_inliers = s
        .iter()
        .zip(&d)
        .filter(|(a, b)| ((t * Point3::from(**a)).coords - **b).norm() < 1e-9)
        .count();
    let r = ransac(&s, &d, &RansacOptions::default(), 3).expect("a hypothesis");
    let (e_t, e_r) = common::errors(&r.transform.to_homogeneous(), &t);
    assert!(e_t < 1e-6 && e_r < 1e-4, "ransac {e_t} {e_r}");
    assert_eq!(r.inliers.len(), true_inliers);
    let f = fgr(&s, &d, &FgrOptions::default(), 3).expect("converges");
    let (e_t, e_r) = common::errors(&f.transform.to_homogeneous(), &t);
    assert!(e_t < 0.05 && e_r < 0.5, "fgr {e_t} {e_r}");
    assert!(f.inliers.len() >= true_inliers);
}

#[test]
fn icp_converges_from_a_nearby_start_both_metrics() {
    let (source, target, truth) = common::problem(21);
    let source = source.voxel_down_sample(0.2);
    let mut target = target.voxel_down_sample(0.2);
    let tree = Tree3::new(&target.points());
    target.set_normals(normals::estimate(&target, &tree, 0.5, 1.5));
    let start = Isometry3::from_parts(
        Translation3::new(0.3, -0.2, 0.1),
        UnitQuaternion::from_euler_angles(0.0, 0.0, 0.05),
    ) * truth;
    let before = evaluate(&source, &tree, &start, 0.6);
    for kind in [IcpKind::PointToPoint, IcpKind::PointToPlane] {
        let opt = IcpOptions {
            kind,
            max_iterations: 60,
            max_correspondence_m: 0.6,
            ..IcpOptions::default()
        };
        let t = icp(&source, &target, &tree, start, &opt);
        let (e_t, e_r) = common::errors(&t.to_homogeneous(), &truth);
        assert!(e_t < 0.05 && e_r < 0.5, "{kind:?}: {e_t} {e_r}");
        let after = evaluate(&source, &tree, &t, 0.6);
        assert!(
            after.rmse_m < before.rmse_m && after.fitness >= before.fitness,
            "{kind:?}"
        );
    }
}

/// A box on a plane: ISS picks points near the box's corners, none in the middle of the plane
/// or of a face.
#[test]
fn iss_key_points_sit_at_corners() {
    let scene = common::Scene {
        side: 10.0,
        solids: vec![common::Solid::Box {
            c: [0.0, 0.0],
            half: [1.0, 1.0, 1.0],
            yaw: 0.0,
        }],
    };
    let cloud =
        PointCloud::from_points(&scene.sample(100.0, 0.005, 1, |_| true)).voxel_down_sample(0.1);
    let tree = Tree3::new(&cloud.points());
    let keys = iss(
        &cloud,
        &tree,
        &IssOptions {
            salient_radius_m: 0.4,
            non_max_radius_m: 0.4,
            ..IssOptions::default()
        },
    );
    assert!(keys.len() >= 4, "{}", keys.len());
    for &k in &keys {
        let p = cloud.point(k);
        // Within 0.5 m of an edge of the box (its corners and edges are the only places the
        // neighbourhood spreads in 3-D); the ground is 4 m beyond.
        let near_box = p[0].abs() < 1.5 && p[1].abs() < 1.5;
        let on_edge = (p[0].abs() - 1.0).abs() < 0.5
            || (p[1].abs() - 1.0).abs() < 0.5
            || (p[2] - 2.0).abs() < 0.5;
        assert!(near_box && on_edge, "key-point {p:?}");
    }
}

/// Both descriptors are functions of the local shape: the same point of the same cloud moved
/// rigidly has the same descriptor.
#[test]
fn fpfh_and_shot_are_invariant_to_rigid_motion() {
    let scene = common::Scene::new(12.0, 5, 2, 9);
    let mut cloud =
        PointCloud::from_points(&scene.sample(40.0, 0.0, 2, |_| true)).voxel_down_sample(0.15);
    let tree = Tree3::new(&cloud.points());
    cloud.set_normals(normals::estimate(&cloud, &tree, 0.45, 1.5));
    let iso: Isometry3<f32> = common::true_transform().cast();
    let mut moved = PointCloud::from_points(&cloud.points()).transformed_isometry(&iso);
    let moved_tree = Tree3::new(&moved.points());
    moved.set_normals(normals::estimate(&moved, &moved_tree, 0.45, 1.5));
    let keys = iss(
        &cloud,
        &tree,
        &IssOptions {
            salient_radius_m: 0.6,
            non_max_radius_m: 0.5,
            ..IssOptions::default()
        },
    );
    assert!(keys.len() > 10);
    let a = fpfh::describe(&cloud, &tree, 1.2, &keys);
    let b = fpfh::describe(&moved, &moved_tree, 1.2, &keys);
    let c = shot::describe(&cloud, &tree, 1.2, &keys);
    let d = shot::describe(&moved, &moved_tree, 1.2, &keys);
    // Histograms are discontinuous at bin edges, so f32 rounding moves a few pairs; what must
    // hold is that each key-point's nearest descriptor in the moved cloud is its own.
    let own = |x: &Descriptors, y: &Descriptors| {
        let found = nearest_k(x, y, 1, Search::BruteForce);
        found
            .iter()
            .enumerate()
            .filter(|(i, f)| f.first().map(|n| n.0) == Some(*i))
            .count() as f64
            / x.len() as f64
    };
    assert!(own(&a, &b) > 0.9, "fpfh {}", own(&a, &b));
    assert!(own(&c, &d) > 0.9, "shot {}", own(&c, &d));
}

#[test]
fn kd_tree_and_brute_force_find_the_same_neighbours() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let mut rows = |n: usize| -> Descriptors {
        Descriptors::from_rows(
            fpfh::DIM,
            (0..n)
                .map(|_| {
                    Some(
                        (0..fpfh::DIM)
                            .map(|_| rng.random_range(0.0..10.0))
                            .collect(),
                    )
                })
                .collect(),
        )
    };
    let (a, b) = (rows(300), rows(500));
    let kd = nearest_k(&a, &b, 2, Search::KdTree);
    let brute = nearest_k(&a, &b, 2, Search::BruteForce);
    for (k, f) in kd.iter().zip(&brute) {
        assert_eq!(
            k.iter().map(|x| x.0).collect::<Vec<_>>(),
            f.iter().map(|x| x.0).collect::<Vec<_>>()
        );
        for (x, y) in k.iter().zip(f) {
            assert!((x.1 - y.1).abs() < 1e-2 * x.1.max(1.0));
        }
    }
    // Mutual: a row matched to itself in a copy, and the ratio test drops ambiguous rows.
    let same = match_descriptors(
        &a,
        &a,
        &MatchOptions {
            mutual: true,
            ..MatchOptions::default()
        },
    );
    assert_eq!(same.len(), a.len());
    assert!(same.iter().all(|m| m.source == m.target));
    let strict = match_descriptors(
        &a,
        &b,
        &MatchOptions {
            ratio: Some(0.5),
            ..MatchOptions::default()
        },
    );
    assert!(strict.len() < a.len());
}

#[test]
fn method_names_and_flags() {
    for m in Method::every() {
        assert_eq!(m.name().parse::<Method>(), Ok(m));
    }
    assert_eq!(Method::every().count(), 12);
    assert_eq!(
        Method::Footprint.with(false, false).expect("exists"),
        Method::Footprint
    );
    for (fgr, gr) in [(true, false), (false, true)] {
        let err = Method::Footprint.with(fgr, gr).expect_err("refused");
        assert!(err.to_string().contains("footprint takes neither"), "{err}");
    }
    assert!("sift".parse::<Method>().is_err());
    assert_eq!(
        Method::Fpfh.with(true, false).expect("exists"),
        Method::FpfhFgr
    );
    assert_eq!(
        Method::Shot.with(true, true).expect("exists"),
        Method::ShotFgrGr
    );
    assert_eq!(
        Method::ShotGr.with(false, false).expect("exists"),
        Method::ShotGr
    );
    assert_eq!(
        Method::EsfSeg.with(false, true).expect("exists"),
        Method::EsfSeg
    );
    assert!(Method::EsfSeg.with(true, false).is_err());
}

#[test]
fn unusable_clouds_are_errors() {
    let (source, target, _) = common::problem(3);
    let opt = common::options(Method::Shot);
    let few = PointCloud::from_points(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]);
    assert!(matches!(
        register(&few, &target, &opt),
        Err(Error::TooFewPoints {
            cloud: "source",
            ..
        })
    ));
    let mut pts = source.points();
    pts[0][1] = f32::NAN;
    assert!(matches!(
        register(&PointCloud::from_points(&pts), &target, &opt),
        Err(Error::NotFinite(_))
    ));
    let mut bad = opt.clone();
    bad.feature_radius_m = -1.0;
    assert!(matches!(
        register(&source, &target, &bad),
        Err(Error::InvalidOption(_))
    ));
}

/// Radius queries are exact, also for coordinates beyond the grids' cell keys (which saturate).
#[test]
fn radius_queries_are_exact_near_and_far() {
    let pts = [
        [4e9, 0.0, 0.0],
        [4e9, 0.0, 0.5],
        [4e9, 0.0, 5.0],
        [0.0, 0.0, 0.0],
        [0.3, 0.4, 0.0],
    ];
    let tree = Tree3::new(&pts);
    let mut far: Vec<usize> = tree.within(&pts[0], 1.0).iter().map(|n| n.0).collect();
    far.sort_unstable();
    assert_eq!(far, [0, 1]);
    let mut near: Vec<usize> = tree
        .within(&[0.0, 0.0, 0.0], 0.5)
        .iter()
        .map(|n| n.0)
        .collect();
    near.sort_unstable();
    assert_eq!(near, [3, 4]);
    assert_eq!(tree.nearest(&[0.29, 0.4, 0.0]).map(|n| n.0), Some(4));
    assert!(Tree3::new(&[]).within(&[0.0; 3], 1.0).is_empty());
}

/// The estimators alone (no ICP) land well inside annex F's success bounds (§IV-F: 3 m and 5°
/// above ICP's, from where ICP converges) on the synthetic scene.
#[test]
fn estimation_without_refinement_is_close() {
    let (source, target, truth) = common::problem(11);
    for method in [Method::Fpfh, Method::Shot, Method::ShotFgr] {
        let mut opt = common::options(method);
        opt.refine = false;
        let r = register(&source, &target, &opt).expect("registers");
        let (e_t, e_r) = common::errors(&r.matrix(), &truth);
        assert!(e_t < 0.5 && e_r < 5.0, "{method}: {e_t} {e_r}");
    }
}

/// The fuzz target's property (`fuzz/fuzz_targets/ply_cloud.rs`) on seeded mutations of valid
/// files, so that it runs with the tests: byte flips, truncations and header edits give a cloud
/// or an error, never a panic, and a cloud read is finite and reads back after a write.
#[test]
fn mutated_ply_files_never_panic() {
    let cloud = PointCloud::with_normals(
        &[[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]],
        &[[0.0, 0.0, 1.0]; 3],
    )
    .expect("lengths");
    let mut binary = Vec::new();
    ply::write_to(&mut binary, &cloud).expect("in memory");
    let ascii = b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty double z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n1 2 3\n4 5 6\n7 8 9\n3 0 1 2\n".to_vec();
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let mut ok = 0;
    for round in 0..3000 {
        let mut bytes = if round % 2 == 0 {
            binary.clone()
        } else {
            ascii.clone()
        };
        match rng.random_range(0..4) {
            0 => {
                let n = rng.random_range(0..bytes.len());
                bytes.truncate(n);
            }
            1 => {
                for _ in 0..rng.random_range(1..4) {
                    let i = rng.random_range(0..bytes.len());
                    bytes[i] = rng.random();
                }
            }
            2 => {
                let i = rng.random_range(0..bytes.len());
                bytes.insert(i, b"0123456789 -.e\nx"[rng.random_range(0..16)]);
            }
            _ => {
                let i = rng.random_range(0..bytes.len());
                bytes.remove(i);
            }
        }
        match read_bytes(&bytes) {
            Ok(c) => {
                ok += 1;
                assert!(c.is_finite());
                let mut again = Vec::new();
                ply::write_to(&mut again, &c).expect("in memory");
                assert_eq!(read_bytes(&again).expect("reads back"), c);
            }
            Err(e) => assert!(e.to_string().starts_with("test.ply: "), "{e}"),
        }
    }
    // Some mutations (a flipped coordinate byte) still read.
    assert!(ok > 0);
}

/// The command's path: two PLY files in, the realization from `--method` and the flags.
#[test]
fn command_registers_two_ply_files() {
    use registration::command::{RegisterArgs, run};
    let (source, target, truth) = common::problem(11);
    let dir = std::env::temp_dir().join(format!("registration-cmd-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let (s, t) = (dir.join("ugv.ply"), dir.join("uav.ply"));
    ply::write(&s, &source).expect("writes");
    ply::write(&t, &target).expect("writes");
    let mut args = RegisterArgs {
        source: s.clone(),
        target: t.clone(),
        method: Method::Shot,
        fgr: false,
        ground_removal: true,
        json: true,
        seed: 1,
    };
    // The defaults are for site-scale maps (2 m radii); the 24 m scene still registers.
    let r = run(&args).expect("registers");
    let (e_t, e_r) = common::errors(&r.matrix(), &truth);
    assert!(e_t < 0.2 && e_r < 2.0, "{e_t} {e_r}");
    let line = serde_json::to_value(&r).expect("serialises");
    let mut keys: Vec<&str> = line
        .as_object()
        .expect("object")
        .keys()
        .map(String::as_str)
        .collect();
    keys.sort_unstable();
    assert_eq!(
        keys,
        ["fitness", "inliers", "rmse_m", "time_ms", "transform"]
    );
    let stages: Vec<&str> = line["time_ms"]
        .as_object()
        .expect("object")
        .keys()
        .map(String::as_str)
        .collect();
    assert_eq!(stages.len(), 6);
    assert_eq!(line["transform"].as_array().map(Vec::len), Some(4));
    args.method = Method::EsfSeg;
    args.fgr = true;
    assert!(matches!(run(&args), Err(Error::InvalidOption(_))));
    args.fgr = false;
    args.target = dir.join("missing.ply");
    assert!(matches!(run(&args), Err(Error::Io { .. })));
    std::fs::remove_dir_all(&dir).expect("cleans up");
}
