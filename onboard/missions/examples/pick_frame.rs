//! Debug: render trial SEED's first view at height H and run the detector.
use hal::camera::FrameInfo;
use sim_hal::down_camera::{DownCamera, Scene};
use vision::detect::{Detector, DetectorConfig};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mission = std::path::Path::new(&args[1]);
    let seed: u64 = args[2].parse().expect("seed");
    let h: f64 = args[3].parse().expect("h");
    let (m, robot) = settings::load_mission(mission).expect("mission");
    let cam = robot.camera.clone().expect("camera");
    let (w, draw) = missions::kinds::mav_pick::setup::world(
        m.mav_pick.as_ref().expect("pick"),
        &m.goals[0],
        &cam,
        seed,
    )
    .expect("world");
    println!("{draw:?}");
    let cfg = w.config().clone();
    let start = cfg.autopilot.start_m;
    let mut dc = DownCamera::new(cfg.camera.config, cfg.camera.seed);
    let scene = Scene {
        objects: cfg.objects.iter().map(|o| o.look).collect(),
        platform: None,
    };
    println!("object {:?} start {:?}", cfg.objects[0].look, start);
    let mut buf = vec![0u8; dc.frame_len()];
    let info: FrameInfo = dc.render(
        [start[0], start[1], h],
        [1.0, 0.0, 0.0, 0.0],
        &scene,
        &mut buf,
    );
    let dcfg: DetectorConfig = settings::table_into(cam.detector.clone()).expect("det");
    let mut det = Detector::new(&dcfg, &cam.intrinsics).expect("detector");
    let mut out = heapless::Vec::new();
    det.detect(&buf, &info, &mut out).expect("detect");
    println!("{:?}", out);
    let mut f = format!("P6\n{} {}\n255\n", info.width, info.height).into_bytes();
    f.extend_from_slice(&buf);
    std::fs::write("/tmp/pick_frame.ppm", f).expect("write");
}
