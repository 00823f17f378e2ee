//! The radio planner's decisions on the real scenario-1 mission file, without IPC.

use std::path::Path;

use ipc::{PlanRequest, Point2, Pose2, RadioSample, link_code, plan_status};
use planners::radio_service::{
    PlanPurpose, RadioPlanner, RadioPlannerConfig, RadioPlannerKind, bssid_text, terrain_for,
};

const AP1: [u8; 8] = [2, 0, 0, 0, 0, 1, 0, 0];

fn planner(kind: RadioPlannerKind) -> RadioPlanner {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/missions/rcamp_scenario1.toml");
    let (mission, robot) = settings::load_mission(&path).expect("the scenario-1 mission loads");
    let rc = mission.rcamp.as_ref().expect("it has an [rcamp] section");
    let terrain = terrain_for(&mission, rc, robot.geometry.radius_m).expect("terrain");
    let cfg = RadioPlannerConfig::for_mission(&mission, kind, -95.0).expect("config");
    RadioPlanner::new(cfg, terrain).expect("planner")
}

fn request(seq: u64, from: [f64; 2], to: [f64; 2]) -> PlanRequest {
    PlanRequest {
        seq,
        stamp_ns: 0,
        start: Pose2 {
            x: from[0],
            y: from[1],
            yaw: 0.0,
        },
        goal: Point2 { x: to[0], y: to[1] },
        goal_tolerance_m: 0.5,
    }
}

fn sample(seq: u64, at: [f64; 2], rss: f32, connected: bool) -> RadioSample {
    let mut s = RadioSample {
        seq,
        stamp_ns: seq * 200_000_000,
        pose: Pose2 {
            x: at[0],
            y: at[1],
            yaw: 0.0,
        },
        count: 5,
        link_adapter: 4,
        link_state: if connected {
            link_code::CONNECTED
        } else {
            link_code::DISCONNECTED
        },
        link_bssid: if connected { AP1 } else { [0; 8] },
        ..RadioSample::default()
    };
    s.rss_dbm[4] = rss;
    s.bssid[4] = AP1;
    s
}

#[test]
fn the_terrain_has_the_building_and_a_free_start() {
    let p = planner(RadioPlannerKind::Rcamp);
    assert!(p.terrain().is_obstacle([20.0, 14.0]));
    assert!(p.terrain().is_traversable([4.0, 11.0]));
    assert!(p.terrain().is_traversable([36.0, 11.0]));
}

#[test]
fn survey_legs_are_shortest_paths_and_never_replanned() {
    let mut p = planner(RadioPlannerKind::Rcamp);
    let plan = p.answer(&request(1, [4.0, 11.0], [6.0, 4.0]));
    assert_eq!(plan.status, plan_status::OK);
    assert_eq!(p.issued()[0].purpose, PlanPurpose::Survey);
    for k in 1..=60 {
        let at = [4.0 + 0.1 * k as f64, 11.0 - 0.1 * k as f64];
        assert!(p.on_sample(&sample(k, at, -60.0, true)).is_none());
    }
}

#[test]
fn rcamp_replans_as_the_map_grows_and_repairs_a_lost_link() {
    let mut p = planner(RadioPlannerKind::Rcamp);
    let plan = p.answer(&request(1, [4.0, 11.0], [36.0, 11.0]));
    assert_eq!(plan.status, plan_status::OK);
    let last = plan.path()[plan.len as usize - 1];
    assert!(
        (last.x - 36.0).hypot(last.y - 11.0) < 1.0,
        "ends at the goal: {last:?}"
    );
    // Samples along the west side, connected and getting weaker to the south.
    let mut notice = None;
    for k in 1..=40u64 {
        let at = [4.0, 20.0 - 0.4 * k as f64];
        if let Some(n) = p.on_sample(&sample(k, at, -60.0 - 0.5 * k as f32, true)) {
            notice = Some((k, n));
            break;
        }
    }
    let (k, n) = notice.expect("a replan notice once the map has changed enough");
    assert_eq!(n.status, plan_status::MAP_CHANGED);
    assert_eq!(n.request_seq, 1);
    assert!(p.wmg().layer(&bssid_text(AP1)).is_some_and(|l| l.ready()));
    // Asked again, then the link is lost: a notice, and the next answer is a repair.
    let again = p.answer(&request(2, [4.0, 4.0], [36.0, 11.0]));
    assert_eq!(again.status, plan_status::OK);
    let lost = p.on_sample(&sample(k + 1, [4.0, 3.8], f32::NAN, false));
    assert_eq!(lost.map(|n| n.status), Some(plan_status::MAP_CHANGED));
    let repair = p.answer(&request(3, [4.0, 3.8], [36.0, 11.0]));
    assert_eq!(repair.status, plan_status::OK);
    assert_eq!(
        p.issued().last().map(|i| i.purpose),
        Some(PlanPurpose::Repair)
    );
    // The lost link was taught to the map at the sensitivity floor.
    assert_eq!(p.log().last().map(|m| m.rss_dbm), Some(-95.0));
}

#[test]
fn the_baseline_never_replans_or_repairs() {
    let mut p = planner(RadioPlannerKind::ShortestPath);
    assert_eq!(
        p.answer(&request(1, [4.0, 11.0], [36.0, 11.0])).status,
        plan_status::OK
    );
    for k in 1..=60u64 {
        let at = [4.0, 20.0 - 0.3 * k as f64];
        assert!(
            p.on_sample(&sample(k, at, -60.0 - 0.5 * k as f32, true))
                .is_none()
        );
    }
    assert!(
        p.on_sample(&sample(61, [4.0, 2.0], f32::NAN, false))
            .is_none()
    );
    p.answer(&request(2, [4.0, 2.0], [36.0, 11.0]));
    assert_eq!(
        p.issued().last().map(|i| i.purpose),
        Some(PlanPurpose::Goal)
    );
}
