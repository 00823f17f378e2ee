//! Writes the registration problems of a mission's trials as PLY files, with their truth, for
//! other registration pipelines to be run on the same clouds (`scripts/open3d_registration.py`
//! runs Open3D's and `onboard register` on them and scores both alike).
//!
//! `cargo run --release -p missions --example register_export -- MISSION.toml SETUP SCANS
//! TRIALS OUT_DIR`: for the first TRIALS trials of the mission (its site, scanner and seeds),
//! the sub-map of SCANS scans (`source_<seed>.ply`, UGV frame) and its UAV target in SETUP
//! (`target_<seed>.ply`), and `pairs.json`: per pair the files, the rigid truth (4 × 4,
//! row-major, source into target) and the sub-map's centroid, where annex F's errors are taken.

use std::path::{Path, PathBuf};

use missions::kinds::registration::sweep::Trial;
use missions::kinds::registration::{plan, trials};
use registration::{PointCloud, ply};
use sim_hal::site::ugv::Setup;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() != 5 {
        eprintln!("usage: register_export MISSION.toml SETUP SCANS TRIALS OUT_DIR");
        std::process::exit(2);
    }
    let (mission, _robot) = settings::load_mission(Path::new(&args[0])).unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(2);
    });
    let Some(mut m) = mission.registration.clone() else {
        eprintln!("error: {}: not a registration mission", args[0]);
        std::process::exit(2);
    };
    let setup = Setup::ALL
        .into_iter()
        .find(|s| s.name() == args[1])
        .unwrap_or_else(|| {
            eprintln!("error: {:?}: basic, intermediate or complex", args[1]);
            std::process::exit(2);
        });
    let scans: u32 = args[2].parse().expect("SCANS");
    m.trials = m.trials.min(args[3].parse().expect("TRIALS"));
    m.scans = vec![scans];
    plan(&m).unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(2);
    });
    let out = PathBuf::from(&args[4]);
    std::fs::create_dir_all(&out).expect("OUT_DIR created");
    let drawn: Vec<Trial> = trials(mission.seed, &m).unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(2);
    });
    let mut pairs = Vec::new();
    for t in &drawn {
        let (source, target) = t.clouds(setup, scans, m.crop_margin_m);
        let (s, d) = (
            out.join(format!("source_{}.ply", t.seed)),
            out.join(format!("target_{}.ply", t.seed)),
        );
        ply::write(&s, &PointCloud::from_points(&source)).expect("source written");
        ply::write(&d, &PointCloud::from_points(&target)).expect("target written");
        let truth = t.rigid_truth(&source).to_homogeneous();
        let n = source.len().max(1) as f64;
        let centroid: [f64; 3] =
            core::array::from_fn(|i| source.iter().map(|p| f64::from(p[i])).sum::<f64>() / n);
        pairs.push(serde_json::json!({
            "seed": t.seed,
            "setup": setup.name(),
            "scans": scans,
            "source": s,
            "target": d,
            "source_points": source.len(),
            "target_points": target.len(),
            "truth": (0..4).map(|r| (0..4).map(|c| truth[(r, c)]).collect::<Vec<_>>()).collect::<Vec<_>>(),
            "centroid": centroid,
        }));
        eprintln!(
            "seed {}: {} and {} points",
            t.seed,
            source.len(),
            target.len()
        );
    }
    let doc = serde_json::json!({
        "mission": mission.name,
        "site": m.site,
        "bounds": [m.max_translation_m, m.max_rotation_deg],
        "pairs": pairs,
    });
    std::fs::write(out.join("pairs.json"), doc.to_string()).expect("pairs.json written");
}
