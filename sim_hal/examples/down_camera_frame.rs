//! Writes one frame of the simulated down camera as a binary PPM, to look at what the detector
//! sees: a red bent plate on a platform, a blue and a black plate on the ground.
//!
//! `cargo run -p sim_hal --example down_camera_frame -- [OUT.ppm] [HEIGHT_M]`

use hal::camera::ObjectColour;
use sim_hal::down_camera::{DownCamera, DownCameraConfig, Platform, Scene, SceneObject, Shape};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().unwrap_or_else(|| "down_camera.ppm".to_owned());
    let height: f64 = args.next().map(|h| h.parse()).transpose()?.unwrap_or(1.1);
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
    let config = DownCameraConfig::default();
    let mut camera = DownCamera::new(config, 3);
    let mut frame = vec![0u8; camera.frame_len()];
    let info = camera.render([0.0, 0.0, height], [1.0, 0.0, 0.0, 0.0], &scene, &mut frame);
    let mut ppm = format!("P6 {} {} 255\n", info.width, info.height).into_bytes();
    ppm.extend_from_slice(&frame);
    std::fs::write(&path, ppm)?;
    println!(
        "wrote {path} ({}x{}, base at {height} m)",
        info.width, info.height
    );
    Ok(())
}
