//! Plans one random annex A world and writes the picture as SVG.
//!
//! `cargo run --release -p formation --example draw -- [OBSTACLES] [SEED] [cbp|li] [OUT.svg]`

use formation::svg::{SvgOptions, render_svg};
use formation::{Method, PlanConfig, plan, random_world};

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
    if let Err(e) = std::fs::write(&out, render_svg(&world, Some(&r), &SvgOptions::default())) {
        eprintln!("cannot write {out}: {e}");
        std::process::exit(1);
    }
}
