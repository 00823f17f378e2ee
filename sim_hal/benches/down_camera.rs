//! One 640×480 frame of the simulated down camera: the ground only, and the ground with a
//! platform and three plates (two glossy-capable bent plates and a flat one) in view.
//!
//! `cargo bench -p sim_hal --bench down_camera`.

use std::hint::black_box;
use std::time::Instant;

use hal::camera::ObjectColour;
use sim_hal::down_camera::{DownCamera, DownCameraConfig, Platform, Scene, SceneObject, Shape};

const WARM_UP: usize = 10;
const MEASURED: usize = 100;

fn bench(name: &str, scene: &Scene) {
    let mut cam = DownCamera::new(DownCameraConfig::default(), 7);
    let mut frame = vec![0u8; cam.frame_len()];
    let attitude = [0.998, 0.04, -0.03, 0.02];
    for i in 0..WARM_UP {
        cam.render(
            [0.0, 0.0, 1.0 + i as f64 * 1e-3],
            attitude,
            scene,
            &mut frame,
        );
    }
    // Per-frame times, median and minimum: the machine is shared; the minimum is the frame that
    // ran undisturbed.
    let mut times = Vec::with_capacity(MEASURED);
    for i in 0..MEASURED {
        let start = Instant::now();
        let info = cam.render(
            black_box([0.0, 0.0, 1.0 + i as f64 * 1e-3]),
            attitude,
            scene,
            &mut frame,
        );
        black_box((info, &frame));
        times.push(start.elapsed().as_nanos() as f64);
    }
    times.sort_by(f64::total_cmp);
    let (median, min) = (times[times.len() / 2], times[0]);
    println!(
        "down_camera {name:<26} median {median:>10.0} ns/frame ({:.2} ms), min {:.2} ms over {MEASURED} frames",
        median / 1e6,
        min / 1e6
    );
}

fn main() {
    bench("ground only", &Scene::default());
    let bent = |colour, x, convex| SceneObject {
        colour,
        shape: Shape::BentPlate {
            side_m: 0.165,
            thickness_m: 0.002,
            bend_deg: 30.0,
            convex,
        },
        centre_m: [x, 0.1, 0.3],
        yaw_rad: 0.4,
    };
    let scene = Scene {
        objects: vec![
            bent(ObjectColour::Red, 0.1, true),
            bent(ObjectColour::Blue, -0.15, false),
            SceneObject {
                colour: ObjectColour::Black,
                shape: Shape::FlatPlate {
                    side_m: 0.15,
                    thickness_m: 0.004,
                },
                centre_m: [0.3, -0.3, 0.0],
                yaw_rad: -0.2,
            },
        ],
        platform: Some(Platform {
            centre_m: [0.0, 0.1, 0.0],
            size_m: [0.6, 0.5],
            height_m: 0.3,
        }),
    };
    bench("platform + three plates", &scene);
}
