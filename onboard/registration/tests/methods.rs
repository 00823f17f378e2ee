//! Every realization of annex F table I, and ours, recovers a known rigid transform of a synthetic scene
//! (partial overlap, independent samplings, noise) within 0.2 m and 2°, annex F's resolution of
//! the real maps' agreement (§IV-F).

mod common;

use registration::{Method, register};

fn check(method: Method) {
    let (source, target, truth) = common::problem(11);
    let opt = common::options(method);
    let r = register(&source, &target, &opt).unwrap_or_else(|e| panic!("{method}: {e}"));
    let (e_t, e_r) = common::errors(&r.matrix(), &truth);
    eprintln!(
        "{method}: e_t {e_t:.3} m, e_r {e_r:.2}°, inliers {}, fitness {:.2}, rmse {:.3}, {:?}",
        r.inliers, r.fitness, r.rmse_m, r.time_ms
    );
    assert!(e_t < 0.2 && e_r < 2.0, "{method}: e_t {e_t} m, e_r {e_r}°");
    assert!(r.inliers >= 3, "{method}: {} inliers", r.inliers);
    assert!(r.fitness > 0.5, "{method}: fitness {}", r.fitness);
    assert!(r.rmse_m < 0.15, "{method}: rmse {}", r.rmse_m);
    assert!(r.time_ms.total >= r.time_ms.keypoints + r.time_ms.descriptors);
}

#[test]
fn fpfh() {
    check(Method::Fpfh);
}

#[test]
fn fpfh_gr() {
    check(Method::FpfhGr);
}

#[test]
fn fpfh_fgr() {
    check(Method::FpfhFgr);
}

#[test]
fn fpfh_fgr_gr() {
    check(Method::FpfhFgrGr);
}

#[test]
fn shot() {
    check(Method::Shot);
}

#[test]
fn shot_gr() {
    check(Method::ShotGr);
}

#[test]
fn shot_fgr() {
    check(Method::ShotFgr);
}

#[test]
fn shot_fgr_gr() {
    check(Method::ShotFgrGr);
}

#[test]
fn fpfh_seg() {
    check(Method::FpfhSeg);
}

#[test]
fn shot_seg() {
    check(Method::ShotSeg);
}

#[test]
fn esf_seg() {
    check(Method::EsfSeg);
}

/// The same seed gives the same transform, bit for bit, whatever the thread scheduling.
#[test]
fn same_seed_same_result() {
    let (source, target, _) = common::problem(5);
    let opt = common::options(Method::Fpfh);
    let a = register(&source, &target, &opt).expect("registers");
    let b = register(&source, &target, &opt).expect("registers");
    assert_eq!(a.transform, b.transform);
    assert_eq!(a.inliers, b.inliers);
    assert_eq!(a.fitness, b.fitness);
}

/// A map prepared once gives every registration against it the result of registering against
/// the raw map (same options and seed), for key-points and segments; a map prepared for another
/// realization is refused.
/// Ours: gravity-aligned footprints, so the test's few degrees of roll and pitch are left to
/// ICP.
#[test]
fn footprint() {
    check(Method::Footprint);
}

#[test]
fn a_prepared_map_registers_as_the_raw_map_does() {
    use registration::{prepare_map, register_to_map};
    let (source, target, _) = common::problem(5);
    for method in [
        Method::Fpfh,
        Method::ShotGr,
        Method::EsfSeg,
        Method::Footprint,
    ] {
        let opt = common::options(method);
        let map = prepare_map(&target, &opt).expect("prepared");
        assert!(map.features() >= 3 && !map.is_empty(), "{method}");
        let direct = register(&source, &target, &opt).expect("registers");
        let prepared = register_to_map(&source, &map, &opt).expect("registers");
        assert_eq!(direct.transform, prepared.transform, "{method}");
        assert_eq!(direct.inliers, prepared.inliers, "{method}");
        assert!(prepared.time_ms.total >= prepared.time_ms.keypoints);
    }
    let fpfh = prepare_map(&target, &common::options(Method::Fpfh)).expect("prepared");
    let err = register_to_map(&source, &fpfh, &common::options(Method::Shot))
        .expect_err("a map of other options");
    assert!(err.to_string().contains("prepared for fpfh"), "{err}");
}
