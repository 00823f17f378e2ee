//! temporary tuning probe
use formation::*;
fn env(k: &str, d: f64) -> f64 { std::env::var(k).ok().and_then(|v| v.parse().ok()).unwrap_or(d) }
fn main() {
    let mut cfg = PlanConfig { keep_tree: false, ..PlanConfig::default() };
    cfg.cbp.k_obstacle = env("KC", 5.0);
    cfg.cbp.k_formation = env("KB", 5.0);
    cfg.cbp.q_robot = env("QR", 0.02);
    cfg.cbp.stall_window = env("WIN", 5.0) as usize;
    if env("SQ", 0.0) > 0.0 { cfg.cbp.formation = cbp::FormationConstraint::Squared; }
    if env("LI", 0.0) > 0.0 { cfg.method = Method::Li; }
    if env("BI", 0.0) > 0.0 { cfg.variant = Variant::BiRrt; }
    if env("STAR", 0.0) > 0.0 { cfg.variant = Variant::RrtStar; }
    let n = env("N", 250.0) as usize;
    cfg.max_nodes = env("MAXN", 200000.0) as usize;
    let s0 = env("S0", 1000.0) as u64;
    let runs = env("RUNS", 5.0) as u64;
    let (mut ok, mut nodes, mut time, mut it, mut qps) = (0, 0.0, 0.0, 0.0, 0.0);
    for s in s0..s0 + runs {
        let w = random_world(n, s).unwrap();
        cfg.seed = s;
        let r = plan(&w, &cfg).unwrap();
        if r.success { ok += 1; nodes += r.nodes as f64; time += r.time_s; it += r.iterations as f64; qps += r.qp_solves as f64; }
        eprintln!("seed {s}: {} nodes {} it {} t {:.2} cbp {} qp {} fail {:?} clr_ok {} ferr {:.1e}", r.success, r.nodes, r.iterations, r.time_s, r.cbp_runs, r.qp_solves, r.cbp_failures, r.clearance_ok, r.max_formation_error_m);
    }
    let k = ok.max(1) as f64;
    println!("n {n} ok {ok}/{runs} nodes {:.1} it {:.1} time {:.3} qp {:.0} us/qp~{:.1}", nodes / k, it / k, time / k, qps / k, 1e6 * time / qps.max(1.0));
}
