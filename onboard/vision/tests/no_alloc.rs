//! detect(), relative_position() and the tracker's steps allocate nothing after construction;
//! neither does the simulated camera's render(). Counted by the runtime's counting allocator.

use std::alloc::System;

use hal::camera::{FisheyeIntrinsics, ObjectColour};
use runtime::alloc_count::{CountingAllocator, thread_allocations};
use sim_hal::down_camera::{DownCamera, DownCameraConfig, Platform, Scene, SceneObject, Shape};
use vision::{Detector, DetectorConfig, ObjectTracker, TrackerConfig, relative_position};

#[global_allocator]
static ALLOCATOR: CountingAllocator<System> = CountingAllocator(System);

#[test]
fn the_per_frame_path_does_not_allocate() {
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
                centre_m: [0.05, 0.0, 0.3],
                yaw_rad: 0.4,
            },
            SceneObject {
                colour: ObjectColour::Black,
                shape: Shape::FlatPlate {
                    side_m: 0.15,
                    thickness_m: 0.004,
                },
                centre_m: [-0.3, 0.2, 0.0],
                yaw_rad: 1.0,
            },
        ],
        platform: Some(Platform {
            centre_m: [0.0, 0.0, 0.0],
            size_m: [0.6, 0.5],
            height_m: 0.3,
        }),
    };
    let config = DownCameraConfig::default();
    let mut cam = DownCamera::new(config, 1);
    let mut frame = vec![0u8; cam.frame_len()];
    let mut detector = Detector::new(&DetectorConfig::default(), &FisheyeIntrinsics::default())
        .expect("default config");
    let mut tracker = ObjectTracker::new(TrackerConfig::default());
    let mut out = heapless::Vec::new();
    let attitude = [0.999, 0.02, -0.03, 0.01];

    let before = thread_allocations();
    let mut found = 0;
    for i in 0..60 {
        let info = cam.render([0.0, 0.01 * i as f64, 1.2], attitude, &scene, &mut frame);
        detector
            .detect(&frame, &info, &mut out)
            .expect("valid frame");
        for d in &out {
            if let Some(p) = relative_position(d.normalized, 0.9, attitude, &config.mount) {
                tracker.predict(0.05);
                tracker.update([p[0], p[1]], 0.02);
                found += 1;
            }
        }
        // A frame of the wrong size is an error, and the error path allocates nothing either.
        let bad = hal::camera::FrameInfo { width: 320, ..info };
        assert!(detector.detect(&frame, &bad, &mut out).is_err());
    }
    let allocations = thread_allocations() - before;
    assert_eq!(allocations, 0, "{allocations} allocations in 60 frames");
    assert!(
        found >= 60,
        "the counted path must run the whole chain; {found} detections"
    );
}
