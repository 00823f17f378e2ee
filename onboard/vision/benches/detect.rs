//! One detect() of a 640×480 frame rendered by the simulated down camera (a red bent plate on
//! a platform, a blue and a black plate on the ground), against a baseline in the same run: the
//! same pipeline without the undistortion remap (`undistort = false`: a plain sequential 8×8
//! area average of the frame), so the remap's cost is a ratio that does not depend on the
//! machine.
//!
//! `cargo bench -p vision --bench detect`.

use std::hint::black_box;
use std::time::Instant;

use hal::camera::{FisheyeIntrinsics, ObjectColour};
use sim_hal::down_camera::{DownCamera, DownCameraConfig, Platform, Scene, SceneObject, Shape};
use vision::{Detector, DetectorConfig};

const WARM_UP: usize = 50;
const MEASURED: usize = 1000;

fn bench(name: &str, detector: &mut Detector, frame: &[u8], info: &hal::camera::FrameInfo) -> f64 {
    let mut out = heapless::Vec::new();
    for _ in 0..WARM_UP {
        detector.detect(frame, info, &mut out).expect("valid frame");
    }
    // Per-call times; the median is the figure (the machine is shared), the minimum the call
    // that ran undisturbed.
    let mut times = Vec::with_capacity(MEASURED);
    for _ in 0..MEASURED {
        let start = Instant::now();
        detector
            .detect(black_box(frame), info, &mut out)
            .expect("valid frame");
        black_box(&out);
        times.push(start.elapsed().as_nanos() as f64);
    }
    times.sort_by(f64::total_cmp);
    let (median, min) = (times[times.len() / 2], times[0]);
    println!(
        "detect {name:<34} median {median:>10.0} ns/frame ({:.3} ms), min {:.3} ms, {} detections",
        median / 1e6,
        min / 1e6,
        out.len()
    );
    median
}

fn main() {
    let scene = Scene {
        objects: vec![
            SceneObject {
                colour: ObjectColour::Red,
                shape: Shape::BentPlate {
                    side_m: 0.165,
                    thickness_m: 0.002,
                    bend_deg: 30.0,
                    convex: true,
                },
                centre_m: [0.1, 0.1, 0.3],
                yaw_rad: 0.4,
            },
            SceneObject {
                colour: ObjectColour::Blue,
                shape: Shape::FlatPlate {
                    side_m: 0.15,
                    thickness_m: 0.004,
                },
                centre_m: [-0.35, -0.2, 0.0],
                yaw_rad: 0.1,
            },
            SceneObject {
                colour: ObjectColour::Black,
                shape: Shape::FlatPlate {
                    side_m: 0.15,
                    thickness_m: 0.004,
                },
                centre_m: [0.4, -0.3, 0.0],
                yaw_rad: -0.2,
            },
        ],
        platform: Some(Platform {
            centre_m: [0.1, 0.1, 0.0],
            size_m: [0.6, 0.5],
            height_m: 0.3,
        }),
    };
    let intrinsics = FisheyeIntrinsics::default();
    let mut cam = DownCamera::new(DownCameraConfig::default(), 3);
    let mut frame = vec![0u8; cam.frame_len()];
    let info = cam.render([0.0, 0.0, 1.1], [1.0, 0.0, 0.0, 0.0], &scene, &mut frame);

    let mut detector =
        Detector::new(&DetectorConfig::default(), &intrinsics).expect("default config");
    let full = bench(
        "undistort + downsample + detect",
        &mut detector,
        &frame,
        &info,
    );
    let no_remap = DetectorConfig {
        undistort: false,
        ..DetectorConfig::default()
    };
    let mut baseline = Detector::new(&no_remap, &intrinsics).expect("no-remap config");
    let base = bench("baseline (no undistortion)", &mut baseline, &frame, &info);
    println!("detect ratio full / baseline (medians): {:.2}", full / base);
}
