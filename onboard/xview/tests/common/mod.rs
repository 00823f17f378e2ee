//! The scenario shared by the localization test and the benchmark: a district of
//! `sim_hal::semantic`, a database graph from a UAV flying a street route at 40 m, and a query
//! sequence from a ground robot driving a stretch of the same route (annex G's Airsim set-up:
//! overlapping trajectories, only an offset in z).

use nalgebra::Isometry3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sim_hal::semantic::{
    CameraModel, Mount, OdometryConfig, SegmentationNoise, SegmentedFrame, SemanticClass,
    SemanticWorld, WorldConfig, aerial_over, ground_trajectory, odometry,
};
use xview::{Intrinsics, SemanticFrame, XViewConfig};

/// Route length flown by the UAV, metres.
pub const ROUTE_M: f64 = 600.0;
/// UAV altitude, metres.
pub const ALTITUDE_M: f64 = 40.0;
/// One database frame every this many metres of route.
pub const DB_SPACING: usize = 5;
/// Query frames, and metres between them.
pub const QUERY_FRAMES: usize = 40;
/// Metres between query frames.
pub const QUERY_SPACING: usize = 2;

/// The six classes annex G keeps on Airsim (§IV-B).
pub fn classes() -> Vec<u8> {
    [
        SemanticClass::Street,
        SemanticClass::Building,
        SemanticClass::Car,
        SemanticClass::Fence,
        SemanticClass::Hedge,
        SemanticClass::Tree,
    ]
    .map(SemanticClass::id)
    .to_vec()
}

/// X-View's configuration for the scenario.
pub fn config() -> XViewConfig {
    XViewConfig::airsim(classes())
}

/// The segmented frame as X-View reads it: classes and depth, never instances.
pub fn to_xview(frame: &SegmentedFrame, camera: &CameraModel, mount: &Mount) -> SemanticFrame {
    SemanticFrame {
        width: frame.width,
        height: frame.height,
        class: frame.class.clone(),
        depth: frame.depth.clone(),
        intrinsics: Intrinsics {
            fx: camera.fx,
            fy: camera.fy,
            cx: camera.cx,
            cy: camera.cy,
        },
        mount: mount.0,
    }
}

/// One scenario: database frames with the UAV's odometry (started at the true pose, so the
/// database frame is the world), query frames with the ground robot's odometry (started at the
/// identity: its frame is unknown to the database) and the query's true last pose.
pub struct Scenario {
    /// Database frames and body poses.
    pub database: Vec<(SemanticFrame, Isometry3<f64>)>,
    /// Query frames and odometry poses.
    pub query: Vec<(SemanticFrame, Isometry3<f64>)>,
    /// True body pose of the last query frame, world (= database) frame.
    pub query_truth: Isometry3<f64>,
}

/// The scenario of `seed`: the world, route, stretch and odometry noise all derive from it.
#[allow(dead_code)] // the benchmark uses only this one
pub fn scenario(seed: u64) -> Scenario {
    scenario_with(seed, seed, None)
}

/// The database built in the world of `database_seed` (a different district than the query's
/// for a negative control), and segmentation noise on every frame if given.
pub fn scenario_with(seed: u64, database_seed: u64, noise: Option<SegmentationNoise>) -> Scenario {
    let world = SemanticWorld::generate(seed, &WorldConfig::default());
    let route = ground_trajectory(&world, 1000 + seed, ROUTE_M, 1.0);
    let db_world = SemanticWorld::generate(database_seed, &WorldConfig::default());
    let db_route = ground_trajectory(&db_world, 1000 + database_seed, ROUTE_M, 1.0);

    let air_cam = CameraModel::with_fov(160, 120, 90.0, 200.0);
    let air_mount = Mount::down();
    let air_truth: Vec<Isometry3<f64>> = aerial_over(&db_route, ALTITUDE_M)
        .into_iter()
        .step_by(DB_SPACING)
        .collect();
    let air_odom = odometry(
        &air_truth,
        2000 + seed,
        &OdometryConfig::default(),
        air_truth[0],
    );
    let mut seg = SegmentedFrame::new(&air_cam);
    let database = air_truth
        .iter()
        .zip(&air_odom)
        .enumerate()
        .map(|(k, (truth, odom))| {
            db_world.render(&air_cam, &air_mount.camera_pose(truth), &mut seg);
            if let Some(n) = noise {
                n.apply(&mut seg, 5000 + k as u64);
            }
            (to_xview(&seg, &air_cam, &air_mount), *odom)
        })
        .collect();

    let ground_cam = CameraModel::with_fov(160, 120, 90.0, 80.0);
    let ground_mount = Mount::forward(1.5, 0.0);
    let span = QUERY_FRAMES * QUERY_SPACING;
    let mut rng = ChaCha8Rng::seed_from_u64(4000 + seed);
    let start = rng.random_range(0..route.len() - span);
    let truth: Vec<Isometry3<f64>> = route[start..start + span]
        .iter()
        .step_by(QUERY_SPACING)
        .copied()
        .collect();
    let odom = odometry(
        &truth,
        3000 + seed,
        &OdometryConfig::default(),
        Isometry3::identity(),
    );
    let mut seg = SegmentedFrame::new(&ground_cam);
    let query = truth
        .iter()
        .zip(&odom)
        .enumerate()
        .map(|(k, (t, o))| {
            world.render(&ground_cam, &ground_mount.camera_pose(t), &mut seg);
            if let Some(n) = noise {
                n.apply(&mut seg, 6000 + k as u64);
            }
            (to_xview(&seg, &ground_cam, &ground_mount), *o)
        })
        .collect();
    Scenario {
        database,
        query,
        query_truth: *truth.last().unwrap_or(&Isometry3::identity()),
    }
}
