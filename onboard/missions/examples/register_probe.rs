//! Why a registration of the simulated site fails or succeeds: for one trial seed, realization,
//! set-up and sub-map size, the features, the descriptor matches the truth bears out, ICP from
//! the truth (does the data agree with itself?) and the registration's errors.
//!
//! `cargo run --release -p missions --example register_probe -- outdoor|indoor SEED METHOD
//! basic|intermediate|complex SCANS [multibeam|rotating_2d]`

use nalgebra::Vector3;
use registration::icp::{IcpOptions, evaluate, icp};
use registration::normals;
use registration::search::Tree3;
use registration::{
    Method, PointCloud, RegistrationOptions, check_matches, prepare_map, register_to_map,
};
use settings::registration::UgvScanner;
use sim_hal::site::SiteKind;
use sim_hal::site::ugv::{Setup, errors};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if !(5..=6).contains(&args.len()) {
        eprintln!("usage: register_probe outdoor|indoor SEED METHOD SETUP SCANS [SCANNER]");
        std::process::exit(2);
    }
    let kind = if args[0] == "indoor" {
        SiteKind::Indoor
    } else {
        SiteKind::Outdoor
    };
    let seed: u64 = args[1].parse().expect("SEED");
    let method: Method = args[2].parse().expect("METHOD");
    let setup = Setup::ALL
        .into_iter()
        .find(|s| s.name() == args[3])
        .expect("SETUP");
    let n: usize = args[4].parse().expect("SCANS");

    let scanner = match args.get(5).map(String::as_str) {
        None | Some("multibeam") => UgvScanner::Multibeam,
        Some("rotating_2d") => UgvScanner::Rotating2d,
        Some(other) => {
            eprintln!("{other:?}: multibeam or rotating_2d");
            std::process::exit(2);
        }
    };
    let trial = missions::kinds::registration::sweep::Trial::draw(kind, scanner, seed);
    let (source, target) = trial.clouds(setup, n as u32, 5.0);
    let truth = |p: [f64; 3]| trial.run.to_uav(&trial.uav.frame, p);
    println!(
        "seed {seed}: sub-map {} points ({n} scans), target {} points, UAV scale {:.4}",
        source.len(),
        target.len(),
        trial.uav.frame.scale
    );

    let truth_iso = trial.rigid_truth(&source);

    let opt = RegistrationOptions {
        method,
        seed,
        ..RegistrationOptions::default()
    };
    let src = PointCloud::from_points(&source);
    let map = prepare_map(&PointCloud::from_points(&target), &opt).expect("map prepared");
    println!(
        "map: {} points after down-sampling, {} features, prepared in {:.0} ms",
        map.len(),
        map.features(),
        map.time_ms.total
    );
    for within in [1.0, 2.0, 4.0] {
        match check_matches(&src, &map, &opt, &truth, within) {
            Ok(m) => println!(
                "matches within {within} m of the truth: {} of {} ({} source features, {} with a \
                 map feature there; {} map features)",
                m.true_matches, m.matches, m.source_features, m.repeatable, m.map_features
            ),
            Err(e) => println!("matching failed: {e}"),
        }
    }

    let dst = PointCloud::from_points(&target).voxel_down_sample(opt.voxel_m);
    let tree = Tree3::new(&dst.points());
    let s = src.voxel_down_sample(opt.voxel_m);
    for d in [0.3, 0.5, 1.0] {
        let f = evaluate(&s, &tree, &truth_iso, d);
        println!(
            "at the truth: {:.0} % of the sub-map within {d} m of the UAV map (rmse {:.2} m)",
            f.fitness * 100.0,
            f.rmse_m
        );
    }
    // Do the two maps' normals agree where they overlap (axis, and sign)?
    let (ns, nd) = (
        normals::estimate(
            &s,
            &Tree3::new(&s.points()),
            opt.normal_radius_m,
            opt.orient_radius_m,
        ),
        normals::estimate(&dst, &tree, opt.normal_radius_m, opt.orient_radius_m),
    );
    let (mut pairs, mut axis, mut sign) = (0usize, 0usize, 0usize);
    for i in (0..s.len()).step_by(5) {
        let q = truth_iso * nalgebra::Point3::from(s.vector(i).cast::<f64>());
        let q = [q.x as f32, q.y as f32, q.z as f32];
        let Some((j, d2)) = tree.nearest(&q) else {
            continue;
        };
        if d2 > 0.3 * 0.3 {
            continue;
        }
        let a = truth_iso.rotation * Vector3::from(ns.get(i)).cast::<f64>();
        let b = Vector3::from(nd.get(j)).cast::<f64>();
        let c = a.dot(&b);
        pairs += 1;
        axis += usize::from(c.abs() > 0.9);
        sign += usize::from(c > 0.9);
    }
    println!(
        "normals where the maps overlap (within 0.3 m): {pairs} pairs, axes agree (|cos| > 0.9) \
         {:.0} %, signs too {:.0} %",
        100.0 * axis as f64 / pairs.max(1) as f64,
        100.0 * sign as f64 / pairs.max(1) as f64
    );
    let refined = icp(&s, &dst, &tree, truth_iso, &IcpOptions::default());
    let m = refined.to_homogeneous();
    let e = errors(
        &trial.run,
        &trial.uav.frame,
        &source,
        &core::array::from_fn(|i| core::array::from_fn(|j| m[(i, j)])),
    );
    println!(
        "ICP from the truth: e_t {:.2} m, e_r {:.2}°",
        e.0,
        e.1.to_degrees()
    );

    // The same registration with the source taken from the UAV map itself (its points within
    // 0.5 m of the sub-map's true place, moved into the UGV frame): what the UGV saw, in the
    // UAV's modality. If this registers and the LiDAR sub-map does not, the descriptors do not
    // carry across the modalities.
    let inv = truth_iso.inverse();
    let stree = Tree3::new(
        &s.points()
            .iter()
            .map(|p| {
                let q = truth_iso * nalgebra::Point3::new(p[0] as f64, p[1] as f64, p[2] as f64);
                [q.x as f32, q.y as f32, q.z as f32]
            })
            .collect::<Vec<_>>(),
    );
    let same: Vec<[f32; 3]> = target
        .iter()
        .filter(|p| stree.nearest(p).is_some_and(|(_, d2)| d2 <= 0.25))
        .map(|p| {
            let q = inv * nalgebra::Point3::new(p[0] as f64, p[1] as f64, p[2] as f64);
            [q.x as f32, q.y as f32, q.z as f32]
        })
        .collect();
    match register_to_map(&PointCloud::from_points(&same), &map, &opt) {
        Ok(r) => {
            let (e_t, e_r) = errors(&trial.run, &trial.uav.frame, &same, &r.transform);
            println!(
                "UAV points where the UGV saw ({} points) as the source: e_t {e_t:.2} m, e_r \
                 {:.2}°, inliers {}",
                same.len(),
                e_r.to_degrees(),
                r.inliers
            );
        }
        Err(e) => println!("UAV points as the source: no registration: {e}"),
    }
    match register_to_map(&src, &map, &opt) {
        Ok(r) => {
            let (e_t, e_r) = errors(&trial.run, &trial.uav.frame, &source, &r.transform);
            println!(
                "{method}: e_t {e_t:.2} m, e_r {:.2}°, inliers {}, fitness {:.2}, {:.0} ms",
                e_r.to_degrees(),
                r.inliers,
                r.fitness,
                r.time_ms.total
            );
        }
        Err(e) => println!("{method}: no registration: {e}"),
    }
}
