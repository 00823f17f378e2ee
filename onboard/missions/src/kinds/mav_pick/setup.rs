//! What a `mav_pick` trial is made of: the world drawn from the trial's seed within the
//! mission's ranges, and the device factory that puts the real drivers on it — the MAVLink 2
//! driver (`drivers::mav`) on the stepped autopilot's UDP port, the EPM driver
//! (`drivers::epm`) on the simulated board's serial line, and the down camera with its detector.
//!
//! The controller is told the robot file's calibration; the simulated camera is the truth, off
//! by a seeded calibration error (intrinsics ±1 % focal length and ±2 px principal point, the
//! mount by up to the mission's tilt and offset), so the detector's and eqs. 1-3's priors are
//! never the simulator's settings.

use drivers::epm::{EpmLink, EpmLinkConfig};
use drivers::mav::{MavLink, MavLinkConfig};
use hal::camera::{CameraMount, FisheyeIntrinsics};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use runtime::assemble::{DeviceFactory, unknown_device};
use runtime::hardware::{EPM, EpmEndpoint, MAV, MavEndpoint, PEER, PeerEndpoint};
use runtime::{Endpoint, GraphError, PortBinder};
use settings::graph::DeviceSpec;
use settings::mav_pick::MavPickMission;
use settings::mavlink::MavlinkSettings;
use settings::mission::Goal;
use settings::robot::CameraSettings;
use sim_hal::down_camera::{DownCameraConfig, SceneObject, Shape};
use sim_hal::epm::SimBoardConfig;
use sim_hal::mav::gripper::{BENT_PLATE, FLAT_PLATE};
use sim_hal::mav::world::{
    DropZone, MavLockstep, MavWorld, MavWorldConfig, MovingPlatform, PeerLinkModel, SimDownCamera,
    SimPeerLink, WorldCamera, WorldObject,
};
use sim_hal::mav::{SimAutopilotConfig, WindParams};
use tasks::mav::camera::{DOWN_CAMERA, DownCameraEndpoint};
use vision::detect::{Detector, DetectorConfig};

use hal::camera::ObjectColour;

/// The legs' reach below the base (the pick task's `gripper_reach_m` default, and the world's).
pub const GRIPPER_REACH_M: f64 = 0.15;

/// What one trial drew, for the report.
#[derive(Debug, Clone, serde::Serialize)]
pub struct TrialDraw {
    /// Seed.
    pub seed: u64,
    /// `bent` or `flat`.
    pub shape: String,
    /// Colour.
    pub colour: String,
    /// Mean wind, m/s.
    pub wind_mps: f64,
    /// Platform velocity, m/s.
    pub platform_velocity_mps: [f64; 2],
}

fn pick<'a>(rng: &mut ChaCha8Rng, v: &'a [String]) -> &'a str {
    let i = rng.random_range(0..v.len().max(1));
    v.get(i).map_or("", String::as_str)
}

fn disc(rng: &mut ChaCha8Rng, r: f64) -> [f64; 2] {
    let a = std::f64::consts::TAU * rng.random::<f64>();
    let d = r * rng.random::<f64>().sqrt();
    [d * a.cos(), d * a.sin()]
}

/// A small rotation about a random horizontal axis, as a matrix.
fn tilt(rng: &mut ChaCha8Rng, max_rad: f64) -> [[f64; 3]; 3] {
    let a = std::f64::consts::TAU * rng.random::<f64>();
    let t = max_rad * rng.random::<f64>();
    let (ux, uy) = (a.cos(), a.sin());
    let (s, c) = t.sin_cos();
    let k = 1.0 - c;
    [
        [c + ux * ux * k, ux * uy * k, uy * s],
        [ux * uy * k, c + uy * uy * k, -ux * s],
        [-uy * s, ux * s, c],
    ]
}

fn mat_mul(a: [[f64; 3]; 3], b: [[f64; 3]; 3]) -> [[f64; 3]; 3] {
    core::array::from_fn(|i| core::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
}

/// The world of trial `seed`.
pub fn world(
    m: &MavPickMission,
    goal: &Goal,
    camera: &CameraSettings,
    seed: u64,
) -> Result<(MavWorld, TrialDraw), String> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x6d61_765f_7069_636b);
    let shape_name = pick(&mut rng, &m.objects.shapes).to_string();
    let colour_name = pick(&mut rng, &m.objects.colours).to_string();
    let colour = match colour_name.as_str() {
        "blue" => ObjectColour::Blue,
        "black" => ObjectColour::Black,
        _ => ObjectColour::Red,
    };
    let (grip, shape) = if shape_name == "flat" {
        (
            FLAT_PLATE,
            Shape::FlatPlate {
                side_m: 0.150,
                thickness_m: 0.004,
            },
        )
    } else {
        (
            BENT_PLATE,
            Shape::BentPlate {
                side_m: 0.165,
                thickness_m: 0.002,
                bend_deg: 30.0,
                convex: rng.random::<bool>(),
            },
        )
    };
    let yaw = std::f64::consts::TAU * rng.random::<f64>();
    let platform = m.platform.map(|p| {
        let a = std::f64::consts::TAU * rng.random::<f64>();
        MovingPlatform {
            centre_m: [0.0, 0.0, p.height_m],
            size_m: p.size_m,
            velocity_mps: [p.speed_mps * a.cos(), p.speed_mps * a.sin()],
        }
    });
    let xy = match &platform {
        Some(p) => {
            let r = (p.size_m[0].min(p.size_m[1]) / 2.0 - 0.1).max(0.0);
            disc(&mut rng, r.min(m.placement_radius_m))
        }
        None => disc(&mut rng, m.placement_radius_m),
    };
    let start = disc(&mut rng, m.start_offset_m);
    let wind_a = std::f64::consts::TAU * rng.random::<f64>();
    let wind_v = m.wind.mean_max_mps * rng.random::<f64>();
    // The true camera: the calibration, off by a seeded error.
    let mut truth: FisheyeIntrinsics = camera.intrinsics;
    let f = 1.0 + 0.01 * (2.0 * rng.random::<f64>() - 1.0);
    truth.fx *= f;
    truth.fy *= f;
    truth.cx += 2.0 * (2.0 * rng.random::<f64>() - 1.0);
    truth.cy += 2.0 * (2.0 * rng.random::<f64>() - 1.0);
    let e = m.mount_error;
    let mount = CameraMount {
        rotation_body_from_camera: mat_mul(
            tilt(&mut rng, e.tilt_rad),
            camera.mount.rotation_body_from_camera,
        ),
        offset_body_m: core::array::from_fn(|k| {
            camera.mount.offset_body_m[k] + e.offset_m * (2.0 * rng.random::<f64>() - 1.0)
        }),
    };
    let config = MavWorldConfig {
        autopilot: SimAutopilotConfig {
            wind: WindParams {
                mean_mps: [wind_v * wind_a.cos(), wind_v * wind_a.sin(), 0.0],
                gust_std_mps: m.wind.gust_std_mps,
                gust_tau_s: m.wind.gust_tau_s,
                seed: seed.wrapping_add(1),
            },
            start_m: [xy[0] + start[0], xy[1] + start[1], 0.0],
            ..SimAutopilotConfig::default()
        },
        epm: SimBoardConfig::default(),
        objects: vec![WorldObject {
            grip,
            look: SceneObject {
                colour,
                shape,
                centre_m: [xy[0], xy[1], 0.0],
                yaw_rad: yaw,
            },
            on_platform: platform.is_some(),
        }],
        platform,
        drop_zone: DropZone {
            centre_m: [goal.x, goal.y],
            radius_m: goal.tolerance_m,
        },
        gripper_reach_m: GRIPPER_REACH_M,
        contact_above_m: 0.02,
        contact_below_m: 0.08,
        camera: WorldCamera {
            config: DownCameraConfig {
                intrinsics: truth,
                mount,
                noise_sigma: m.pixel_noise,
                ..DownCameraConfig::default()
            },
            rate_hz: camera.rate_hz,
            seed: seed.wrapping_add(2),
        },
        // The carrier's team link (used by a robot whose graph has a `peer` device): 5 Hz,
        // 0.2 s late, the UGV's own localisation off by 0.1 m (ours: a UGV localised in a
        // shared map over WiFi). Its noise has its own seed: the trial's draws are unchanged.
        peer_link: Some(PeerLinkModel {
            rate_hz: 5.0,
            latency_s: 0.2,
            position_sigma_m: 0.1,
            velocity_sigma_mps: 0.05,
            seed: seed.wrapping_add(3),
        }),
    };
    let draw = TrialDraw {
        seed,
        shape: shape_name,
        colour: colour_name,
        wind_mps: wind_v,
        platform_velocity_mps: platform.map_or([0.0; 2], |p| p.velocity_mps),
    };
    let w = MavWorld::new(config).map_err(|e| format!("the simulated autopilot: {e}"))?;
    Ok((w, draw))
}

/// The devices of a simulated MAV: the real drivers on the world.
pub struct MavDevices {
    /// The world.
    pub world: MavLockstep,
    /// The robot file's link settings (its connection is replaced by the autopilot's port).
    pub mavlink: MavlinkSettings,
    /// The camera's calibration and detector.
    pub camera: CameraSettings,
}

impl DeviceFactory for MavDevices {
    fn device(
        &mut self,
        spec: &DeviceSpec,
        ports: &mut PortBinder<'_>,
    ) -> Result<Box<dyn Endpoint>, GraphError> {
        let err = |reason: String| GraphError {
            key: format!("graph.devices.{}", spec.name),
            reason,
        };
        match spec.kind.as_str() {
            MAV => {
                let addr = self.world.with(None, |w| Some(w.autopilot_addr()));
                let addr = addr.ok_or_else(|| err("the world is busy".into()))?;
                let mut s = self.mavlink.clone();
                s.connection = format!("udpout:{addr}");
                let c = MavLinkConfig::from_settings(&s).map_err(|e| err(e.to_string()))?;
                let link = MavLink::open(c).map_err(|e| err(e.to_string()))?;
                MavEndpoint::bind(link, ports)
            }
            EPM => {
                let line = self.world.with(None, MavWorld::take_epm_link);
                let line = line.ok_or_else(|| err("the board's line is taken".into()))?;
                EpmEndpoint::bind(EpmLink::new(line, EpmLinkConfig::default()), ports)
            }
            DOWN_CAMERA => {
                let dc: DetectorConfig = settings::table_into(self.camera.detector.clone())
                    .map_err(|(k, r)| GraphError {
                        key: format!("camera.detector.{}", k.unwrap_or_default()),
                        reason: r,
                    })?;
                let det = Detector::new(&dc, &self.camera.intrinsics)
                    .map_err(|e| err(format!("the detector: {e}")))?;
                let len = self.world.with(0, |w| w.frame_len());
                DownCameraEndpoint::bind(SimDownCamera(self.world.clone()), det, len, ports)
            }
            PEER => PeerEndpoint::bind(SimPeerLink(self.world.clone()), ports),
            _ => Err(unknown_device(
                spec,
                "simulated MAV",
                &[MAV, EPM, DOWN_CAMERA, PEER],
            )),
        }
    }
}
