//! The whole chain on simulated frames: DownCamera renders, the detector finds the object, eqs.
//! 1-3 localise it; compared with the scene's ground truth over seeded random cases.
//!
//! Prints the measured distributions (`cargo test -p vision --test chain -- --nocapture`).

use hal::camera::{CameraMount, FisheyeIntrinsics, ObjectColour};
use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use sim_hal::down_camera::{DownCamera, DownCameraConfig, Platform, Scene, SceneObject, Shape};
use vision::{Detector, DetectorConfig, relative_position};

const CASES: u64 = 400;

/// One random case: the MAV's pose, the scene and the ground truth.
struct Case {
    position: [f64; 3],
    attitude: [f64; 4],
    /// Base height above the object's (flat-approximated) top plane.
    height: f64,
    scene: Scene,
}

fn random_attitude(rng: &mut ChaCha8Rng, max_tilt_deg: f64) -> [f64; 4] {
    let t = max_tilt_deg.to_radians();
    let q = UnitQuaternion::from_euler_angles(
        rng.random_range(-t..=t),
        rng.random_range(-t..=t),
        rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
    );
    [q.w, q.i, q.j, q.k]
}

fn random_case(seed: u64) -> Case {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let colour =
        [ObjectColour::Red, ObjectColour::Blue, ObjectColour::Black][rng.random_range(0..3)];
    let shape = if rng.random_bool(0.5) {
        Shape::FlatPlate {
            side_m: 0.15,
            thickness_m: 0.004,
        }
    } else {
        Shape::BentPlate {
            side_m: 0.165,
            thickness_m: 0.002,
            bend_deg: 30.0,
            convex: rng.random_bool(0.5),
        }
    };
    let platform = rng.random_bool(0.4).then(|| Platform {
        centre_m: [
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            0.0,
        ],
        size_m: [rng.random_range(0.5..0.8), rng.random_range(0.5..0.8)],
        height_m: rng.random_range(0.2..0.5),
    });
    let (cx, cy, surface) = match platform {
        Some(p) => (
            p.centre_m[0] + rng.random_range(-0.1..0.1),
            p.centre_m[1] + rng.random_range(-0.1..0.1),
            p.top_m(),
        ),
        None => (
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            0.0,
        ),
    };
    let object = SceneObject {
        colour,
        shape,
        centre_m: [cx, cy, surface],
        yaw_rad: rng.random_range(0.0..6.3),
    };
    let height = rng.random_range(0.4..1.5);
    // The MAV hovers near the object, offset by up to 35 % of its height (mostly in view).
    let reach = 0.35 * height;
    let position = [
        cx + rng.random_range(-reach..reach),
        cy + rng.random_range(-reach..reach),
        object.top_height_m() + height,
    ];
    let attitude = random_attitude(&mut rng, 10.0);
    Case {
        position,
        attitude,
        height,
        scene: Scene {
            objects: vec![object],
            platform,
        },
    }
}

/// True when the object's whole footprint (at its top) lies inside the undistorted pinhole
/// image, one down-sampled cell from its edges.
fn fully_in_view(
    case: &Case,
    mount: &CameraMount,
    k: &FisheyeIntrinsics,
    cfg: &DetectorConfig,
) -> bool {
    let o = &case.scene.objects[0];
    let [w, x, y, z] = case.attitude;
    let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
    let cam = Vector3::from(case.position) + q * Vector3::from(mount.offset_body_m);
    let margin = f64::from(cfg.downsample);
    o.footprint_corners().iter().all(|c| {
        let d = q.inverse() * (Vector3::new(c[0], c[1], o.top_height_m()) - cam);
        let v = mount.to_camera([d.x, d.y, d.z]);
        if v[2] <= 0.0 {
            return false;
        }
        let u = cfg.pinhole_focal_px * v[0] / v[2] + (f64::from(k.width) - 1.0) / 2.0;
        let vv = cfg.pinhole_focal_px * v[1] / v[2] + (f64::from(k.height) - 1.0) / 2.0;
        u >= margin
            && vv >= margin
            && u <= f64::from(k.width) - 1.0 - margin
            && vv <= f64::from(k.height) - 1.0 - margin
    })
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn summary(name: &str, errors: &mut [f64]) -> (f64, f64, f64) {
    errors.sort_by(f64::total_cmp);
    let s = (
        percentile(errors, 0.5),
        percentile(errors, 0.95),
        errors.last().copied().unwrap_or(f64::NAN),
    );
    println!(
        "{name:<28} n={:>3}  median {:>6.1} mm  p95 {:>6.1} mm  max {:>6.1} mm",
        errors.len(),
        1e3 * s.0,
        1e3 * s.1,
        1e3 * s.2
    );
    s
}

#[test]
fn render_detect_localise_over_random_cases() {
    let cam_cfg = DownCameraConfig::default();
    let det_cfg = DetectorConfig::default();
    let k = cam_cfg.intrinsics;
    let mut detector = Detector::new(&det_cfg, &k).expect("default config");
    let mut frame = vec![0u8; 3 * (k.width * k.height) as usize];
    let mut out = heapless::Vec::new();

    let (mut in_view_low, mut found_low, mut in_view_high, mut found_high) = (0, 0, 0, 0);
    let mut wrong_colour = 0;
    let mut errors_all = Vec::new();
    let mut errors_by_height: [Vec<f64>; 3] = Default::default();
    let mut misses = Vec::new();
    // One camera for all cases (its set-up is the slow part), reseeded per case so that noise,
    // exposure and the object's gloss are drawn anew.
    let mut camera = DownCamera::new(cam_cfg, 42);
    let mut glossy = 0;
    for seed in 0..CASES {
        let case = random_case(seed);
        camera.reseed(seed);
        glossy += usize::from(camera.is_glossy(0));
        let info = camera.render(case.position, case.attitude, &case.scene, &mut frame);
        detector
            .detect(&frame, &info, &mut out)
            .expect("valid frame");
        let o = case.scene.objects[0];
        wrong_colour += out.iter().filter(|d| d.colour != o.colour).count();
        let in_view = fully_in_view(&case, &cam_cfg.mount, &k, &det_cfg);
        let hit = out.iter().find(|d| d.colour == o.colour);
        if in_view {
            if case.height <= 1.2 {
                in_view_low += 1;
                found_low += usize::from(hit.is_some());
                if hit.is_none() {
                    misses.push((
                        seed,
                        (case.height * 100.0).round() / 100.0,
                        o.colour,
                        matches!(o.shape, Shape::FlatPlate { .. }),
                        case.scene.platform.is_some(),
                        out.len(),
                    ));
                }
            } else {
                in_view_high += 1;
                found_high += usize::from(hit.is_some());
            }
        }
        if let (true, Some(d)) = (in_view, hit) {
            let p = relative_position(d.normalized, case.height, case.attitude, &cam_cfg.mount)
                .expect("an object in view is below the horizon");
            let truth = [
                o.centre_m[0] - case.position[0],
                o.centre_m[1] - case.position[1],
            ];
            let e = ((p[0] - truth[0]).powi(2) + (p[1] - truth[1]).powi(2)).sqrt();
            assert!(
                (p[2] + case.height).abs() < 1e-9,
                "eq. 3's z is minus the height"
            );
            errors_all.push(e);
            errors_by_height[if case.height < 0.8 {
                0
            } else if case.height < 1.2 {
                1
            } else {
                2
            }]
            .push(e);
        }
    }
    let rate_low = found_low as f64 / in_view_low as f64;
    println!(
        "detection rate, footprint fully in view: h <= 1.2 m {found_low}/{in_view_low} = {:.1} %; h > 1.2 m {found_high}/{in_view_high}",
        100.0 * rate_low
    );
    println!("glossy objects: {glossy}/{CASES}");
    println!("missed (seed, height, colour, flat, on platform, detections): {misses:?}");
    println!("horizontal localisation error vs ground truth:");
    let (_, p95, _) = summary("all heights", &mut errors_all);
    summary("h 0.4-0.8 m", &mut errors_by_height[0]);
    summary("h 0.8-1.2 m", &mut errors_by_height[1]);
    summary("h 1.2-1.5 m", &mut errors_by_height[2]);
    assert!(
        in_view_low >= 150,
        "too few in-view cases ({in_view_low}) for the rate to mean much"
    );
    assert!(rate_low >= 0.95, "detection rate {rate_low}");
    assert_eq!(
        wrong_colour, 0,
        "detections of a colour that is not in the scene"
    );
    assert!(
        p95 < P95_BOUND_M,
        "p95 localisation error {p95} m over the bound {P95_BOUND_M} m"
    );
}

/// Regression bound on the p95 horizontal error: measured 8.7 mm over all heights (400 cases,
/// default camera and detector), bound set 1.7 times higher so that honest changes of the
/// simulator's look pass and a broken CoG or eq. 1-3 does not.
const P95_BOUND_M: f64 = 0.015;

#[test]
fn no_false_positives_on_empty_scenes() {
    let cam_cfg = DownCameraConfig::default();
    let k = cam_cfg.intrinsics;
    let mut detector = Detector::new(&DetectorConfig::default(), &k).expect("default config");
    let mut frame = vec![0u8; 3 * (k.width * k.height) as usize];
    let mut out = heapless::Vec::new();
    let mut false_positives = Vec::new();
    let mut darkest = f64::INFINITY;
    let mut camera = DownCamera::new(cam_cfg, 1000);
    for seed in 0..120u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(1000 + seed);
        let platform = rng.random_bool(0.4).then(|| Platform {
            centre_m: [
                rng.random_range(-0.5..0.5),
                rng.random_range(-0.5..0.5),
                0.0,
            ],
            size_m: [0.6, 0.6],
            height_m: rng.random_range(0.2..0.5),
        });
        let position = [
            rng.random_range(-5.0..5.0),
            rng.random_range(-5.0..5.0),
            rng.random_range(0.6..1.8),
        ];
        let attitude = random_attitude(&mut rng, 10.0);
        camera.reseed(1000 + seed);
        let info = camera.render(
            position,
            attitude,
            &Scene {
                objects: vec![],
                platform,
            },
            &mut frame,
        );
        detector
            .detect(&frame, &info, &mut out)
            .expect("valid frame");
        darkest = darkest.min(darkest_block_value(
            &frame,
            k.width as usize,
            k.height as usize,
        ));
        if !out.is_empty() {
            false_positives.push((seed, out.len(), out[0].colour, out[0].area_fraction));
        }
    }
    println!(
        "empty scenes: darkest 8x8 block of the central 75 % has value {darkest:.3} (black threshold {})",
        DetectorConfig::default().black.value[1]
    );
    assert!(
        false_positives.is_empty(),
        "false positives on empty scenes: {false_positives:?}"
    );
}

/// The lowest HSV value of any 8×8 block average in the central 75 % of a frame (where the
/// pinhole image lies): the ground's margin above the black threshold.
fn darkest_block_value(frame: &[u8], w: usize, h: usize) -> f64 {
    let mut darkest = f64::INFINITY;
    for by in (h / 8..h * 7 / 8 - 8).step_by(8) {
        for bx in (w / 8..w * 7 / 8 - 8).step_by(8) {
            let mut sum = [0u32; 3];
            for y in by..by + 8 {
                for x in bx..bx + 8 {
                    for (c, s) in sum.iter_mut().enumerate() {
                        *s += u32::from(frame[3 * (y * w + x) + c]);
                    }
                }
            }
            let v = f64::from(*sum.iter().max().expect("three channels")) / (64.0 * 255.0);
            darkest = darkest.min(v);
        }
    }
    darkest
}

/// The object on a platform moving at 0.1 m/s (§V-D's dynamic experiment), seen at 20 Hz from a
/// MAV hovering 1 m above it with a small attitude wobble: detections localised by eqs. 1-3 and
/// fed to the tracker give the platform's velocity, which the reference lacked (§V-E).
#[test]
fn the_tracker_finds_a_moving_platforms_velocity() {
    let cam_cfg = DownCameraConfig::default();
    let k = cam_cfg.intrinsics;
    let mut detector = Detector::new(&DetectorConfig::default(), &k).expect("default config");
    let mut frame = vec![0u8; 3 * (k.width * k.height) as usize];
    let mut out = heapless::Vec::new();
    let mut camera = DownCamera::new(cam_cfg, 77);
    let dt = 0.05;
    for seed in 0..3u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(500 + seed);
        camera.reseed(500 + seed);
        let heading: f64 = rng.random_range(0.0..6.3);
        let velocity = [0.1 * heading.cos(), 0.1 * heading.sin()];
        let mut platform = Platform {
            centre_m: [0.0, 0.0, 0.0],
            size_m: [0.6, 0.6],
            height_m: 0.3,
        };
        let object = SceneObject {
            colour: ObjectColour::Red,
            shape: Shape::BentPlate {
                side_m: 0.165,
                thickness_m: 0.002,
                bend_deg: 30.0,
                convex: seed % 2 == 0,
            },
            centre_m: [0.0, 0.0, platform.top_m()],
            yaw_rad: rng.random_range(0.0..6.3),
        };
        let mut scene = Scene {
            objects: vec![object],
            platform: Some(platform),
        };
        let mut tracker = vision::ObjectTracker::new(vision::TrackerConfig::default());
        let mav = [0.05, -0.05, object.top_height_m() + 1.0];
        let mut updates = 0;
        for i in 0..100 {
            let t = i as f64 * dt;
            platform.centre_m = [velocity[0] * t, velocity[1] * t, 0.0];
            scene.platform = Some(platform);
            scene.objects[0].centre_m = [velocity[0] * t, velocity[1] * t, platform.top_m()];
            let wobble = 0.03 * (t * 2.0).sin();
            let q = UnitQuaternion::from_euler_angles(wobble, -0.5 * wobble, 0.3);
            let attitude = [q.w, q.i, q.j, q.k];
            let info = camera.render(mav, attitude, &scene, &mut frame);
            detector
                .detect(&frame, &info, &mut out)
                .expect("valid frame");
            if i > 0 {
                tracker.predict(dt);
            }
            if let Some(d) = out.iter().find(|d| d.colour == ObjectColour::Red)
                && let Some(p) = relative_position(d.normalized, 1.0, attitude, &cam_cfg.mount)
            {
                updates += usize::from(tracker.update([mav[0] + p[0], mav[1] + p[1]], 0.01));
            }
        }
        let v = tracker.velocity();
        let ev = ((v[0] - velocity[0]).powi(2) + (v[1] - velocity[1]).powi(2)).sqrt();
        let truth = scene.objects[0].centre_m;
        let p = tracker.position();
        let ep = ((p[0] - truth[0]).powi(2) + (p[1] - truth[1]).powi(2)).sqrt();
        println!(
            "moving platform seed {seed}: {updates}/100 updates, velocity {v:.3?} vs {velocity:.3?} (error {:.1} mm/s), position error {:.1} mm",
            1e3 * ev,
            1e3 * ep
        );
        assert!(
            updates >= 95,
            "seed {seed}: only {updates} accepted detections"
        );
        assert!(ev < 0.02, "seed {seed}: velocity error {ev} m/s");
        assert!(ep < 0.02, "seed {seed}: position error {ep} m");
    }
}
