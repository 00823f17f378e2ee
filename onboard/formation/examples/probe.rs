use formation::*;
use formation::cbp::*;
fn main() {
    let world = World { obstacles: vec![Obstacle { x: 3.0, y: 0.05, r: 0.0 }], start: Pose::new(0.0, 0.0, 0.0), goal: Pose::new(6.0, 0.0, 0.0), formation: World::paper_formation(), clearance: 0.5 };
    let scene = Scene::new(world.clone()).unwrap();
    let mut cfg = CbpConfig::default();
    cfg.horizon_s = 60.0;
    let mut ws = CbpWorkspace::new();
    let start = State::in_formation(world.start, &world.formation);
    let t = std::time::Instant::now();
    let run = run_cbp(&mut ws, &scene, &start, &world.goal, &cfg);
    println!("{:?}", t.elapsed());
    match run {
        Ok(r) => {
            println!("stop {:?} len {} ", r.stop, r.trajectory.len());
            for s in r.trajectory.iter().step_by(5) { let p = s.pose(); let c = (0..5).map(|i| scene.grid().surface_distance(s.robot(i).unwrap())).fold(f64::INFINITY, f64::min); println!("{:.3} {:.3} {:.3} clr {:.4} ferr {:.2e}", p.x, p.y, p.theta, c, formation::state::max_formation_error(&s.q, &world.formation)); }
        }
        Err(e) => println!("err {e}"),
    }
    println!("{:?}", ws);
    for method in [Method::Cbp] {
        for n in [250usize] {
            let w = random_world(n, 1).unwrap();
            let cfg = PlanConfig { method, ..PlanConfig::default() };
            let r = plan(&w, &cfg).unwrap();
            println!("{method:?} {n}: success {} nodes {} it {} time {:.3} cbp {} qp {} clr {:?} ok {} len {:.1} ferr {:.2e} fail {:?}", r.success, r.nodes, r.iterations, r.time_s, r.cbp_runs, r.qp_solves, r.min_clearance.iter().map(|c| (c*1000.0).round()/1000.0).collect::<Vec<_>>(), r.clearance_ok, r.path_length_m, r.max_formation_error_m, r.cbp_failures);
        }
    }
}
