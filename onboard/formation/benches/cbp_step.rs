//! Time of one CBP step (QP set-up and Clarabel solve) with 5, 25 and 100 robot-obstacle pairs
//! in range: warm-up, then median and 99th percentile over many steps.

use formation::cbp::{CbpConfig, CbpWorkspace, cbp_step};
use formation::{Obstacle, Pose, Scene, State, World};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use std::time::Instant;

/// A world whose obstacles all sit in the range annulus of the four outer robots (0.52 to
/// 0.78 m from a robot, inside the ~0.8 m range of the range rule, outside the 0.5 m clearance).
fn crowded(count: usize, seed: u64) -> World {
    let formation = World::paper_formation();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut obstacles = Vec::new();
    while obstacles.len() < count {
        let d = &formation[1 + obstacles.len() % 4];
        let a = rng.random_range(0.0..std::f64::consts::TAU);
        let r = rng.random_range(0.52..0.78);
        let (x, y) = (d.x + r * a.cos(), d.y + r * a.sin());
        if formation.iter().all(|f| (f.x - x).hypot(f.y - y) > 0.51) {
            obstacles.push(Obstacle { x, y, r: 0.0 });
        }
    }
    World {
        obstacles,
        start: Pose::new(0.0, 0.0, 0.0),
        goal: Pose::new(5.0, 3.0, 1.0),
        formation,
        clearance: 0.5,
    }
}

fn main() {
    let cfg = CbpConfig::default();
    for count in [5usize, 25, 100] {
        let world = crowded(count, count as u64);
        let target = world.goal;
        let q = State::in_formation(world.start, &world.formation);
        let scene = match Scene::new(world) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("bad bench world: {e}");
                std::process::exit(2);
            }
        };
        let mut ws = CbpWorkspace::new();
        let mut in_range = 0;
        let mut iterations = 0;
        for _ in 0..200 {
            if let Ok(s) = cbp_step(&mut ws, &scene, &q.q, &target, &cfg) {
                in_range = s.obstacles_in_range;
                iterations = s.iterations;
            }
        }
        let runs = 5000;
        let mut times = Vec::with_capacity(runs);
        let mut failures = 0;
        for _ in 0..runs {
            let t = Instant::now();
            let ok = cbp_step(&mut ws, &scene, black_box(&q.q), &target, &cfg).is_ok();
            times.push(t.elapsed().as_secs_f64() * 1e6);
            failures += usize::from(!ok);
        }
        times.sort_by(f64::total_cmp);
        let median = times[runs / 2];
        let p99 = times[runs * 99 / 100];
        println!(
            "cbp_step obstacles_in_range={in_range:3} ipm_iterations={iterations:2} median={median:7.1} us p99={p99:7.1} us \
             failures={failures} rebuilds={}",
            ws.rebuilds()
        );
    }
}
