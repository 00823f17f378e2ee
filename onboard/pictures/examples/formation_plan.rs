//! Plans one random annex A world and draws the plan (SVG or PNG by the extension).
//!
//! `cargo run --release -p pictures --example formation_plan -- [OBSTACLES] [SEED] [cbp|li] [OUT.svg]`

use formation::{Method, PlanConfig, plan, random_world};
use pictures::{FormationPictureOptions, formation_plan_picture};

fn main() {
    let mut args = std::env::args().skip(1);
    let obstacles: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(200);
    let seed: u64 = args.next().and_then(|a| a.parse().ok()).unwrap_or(1);
    let method = match args.next().as_deref() {
        Some("li") => Method::Li,
        _ => Method::Cbp,
    };
    let out = args.next().unwrap_or_else(|| "/tmp/formation.svg".into());
    let result = random_world(obstacles, seed).and_then(|w| {
        let cfg = PlanConfig {
            method,
            seed,
            ..PlanConfig::default()
        };
        plan(&w, &cfg).map(|r| (w, r)).map_err(|e| e.to_string())
    });
    let (world, r) = match result {
        Ok(x) => x,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(2);
        }
    };
    println!(
        "{}: success {} nodes {} iterations {} time {:.3} s, min clearance {:?} m, path {:.1} m",
        method.name(),
        r.success,
        r.nodes,
        r.iterations,
        r.time_s,
        r.min_clearance,
        r.path_length_m
    );
    let picture = formation_plan_picture(&world, Some(&r), &FormationPictureOptions::default());
    if let Err(e) = pictures::write(std::path::Path::new(&out), &picture) {
        eprintln!("cannot write the picture: {e}");
        std::process::exit(1);
    }
}
