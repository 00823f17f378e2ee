//! One trial's simulated data: the district and route of its seed, the noise it draws, and the
//! segmented frames of the database and the query views with their odometry.

use nalgebra::{Isometry3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use settings::xview::{XviewMission, XviewSetup};
use sim_hal::semantic::{
    CameraModel, Mount, OdometryConfig, SegmentationNoise, SegmentedFrame, SemanticWorld,
    WorldConfig, aerial_over, ground_trajectory, odometry,
};
use xview::{Intrinsics, SemanticFrame};

/// Frame size of every camera, pixels (the X-View crate's tests use the same: a quarter of the
/// reference's width).
const WIDTH: u32 = 160;
/// Frame height, pixels.
const HEIGHT: u32 = 120;
/// Horizontal field of view, degrees. Our choice: a wide street camera.
const HFOV_DEG: f64 = 90.0;
/// Depth range of a ground camera, m (our choice: far pixels are few and noisy).
const GROUND_RANGE_M: f64 = 80.0;
/// Depth range of the UAV's camera, m (covers the ground from any altitude allowed).
const AERIAL_RANGE_M: f64 = 250.0;
/// Height of the ground robot's camera above its base, m.
const GROUND_CAMERA_HEIGHT_M: f64 = 1.5;

/// What a trial drew from the mission's ranges (the simulator's settings, not X-View's).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct TrialDraw {
    /// The trial's seed.
    pub seed: u64,
    /// Odometry: translation error, fraction of the step.
    pub translation_sigma_frac: f64,
    /// Odometry: yaw error per square-root metre, rad.
    pub yaw_sigma_rad_per_sqrt_m: f64,
    /// Odometry: constant yaw drift, rad per metre.
    pub yaw_bias_rad_per_m: f64,
    /// Odometry: scale error, fraction.
    pub scale_error: f64,
    /// Segmentation: boundary flip probability.
    pub boundary_flip_probability: f64,
    /// Segmentation: objects under this many pixels are missed.
    pub min_instance_pixels: u32,
}

impl TrialDraw {
    /// Draws the trial of `seed` from `m`'s ranges.
    pub fn draw(m: &XviewMission, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x78_7669_6577);
        let mut pick = |r: [f64; 2]| {
            if r[1] > r[0] {
                rng.random_range(r[0]..=r[1])
            } else {
                r[0]
            }
        };
        let o = &m.odometry;
        let s = &m.segmentation;
        let translation_sigma_frac = pick(o.translation_sigma_frac);
        let yaw_sigma_rad_per_sqrt_m = pick(o.yaw_sigma_rad_per_sqrt_m);
        let yaw_bias_rad_per_m = pick(o.yaw_bias_rad_per_m);
        let scale_error = pick(o.scale_error);
        let boundary_flip_probability = pick(s.boundary_flip_probability);
        let px = s.min_instance_pixels.map(f64::from);
        let min_instance_pixels = pick(px).round() as u32;
        Self {
            seed,
            translation_sigma_frac,
            yaw_sigma_rad_per_sqrt_m,
            yaw_bias_rad_per_m,
            scale_error,
            boundary_flip_probability,
            min_instance_pixels,
        }
    }

    fn odometry(&self) -> OdometryConfig {
        OdometryConfig {
            translation_sigma_frac: self.translation_sigma_frac,
            yaw_sigma_rad_per_sqrt_m: self.yaw_sigma_rad_per_sqrt_m,
            yaw_bias_rad_per_m: self.yaw_bias_rad_per_m,
            scale_error: self.scale_error,
        }
    }

    fn segmentation(&self) -> SegmentationNoise {
        SegmentationNoise {
            boundary_flip_probability: self.boundary_flip_probability,
            min_instance_pixels: self.min_instance_pixels as usize,
        }
    }
}

/// One view's frames with their body poses (odometry) and the true body poses.
pub struct Sequence {
    /// Frames and odometry poses, in order.
    pub frames: Vec<(SemanticFrame, Isometry3<f64>)>,
    /// True body poses, world frame.
    pub truth: Vec<Isometry3<f64>>,
}

/// A trial's data.
pub struct Scenario {
    /// The district.
    pub world: SemanticWorld,
    /// The database view; its odometry starts at the true first pose, so its frame is the
    /// world's.
    pub database: Sequence,
    /// The query view; its odometry starts at the identity (it knows nothing of where it is).
    pub query: Sequence,
}

/// A camera looking backwards from the ground robot (SYNTHIA's rear camera).
fn rear_mount() -> Mount {
    let forward = Mount::forward(GROUND_CAMERA_HEIGHT_M, 0.0);
    Mount(Isometry3::rotation(Vector3::z() * std::f64::consts::PI) * forward.0)
}

/// The segmented frame as X-View reads it: classes and depth, never instances.
fn to_xview(frame: &SegmentedFrame, camera: &CameraModel, mount: &Mount) -> SemanticFrame {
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

/// Renders `truth` through `camera` on `mount` with the trial's noise (seeds from `noise_seed`),
/// on two threads (the machine has two cores).
fn render(
    world: &SemanticWorld,
    camera: &CameraModel,
    mount: &Mount,
    truth: &[Isometry3<f64>],
    noise: SegmentationNoise,
    noise_seed: u64,
) -> Vec<SemanticFrame> {
    let half = truth.len().div_ceil(2).max(1);
    std::thread::scope(|scope| {
        let handles: Vec<_> = truth
            .chunks(half)
            .enumerate()
            .map(|(c, chunk)| {
                scope.spawn(move || {
                    let mut seg = SegmentedFrame::new(camera);
                    chunk
                        .iter()
                        .enumerate()
                        .map(|(k, pose)| {
                            world.render(camera, &mount.camera_pose(pose), &mut seg);
                            noise.apply(&mut seg, noise_seed + (c * half + k) as u64);
                            to_xview(&seg, camera, mount)
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| match h.join() {
                Ok(frames) => frames,
                Err(panic) => std::panic::resume_unwind(panic),
            })
            .collect()
    })
}

/// Builds the trial of `draw.seed`.
pub fn scenario(m: &XviewMission, draw: &TrialDraw) -> Scenario {
    let seed = draw.seed;
    let world = SemanticWorld::generate(seed, &WorldConfig::default());
    let route = ground_trajectory(&world, seed.wrapping_add(1000), m.route_m, 1.0);
    let noise = draw.segmentation();
    let odo = draw.odometry();

    let db_spacing = m.database_spacing_m.max(1) as usize;
    let (db_truth, db_camera, db_mount) = match m.setup {
        XviewSetup::AerialGround => (
            aerial_over(&route, m.altitude_m)
                .into_iter()
                .step_by(db_spacing)
                .collect::<Vec<_>>(),
            CameraModel::with_fov(WIDTH, HEIGHT, HFOV_DEG, AERIAL_RANGE_M),
            Mount::down(),
        ),
        XviewSetup::ForwardRear | XviewSetup::AerialInGround => (
            route.iter().step_by(db_spacing).copied().collect(),
            CameraModel::with_fov(WIDTH, HEIGHT, HFOV_DEG, GROUND_RANGE_M),
            Mount::forward(GROUND_CAMERA_HEIGHT_M, 0.0),
        ),
    };
    let db_start = db_truth
        .first()
        .copied()
        .unwrap_or_else(Isometry3::identity);
    let db_odom = odometry(&db_truth, seed.wrapping_add(2000), &odo, db_start);
    let db_frames = render(
        &world,
        &db_camera,
        &db_mount,
        &db_truth,
        noise,
        seed.wrapping_mul(7919).wrapping_add(5000),
    );

    let ground_camera = CameraModel::with_fov(WIDTH, HEIGHT, HFOV_DEG, GROUND_RANGE_M);
    let (q_camera, q_mount) = match m.setup {
        XviewSetup::AerialGround => (ground_camera, Mount::forward(GROUND_CAMERA_HEIGHT_M, 0.0)),
        XviewSetup::ForwardRear => (ground_camera, rear_mount()),
        XviewSetup::AerialInGround => (
            CameraModel::with_fov(WIDTH, HEIGHT, HFOV_DEG, AERIAL_RANGE_M),
            Mount::down(),
        ),
    };
    let spacing = m.query_spacing_m.max(1) as usize;
    let span = m.query_frames as usize * spacing;
    let mut rng = ChaCha8Rng::seed_from_u64(seed.wrapping_add(4000));
    let start = if route.len() > span {
        rng.random_range(0..route.len() - span)
    } else {
        0
    };
    let stretch = &route[start..(start + span).min(route.len())];
    let q_path = match m.setup {
        XviewSetup::AerialInGround => aerial_over(stretch, m.altitude_m),
        XviewSetup::AerialGround | XviewSetup::ForwardRear => stretch.to_vec(),
    };
    let q_truth: Vec<Isometry3<f64>> = q_path.into_iter().step_by(spacing).collect();
    let q_odom = odometry(
        &q_truth,
        seed.wrapping_add(3000),
        &odo,
        Isometry3::identity(),
    );
    let q_frames = render(
        &world,
        &q_camera,
        &q_mount,
        &q_truth,
        noise,
        seed.wrapping_mul(7919).wrapping_add(600_000),
    );
    Scenario {
        world,
        database: Sequence {
            frames: db_frames.into_iter().zip(db_odom).collect(),
            truth: db_truth,
        },
        query: Sequence {
            frames: q_frames.into_iter().zip(q_odom).collect(),
            truth: q_truth,
        },
    }
}
