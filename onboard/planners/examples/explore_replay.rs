//! Replays an explore run's cloud and touches through the exploration planner and shows why a
//! region got its label: the implicit surface's values down a column at the region's centre,
//! and the touches' tactile points near it.
//!
//! `cargo run -p planners --example explore_replay -- MISSION RUN_DIR TAG X Y RADIUS`
//! with the mission file (its `[explore.planner]`) and the files it wrote with `--out`
//! (`TAG_cloud.ply`, `TAG_touchK.json`).

use std::path::Path;

use ipc::{PointCloudMsg, QueryRegion, RegionQueryMsg, TouchReportMsg, cloud_role};
use planners::explore_service::{ExploreState, explore_config};

fn main() -> Result<(), String> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() != 7 {
        return Err("usage: explore_replay MISSION RUN_DIR TAG X Y RADIUS".into());
    }
    let (mission, _) = settings::load_mission(Path::new(&a[1])).map_err(|e| e.to_string())?;
    let m = mission
        .explore
        .ok_or_else(|| format!("{}: no [explore] section", a[1]))?;
    let dir = Path::new(&a[2]);
    let tag = &a[3];
    let num = |s: &str| s.parse::<f64>().map_err(|e| format!("{s}: {e}"));
    let (x, y, r) = (num(&a[4])?, num(&a[5])?, num(&a[6])?);
    let mut state = ExploreState::new(explore_config(&m.planner, m.probe.contact_n));
    let cloud = registration::ply::read(&dir.join(format!("{tag}_cloud.ply")))
        .map_err(|e| e.to_string())?
        .points();
    let mut m = Box::<PointCloudMsg>::default();
    m.seq = 1;
    m.role = cloud_role::SURFACE;
    m.fill(&cloud)?;
    let plan = state.cloud(&m);
    println!("surface: {} points, status {}", cloud.len(), plan.status);
    for t in plan.targets() {
        println!(
            "  target {:?} approach {:?} var {:.2e}",
            t.point, t.approach, t.variance
        );
    }
    for k in 0.. {
        let p = dir.join(format!("{tag}_touch{k}.json"));
        let Ok(text) = std::fs::read_to_string(&p) else {
            break;
        };
        let t: TouchReportMsg = serde_json::from_str(&text).map_err(|e| e.to_string())?;
        let near = t
            .samples()
            .iter()
            .filter(|s| (s.tip[0] - x).hypot(s.tip[1] - y) < r + 0.02)
            .count();
        let ack = state.touch(&t);
        let last = t.samples().last().copied().unwrap_or_default();
        println!(
            "touch {k}: end {}, {} samples ({near} near the region), last tip {:?} force {:?}, status {}",
            t.end,
            t.samples().len(),
            last.tip,
            last.force_n,
            ack.status
        );
    }
    let model = state.model().ok_or("no model")?;
    let reference = model.reference_m();
    println!(
        "reference height {reference:.4} m; GRF at the centre {:?}",
        model.grf().mean_var(x, y)
    );
    for i in -15..=10 {
        let z = reference + 0.01 * f64::from(i);
        let p = model.gpis().predict(&[x, y, z]);
        println!("  z {z:.3}: GPIS mean {:+.3} var {:.3}", p.mean, p.var);
    }
    let q = RegionQueryMsg {
        seq: 9,
        len: 1,
        regions: {
            let mut r0 = [QueryRegion::default(); ipc::MAX_QUERY_REGIONS];
            r0[0] = QueryRegion { x, y, radius_m: r };
            r0
        },
        ..RegionQueryMsg::default()
    };
    println!("label {:?}", state.query(&q).labels());
    Ok(())
}
