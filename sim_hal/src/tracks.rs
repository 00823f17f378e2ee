//! The simulated UGV's tracks over CANopen: two simulated CiA 402 drives on a simulated bus,
//! commanded by the real driver through a controller port; the world's kinematics take their
//! sprocket speeds, with the simulator's own true slip (seeded, not the robot file's prior).
//! The mission's CAN fault scripts (bus-off, a blocked track, corrupted frames) run here.

use hal::Nanos;
use hal::clock::secs_to_nanos;
use settings::canopen::{CanFaults, Track};
use settings::{MissionConfig, RobotConfig};

use crate::can::motor::MotorParams;
use crate::can::{
    BusConfig, NodeHandle, SharedCanNetwork, SimCanNetwork, SimCanPort, SimDrive, SimDriveConfig,
};
use crate::noise::Gaussian;

/// Rolling resistance of a track at the motor shaft, N·m (our number: a 100 kg robot, rolling
/// coefficient 0.05, 0.09 m sprocket, 50:1 gear: 0.044 N·m, rounded).
const ROLLING_LOAD_NM: f64 = 0.05;

/// A blocked track at the motor shaft, N·m: twice the drive's current limit (0.96 N·m).
const BLOCKED_LOAD_NM: f64 = 2.0;

/// Figures of the simulated bus.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BusFigures {
    /// Bit rate, bit/s.
    pub bit_rate: u32,
    /// Mean load since the start.
    pub load_mean: f64,
    /// Load over the last window.
    pub load_last: f64,
    /// Frame latency (queued to delivered), 99th percentile, ns.
    pub latency_p99_ns: Nanos,
    /// Longest latency, ns.
    pub latency_max_ns: Nanos,
    /// Frames delivered.
    pub frames: u64,
    /// Frames corrupted by the fault script.
    pub corrupted: u64,
    /// Error frames.
    pub error_frames: u64,
    /// Bus-offs.
    pub bus_offs: u64,
}

/// The bus of `robot`'s tracks with its two simulated drives (left, right), seeded by `seed`;
/// `None` without `devices.canopen`.
pub fn build_network(robot: &RobotConfig, seed: u64) -> Option<(SimCanNetwork, [NodeHandle; 2])> {
    let c = robot.devices.canopen.as_ref()?;
    let t = &c.tracks;
    let mut net = SimCanNetwork::new(BusConfig {
        bit_rate: c.bit_rate,
        seed: seed ^ 0x6361_6e62,
        ..BusConfig::default()
    });
    let mut nodes = [NodeHandle(0); 2];
    for (k, (node, name)) in [(t.left_node, "left track"), (t.right_node, "right track")]
        .into_iter()
        .enumerate()
    {
        let mut cfg = SimDriveConfig::new(node, name);
        cfg.counts_per_motor_rev = t.counts_per_motor_rev;
        cfg.motor = MotorParams {
            gear_ratio: t.gear_ratio,
            ..MotorParams::default()
        };
        let mut d = SimDrive::new(cfg).ok()?;
        d.set_load_nm(ROLLING_LOAD_NM);
        nodes[k] = net.add_device(Box::new(d));
    }
    Some((net, nodes))
}

/// The two simulated track drives and their bus.
pub struct SimTracks {
    net: SharedCanNetwork,
    nodes: [NodeHandle; 2],
    controller: Option<NodeHandle>,
    gear_ratio: f64,
    radius_m: f64,
    width_m: f64,
    slip: f64,
    slip_noise: f64,
    noise: Gaussian,
    faults: CanFaults,
    bus_off_done: bool,
    blocked: bool,
    corrupting: bool,
}

impl SimTracks {
    /// The tracks of `robot` (`None` without `devices.canopen`) in `mission`'s world.
    pub fn new(mission: &MissionConfig, robot: &RobotConfig) -> Option<Self> {
        let t = &robot.devices.canopen.as_ref()?.tracks;
        let (net, nodes) = build_network(robot, mission.seed)?;
        Some(Self {
            net: SharedCanNetwork::new(net),
            nodes,
            controller: None,
            gear_ratio: t.gear_ratio,
            radius_m: t.sprocket_radius_m,
            width_m: robot.geometry.track_width_m,
            slip: mission.can.track_slip,
            slip_noise: mission.can.track_slip_noise,
            noise: Gaussian::new(mission.seed ^ 0x736c_6970),
            faults: mission.can.faults,
            bus_off_done: false,
            blocked: false,
            corrupting: false,
        })
    }

    /// The controller's port on the bus (set-up; the fault script's bus-off hits it).
    pub fn port(&mut self) -> SimCanPort {
        let p = self.net.port();
        self.controller = Some(p.node());
        p
    }

    /// The network (statistics, tests' fault injection).
    pub fn network(&self) -> &SharedCanNetwork {
        &self.net
    }

    /// The drive of `track` (ground truth, fault injection), between cycles.
    pub fn with_drive<R>(
        &self,
        track: Track,
        fallback: R,
        f: impl FnOnce(&mut SimDrive) -> R,
    ) -> R {
        let node = self.nodes[track as usize];
        self.net
            .with(None, |n| n.device_mut::<SimDrive>(node).map(f))
            .unwrap_or(fallback)
    }

    /// Runs the fault script and the bus to `now`; the body twist (v, ω) the tracks give.
    pub fn step_to(&mut self, now: Nanos) -> (f64, f64) {
        self.script(now);
        self.net.step_to(now);
        let mut w = [0.0; 2];
        for (k, wk) in w.iter_mut().enumerate() {
            let node = self.nodes[k];
            let gear = self.gear_ratio;
            *wk = self
                .net
                .with(None, |n| {
                    n.device_mut::<SimDrive>(node)
                        .map(|d| d.motor().omega_radps / gear)
                })
                .unwrap_or(0.0);
        }
        let slip = |g: &mut Gaussian| (self.slip + self.slip_noise * g.sample()).clamp(0.0, 0.9);
        let vl = (1.0 - slip(&mut self.noise)) * self.radius_m * w[0];
        let vr = (1.0 - slip(&mut self.noise)) * self.radius_m * w[1];
        (0.5 * (vl + vr), (vr - vl) / self.width_m)
    }

    fn script(&mut self, now: Nanos) {
        let f = self.faults;
        let t = |s: Option<f64>| s.map(secs_to_nanos);
        if !self.bus_off_done
            && let (Some(at), Some(c)) = (t(f.bus_off_at_s), self.controller)
            && now >= at
        {
            self.bus_off_done = true;
            log::warn!("sim: the controller's CAN node goes bus-off");
            self.net.with((), |n| n.bus.force_bus_off(c));
        }
        let blocked = t(f.over_current_at_s)
            .is_some_and(|at| (at..at + secs_to_nanos(f.over_current_for_s)).contains(&now));
        if blocked != self.blocked {
            self.blocked = blocked;
            log::warn!(
                "sim: the {:?} track is {}",
                f.over_current_track,
                if blocked { "blocked" } else { "free" }
            );
            let load = if blocked {
                BLOCKED_LOAD_NM
            } else {
                ROLLING_LOAD_NM
            };
            self.with_drive(f.over_current_track, (), |d| d.set_load_nm(load));
        }
        let corrupting = t(f.corrupt_from_s).is_some_and(|from| {
            now >= from && t(f.corrupt_until_s).is_none_or(|until| now < until)
        });
        if corrupting != self.corrupting {
            self.corrupting = corrupting;
            let p = if corrupting {
                f.corrupt_probability
            } else {
                0.0
            };
            self.net.with((), |n| n.bus.faults.corrupt_probability = p);
        }
    }

    /// The bus's figures at `now`.
    pub fn figures(&self, now: Nanos) -> BusFigures {
        self.net.with(BusFigures::default(), |n| {
            let s = n.bus.stats();
            BusFigures {
                bit_rate: n.bus.config().bit_rate,
                load_mean: s.mean_load(now),
                load_last: s.load(now),
                latency_p99_ns: s.latency_percentile(0.99).unwrap_or(0),
                latency_max_ns: s.latency_max(),
                frames: s.counters.frames,
                corrupted: s.counters.corrupted,
                error_frames: s.counters.error_frames,
                bus_offs: s.counters.bus_offs,
            }
        })
    }
}
