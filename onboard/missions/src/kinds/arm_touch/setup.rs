//! What an `arm_touch` run is made of: the drivers' configurations from the robot file, the
//! simulated arm from the robot file and this run's surface, and the device factory that puts
//! the real drivers (`arm::driver::CanArm`, `optoforce::Optoforce`) on the simulated bus.

use arm::driver::{CanArm, CanArmConfig};
use canopen::NodeId;
use canopen::drive::{CyclicMode, DriveConfig, DriveScaling};
use hal::clock::secs_to_nanos;
use optoforce::{Optoforce, OptoforceConfig};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use runtime::assemble::{DeviceFactory, unknown_device};
use runtime::hardware::{ARM, ArmEndpoint, FORCE_SENSOR, ForceSensorEndpoint};
use runtime::{Endpoint, GraphError, PortBinder};
use settings::arm_touch::{ArmTouchMission, TouchSim};
use settings::graph::DeviceSpec;
use settings::robot::arm::ArmSettings;
use settings::robot::force_sensor::ForceSensorSettings;
use sim_hal::arm::{ArmLockstep, ArmSpec, ArmWorld, DhRow, SimSensorConfig, Surface};
use sim_hal::can::{BusConfig, SimCanPort, SimDriveConfig};

/// The window of the arm driver's recent bus errors (the guard's limit counts within it).
const BUS_ERROR_WINDOW_NS: u64 = 100_000_000;

/// The joints' driver configuration.
pub fn arm_config(a: &ArmSettings) -> Result<CanArmConfig, String> {
    let mut joints = Vec::new();
    for (k, j) in a.joints.iter().enumerate() {
        let node = NodeId::new(j.node).ok_or(format!("arm.joints[{k}].node"))?;
        let mut c = DriveConfig::new(
            node,
            CyclicMode::Position,
            DriveScaling {
                counts_per_motor_rev: j.counts_per_motor_rev,
                gear_ratio: j.gear_ratio,
                rated_torque_nm: j.rated_torque_nm,
            },
        );
        c.heartbeat_ms = a.canopen.heartbeat_ms;
        c.heartbeat_timeout_ns = u64::from(a.canopen.heartbeat_timeout_ms) * 1_000_000;
        joints.push(c);
    }
    let joints: [DriveConfig; 6] = joints
        .try_into()
        .map_err(|_| "arm.joints: must list 6 joints".to_string())?;
    Ok(CanArmConfig {
        joints,
        recover_after_ns: u64::from(a.canopen.recover_after_ms) * 1_000_000,
        bus_error_window_ns: BUS_ERROR_WINDOW_NS,
    })
}

/// The sensor's driver configuration.
pub fn sensor_config(s: &ForceSensorSettings) -> OptoforceConfig {
    OptoforceConfig {
        layout: s.frame,
        counts_per_n: s.counts_per_n,
        fault_mask: s.fault_mask,
        stale_ns: secs_to_nanos(s.stale_ms * 1e-3),
        lost_ns: secs_to_nanos(s.lost_ms * 1e-3),
    }
}

/// The surface and sensor of one run: the mission's, or drawn from the run's seed.
pub fn run_surface(m: &ArmTouchMission, seed: u64, randomise: bool) -> TouchSim {
    let mut s = m.sim;
    if let (true, Some(e)) = (randomise, &m.evaluation) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5u64.rotate_left(60));
        let (lo, hi) = (e.stiffness_min_npm.ln(), e.stiffness_max_npm.ln());
        s.stiffness_npm = (lo + (hi - lo) * rng.random::<f64>()).exp();
        s.tilt_rad = e.tilt_max_rad * rng.random::<f64>();
        s.tilt_azimuth_rad = std::f64::consts::TAU * rng.random::<f64>();
        s.offset_m = e.offset_max_m * (2.0 * rng.random::<f64>() - 1.0);
    }
    s
}

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] / n, v[1] / n, v[2] / n]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The true surface: the plane through target + offset·a whose normal is −a tilted by the
/// tilt towards the azimuth.
pub fn surface(m: &ArmTouchMission, s: &TouchSim) -> Surface {
    let a = unit(m.approach);
    let helper = if a[0].abs() < 0.9 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let u = unit(cross(a, helper));
    let w = cross(a, u);
    let (sa, ca) = s.tilt_azimuth_rad.sin_cos();
    let dir: [f64; 3] = core::array::from_fn(|k| ca * u[k] + sa * w[k]);
    let (st, ct) = s.tilt_rad.sin_cos();
    let normal = unit(core::array::from_fn(|k| -a[k] * ct + dir[k] * st));
    Surface {
        point: core::array::from_fn(|k| m.target[k] + a[k] * s.offset_m),
        normal,
        stiffness_npm: s.stiffness_npm,
    }
}

/// The simulated arm of one run.
pub fn world(
    arm: &ArmSettings,
    fs: &ForceSensorSettings,
    m: &ArmTouchMission,
    sim: &TouchSim,
    seed: u64,
) -> Result<ArmLockstep, String> {
    let spec = arm_spec(arm, fs, sim, surface(m, sim), seed);
    Ok(ArmLockstep::new(ArmWorld::new(spec)?))
}

/// The simulated arm of `seed`: the robot file's arm with `sim`'s calibration errors and
/// sensor, touching `surface` (unless the world is built with another contact model).
pub fn arm_spec(
    arm: &ArmSettings,
    fs: &ForceSensorSettings,
    sim: &TouchSim,
    surface: Surface,
    seed: u64,
) -> ArmSpec {
    // The true arm is not the robot file's: its DH parameters are off by a seeded calibration
    // error within the mission's bounds.
    let mut cal = ChaCha8Rng::seed_from_u64(seed.wrapping_add(3));
    let (el, ea) = (sim.dh_length_error_m, sim.dh_angle_error_rad);
    let mut off = |e: f64| e * (2.0 * cal.random::<f64>() - 1.0);
    let dh: [DhRow; 6] = core::array::from_fn(|k| {
        let j = &arm.joints[k.min(arm.joints.len() - 1)];
        DhRow {
            a: j.a_m + off(el),
            alpha: j.alpha_rad + off(ea),
            d: j.d_m + off(el),
            theta_offset: j.theta_offset_rad + off(ea),
        }
    });
    let drives: [SimDriveConfig; 6] = core::array::from_fn(|k| {
        let j = &arm.joints[k.min(arm.joints.len() - 1)];
        let mut d = SimDriveConfig::new(j.node, &format!("joint{k}"));
        d.counts_per_motor_rev = j.counts_per_motor_rev;
        d.motor.gear_ratio = j.gear_ratio;
        d.motor.rated_torque_nm = j.rated_torque_nm;
        d.start_rad = arm.home_rad.get(k).copied().unwrap_or(0.0);
        d
    });
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // A zero offset of the unloaded sensor, what its tare removes (our choice: up to ±1 N).
    let offset_n: [f64; 3] = core::array::from_fn(|_| 2.0 * rng.random::<f64>() - 1.0);
    let e = sim.sensitivity_error;
    ArmSpec {
        dh,
        tool_z_m: arm.tool_z_m,
        drives,
        sensor: SimSensorConfig {
            layout: fs.frame,
            counts_per_n: fs.counts_per_n.map(|c| c * (1.0 + e)),
            period_ns: secs_to_nanos(1.0 / fs.rate_hz),
            noise_n: sim.sensor_noise_n,
            drift_n: sim.sensor_drift_n,
            offset_n,
            seed: seed.wrapping_add(1),
        },
        surface,
        bus: BusConfig {
            seed: seed.wrapping_add(2),
            ..BusConfig::default()
        },
    }
}

/// The devices of a simulated arm: the real drivers on the simulated bus.
pub struct ArmDevices {
    /// The world.
    pub world: ArmLockstep,
    /// The joints' driver.
    pub arm: CanArmConfig,
    /// The sensor's driver.
    pub sensor: OptoforceConfig,
}

impl ArmDevices {
    fn port(&self) -> Option<SimCanPort> {
        self.world.with(None, |w| Some(w.port()))
    }
}

impl DeviceFactory for ArmDevices {
    fn device(
        &mut self,
        spec: &DeviceSpec,
        ports: &mut PortBinder<'_>,
    ) -> Result<Box<dyn Endpoint>, GraphError> {
        let busy = || GraphError {
            key: format!("graph.devices.{}", spec.name),
            reason: "the simulated bus is busy".into(),
        };
        match spec.kind.as_str() {
            ARM => ArmEndpoint::bind(CanArm::new(self.port().ok_or_else(busy)?, self.arm), ports),
            FORCE_SENSOR => ForceSensorEndpoint::bind(
                Optoforce::new(self.port().ok_or_else(busy)?, self.sensor),
                ports,
            ),
            _ => Err(unknown_device(spec, "simulated arm", &[ARM, FORCE_SENSOR])),
        }
    }
}
