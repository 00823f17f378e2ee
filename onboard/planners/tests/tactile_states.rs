//! The tactile planners' states on synthetic messages: a table with a gap gets a target in the
//! gap, a touch that finds a hole there makes the query say hole; and every malformed or
//! out-of-order message gets a status that names what was wrong, never a panic.

use ipc::{
    MAX_QUERY_REGIONS, PointCloudMsg, QueryRegion, RegionQueryMsg, TouchReportMsg, TouchSampleMsg,
    cloud_role, region_label, tactile_status, touch_end,
};
use planners::deform_service::DeformState;
use planners::explore_service::{ExploreState, explore_config};
use settings::tactile::{DeformPlanner, ExplorePlanner};

const TABLE_Z: f32 = 0.15;
const GAP: [f32; 2] = [0.0, -0.5];

/// A 0.4 × 0.4 m table at 6 mm spacing with a 10 cm square without points around `GAP`.
fn table_with_gap() -> Box<PointCloudMsg> {
    let mut points = Vec::new();
    for i in 0..67 {
        for j in 0..67 {
            let (x, y) = (-0.2 + 0.006 * i as f32, -0.7 + 0.006 * j as f32);
            if (x - GAP[0]).abs() < 0.05 && (y - GAP[1]).abs() < 0.05 {
                continue;
            }
            // A little relief so the kernel fit has something to see (±1 mm).
            let z = TABLE_Z + 0.001 * ((i * 7 + j * 13) % 3) as f32 - 0.001;
            points.push([x, y, z]);
        }
    }
    let mut m = Box::<PointCloudMsg>::default();
    m.seq = 1;
    m.role = cloud_role::SURFACE;
    m.fill(&points).expect("fits");
    m
}

fn planner() -> ExplorePlanner {
    ExplorePlanner {
        min_area_m2: 0.0002,
        max_targets: 4,
        min_separation_m: 0.04,
        classifier_threshold_m: 0.02,
        iso_spacing_m: 0.01,
    }
}

/// A descent from 3 cm above the table to 8 cm below it at `at`, no contact (a hole).
fn descent(seq: u64, at: [f64; 2]) -> Box<TouchReportMsg> {
    let samples: Vec<TouchSampleMsg> = (0..=110)
        .map(|k| TouchSampleMsg {
            t_ns: k * 5_000_000,
            tip: [at[0], at[1], 0.18 - 0.001 * k as f64],
            force_n: [0.0, 0.0, 0.02],
        })
        .collect();
    let mut t = Box::<TouchReportMsg>::default();
    t.seq = seq;
    t.end = touch_end::NO_CONTACT;
    t.target_point = [at[0], at[1], 0.15];
    t.approach = [0.0, 0.0, -1.0];
    t.fill(&samples);
    t
}

fn query(seq: u64, x: f64, y: f64, r: f64) -> RegionQueryMsg {
    let mut regions = [QueryRegion::default(); MAX_QUERY_REGIONS];
    regions[0] = QueryRegion { x, y, radius_m: r };
    RegionQueryMsg {
        seq,
        len: 1,
        reserved: 0,
        regions,
    }
}

#[test]
fn a_gap_gets_a_target_and_a_touch_that_finds_no_bottom_makes_it_a_hole() {
    let mut s = ExploreState::new(explore_config(&planner(), 0.5));
    let plan = s.cloud(&table_with_gap());
    assert_eq!(plan.status, tactile_status::OK);
    let first = plan.targets().first().expect("a target");
    let in_gap = |p: [f64; 3]| {
        (p[0] - f64::from(GAP[0])).abs() < 0.05 && (p[1] - f64::from(GAP[1])).abs() < 0.05
    };
    assert!(in_gap(first.point), "{first:?}");
    assert!(first.approach[2] < -0.9, "{first:?}");
    let before = s.query(&query(2, 0.0, -0.5, 0.02));
    assert_eq!(
        before.labels()[0].label,
        region_label::FLAT,
        "unseen: interpolated flat"
    );
    // Three descents without contact across the gap.
    for (k, at) in [[0.0, -0.5], [-0.02, -0.48], [0.02, -0.52]]
        .iter()
        .enumerate()
    {
        let ack = s.touch(&descent(3 + k as u64, *at));
        assert_eq!(ack.status, tactile_status::OK);
        assert_eq!(ack.request_seq, 3 + k as u64);
    }
    let after = s.query(&query(9, 0.0, -0.5, 0.02));
    let l = after.labels()[0];
    assert_eq!(l.label, region_label::HOLE, "{l:?}");
    assert!(l.height_m < l.table_m - 0.02, "{l:?}");
    // The table away from the gap stays flat.
    let table = s.query(&query(10, -0.15, -0.65, 0.02));
    assert_eq!(table.labels()[0].label, region_label::FLAT);
}

#[test]
fn malformed_and_early_messages_are_refused_by_status() {
    let mut s = ExploreState::new(explore_config(&planner(), 0.5));
    assert_eq!(
        s.touch(&descent(1, [0.0, -0.5])).status,
        tactile_status::NO_SURFACE
    );
    assert_eq!(
        s.query(&query(2, 0.0, -0.5, 0.02)).status,
        tactile_status::NO_SURFACE
    );
    let mut wrong_role = table_with_gap();
    wrong_role.role = cloud_role::DEFORMED;
    assert_eq!(s.cloud(&wrong_role).status, tactile_status::BAD_REQUEST);
    let mut empty = Box::<PointCloudMsg>::default();
    empty.seq = 4;
    empty.role = cloud_role::SURFACE;
    assert_eq!(s.cloud(&empty).status, tactile_status::FAILED);
    assert_eq!(s.cloud(&table_with_gap()).status, tactile_status::OK);
    let mut nan = descent(5, [0.0, -0.5]);
    nan.samples[3].tip[2] = f64::NAN;
    assert_eq!(s.touch(&nan).status, tactile_status::BAD_REQUEST);
    assert_eq!(
        s.query(&query(6, 0.0, -0.5, -1.0)).status,
        tactile_status::BAD_REQUEST
    );
    assert_eq!(
        s.query(&query(7, f64::INFINITY, -0.5, 0.02)).status,
        tactile_status::BAD_REQUEST
    );
}

fn deform_planner() -> DeformPlanner {
    DeformPlanner {
        variance_threshold: 0.06,
        beta_prior_sd: 0.3,
        beta_length_m: 0.2,
        beta_noise_sd: 0.05,
        first_push_m: [0.0, 0.0],
        grid_m: 0.005,
        roi_half_m: 0.06,
        tactile_points: 10,
        beta_samples: 20,
        cluster: 3,
        quadratic: true,
        region_gap: 0.15,
        max_pushes: 8,
    }
}

#[test]
fn the_beta_field_planner_starts_at_the_centre_and_refuses_out_of_order_messages() {
    let mut s = DeformState::new(deform_planner(), 1);
    let mut deformed = table_with_gap();
    deformed.seq = 2;
    deformed.role = cloud_role::DEFORMED;
    assert_eq!(
        s.cloud(&deformed).status,
        tactile_status::BAD_REQUEST,
        "no push yet"
    );
    let plan = s.cloud(&table_with_gap());
    assert_eq!(plan.status, tactile_status::OK);
    let t = plan.targets().first().expect("the first push");
    // The surface's centre (its points' bounds, inside the margin), on its top.
    assert!(
        (t.point[0] - 0.0).abs() < 0.01 && (t.point[1] + 0.502).abs() < 0.01,
        "{t:?}"
    );
    assert!((t.point[2] - f64::from(TABLE_Z)).abs() < 0.005, "{t:?}");
    assert!((plan.max_variance - 0.09).abs() < 1e-9);
    // A push the arm could not make: answered at once, with another target away from it.
    let mut failed = Box::<TouchReportMsg>::default();
    failed.seq = 3;
    failed.end = touch_end::ABORTED;
    failed.target_point = t.point;
    failed.approach = t.approach;
    let next = s.touch(&failed).expect("answered without a cloud");
    assert_eq!(next.request_seq, 3);
    let n = next.targets().first().expect("another target");
    assert!(
        (n.point[0] - t.point[0]).hypot(n.point[1] - t.point[1]) > 0.05,
        "{n:?}"
    );
    // A held push without samples cannot be estimated.
    let mut held = Box::<TouchReportMsg>::default();
    held.seq = 4;
    held.end = touch_end::HELD;
    assert!(s.touch(&held).is_none(), "kept for its cloud");
    deformed.seq = 5;
    assert_eq!(s.cloud(&deformed).status, tactile_status::BAD_REQUEST);
    assert!(s.pushes().is_empty());
}
