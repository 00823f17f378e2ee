//! The tracked base over CANopen against two simulated CiA 402 drives on the simulated bus, in
//! lock-step at 100 Hz: bring-up, odometry from the encoders, the base's own limits, and the
//! faults (a blocked track's over-current EMCY, bus-off in the middle of a motion, corrupted
//! frames): detected, both tracks stopped within two cycles, recovered; no cycle allocates.

use std::alloc::System;

use canopen::NodeId;
use canopen::cia402::State;
use canopen::drive::{CyclicMode, DriveConfig, DriveScaling};
use drivers::tracks::kinematics::{TrackGeometry, TwistLimits};
use drivers::tracks::{BaseFault, TrackedBase, TrackedBaseConfig};
use hal::base::{DriveBase, Odometry, VelocityCommand};
use hal::{Clock, ErrorKind, Nanos};
use runtime::alloc_count::{CountingAllocator, thread_allocations};
use sim_hal::can::{
    BusConfig, NodeHandle, SharedCanNetwork, SimCanNetwork, SimCanPort, SimDrive, SimDriveConfig,
};

#[global_allocator]
static GLOBAL: CountingAllocator<System> = CountingAllocator(System);

const MS: Nanos = 1_000_000;
const PERIOD: Nanos = 10 * MS;

fn config() -> TrackedBaseConfig {
    let scaling = DriveScaling {
        counts_per_motor_rev: 16_384.0,
        gear_ratio: 50.0,
        rated_torque_nm: 0.32,
    };
    let drive = |n| {
        DriveConfig::new(
            NodeId::new(n).expect("valid"),
            CyclicMode::Velocity,
            scaling,
        )
    };
    TrackedBaseConfig {
        left: drive(1),
        right: drive(2),
        geometry: TrackGeometry {
            sprocket_radius_m: 0.09,
            track_width_m: 0.5,
            slip: 0.05,
        },
        limits: TwistLimits {
            max_linear_mps: 1.0,
            max_angular_radps: 1.2,
            max_linear_accel_mps2: 0.8,
            max_angular_accel_radps2: 2.5,
        },
        period_ns: PERIOD,
        sync_divisor: 1,
        max_recoveries: 3,
        recovery_delay_ns: 500 * MS,
    }
}

/// Lock-step time: sleeping steps the bus and its drives.
struct NetClock {
    net: SharedCanNetwork,
    now: Nanos,
}

impl Clock for NetClock {
    fn now(&self) -> Nanos {
        self.now
    }
    fn sleep_until(&mut self, t: Nanos) {
        self.now = self.now.max(t);
        self.net.step_to(self.now);
    }
}

struct Rig {
    clock: NetClock,
    base: TrackedBase<SimCanPort>,
    drives: [NodeHandle; 2],
    port: NodeHandle,
    /// Allocations in the cycles after bring-up.
    allocations: u64,
}

impl Rig {
    /// Cycles (at most `max`) until both sprockets turn slower than 0.01 rad/s.
    fn cycles_to_standstill(&mut self, cmd: VelocityCommand, max: usize) -> Option<usize> {
        (1..=max).find(|_| {
            let _ = self.cycle(cmd);
            self.sprocket_speeds().iter().all(|w| w.abs() < 0.01)
        })
    }

    fn new(seed: u64) -> Self {
        let mut net = SimCanNetwork::new(BusConfig {
            seed,
            ..BusConfig::default()
        });
        let drives = [1, 2].map(|n| {
            let d = SimDrive::new(SimDriveConfig::new(n, "track")).expect("valid");
            net.add_device(Box::new(d))
        });
        let net = SharedCanNetwork::new(net);
        let port = net.port();
        let port_node = port.node();
        let mut clock = NetClock { net, now: 0 };
        let mut base = TrackedBase::new(config(), port, Odometry::default());
        let cycles = base.bring_up(&mut clock, 2_000 * MS).expect("brought up");
        assert!(cycles < 100, "bring-up took {cycles} cycles");
        Self {
            clock,
            base,
            drives,
            port: port_node,
            allocations: 0,
        }
    }

    /// One cycle: the world to the deadline, read, command. The command's result.
    fn cycle(&mut self, cmd: VelocityCommand) -> Result<(), ErrorKind> {
        let before = thread_allocations();
        let t = self.clock.now + PERIOD;
        self.clock.sleep_until(t);
        self.base.read_odometry(t);
        let r = self.base.command(cmd, t);
        self.allocations += thread_allocations() - before;
        r
    }

    fn sim<R>(&self, k: usize, f: impl FnOnce(&mut SimDrive) -> R) -> R {
        let node = self.drives[k];
        self.clock
            .net
            .with(None, |n| n.device_mut::<SimDrive>(node).map(f))
            .expect("a drive")
    }

    /// True sprocket speeds, rad/s.
    fn sprocket_speeds(&self) -> [f64; 2] {
        [0, 1].map(|k| self.sim(k, |d| d.motor().omega_radps / 50.0))
    }
}

fn twist(v: f64, w: f64) -> VelocityCommand {
    VelocityCommand {
        linear_mps: v,
        angular_radps: w,
    }
}

#[test]
fn drives_and_turns_with_odometry_from_the_encoders() {
    let mut rig = Rig::new(1);
    let a0 = [
        rig.sim(0, |d| d.output_rad()),
        rig.sim(1, |d| d.output_rad()),
    ];
    // The base ramps within its acceleration limit: 0.8 m/s² from rest.
    rig.cycle(twist(5.0, 0.0)).expect("enabled");
    let o = rig.base.read_odometry(rig.clock.now);
    assert!(o.is_fresh());
    for _ in 0..300 {
        rig.cycle(twist(0.5, 0.3)).expect("enabled");
    }
    // What the last read took from the bus is kept for the record: the four TPDOs at least.
    let log = rig.base.rx_log();
    assert!(log.count >= 4 && log.overflow == 0, "{log:?}");
    assert!(log.frames().iter().all(|f| f.standard_id().is_some()));
    let [wl, wr] = rig.sprocket_speeds();
    let g = config().geometry;
    let (l, r) = g.sprocket_speeds(twist(0.5, 0.3));
    assert!(
        (wl - l).abs() < 0.02 && (wr - r).abs() < 0.02,
        "{wl} {wr} vs {l} {r}"
    );
    // Odometry is the arc the sprocket angles give with the slip prior, one SYNC behind (the
    // TPDO carries the position at the last SYNC: 10 ms at 0.5 m/s, 0.3 rad/s).
    let o = rig.base.read_odometry(rig.clock.now).value;
    let a1 = [
        rig.sim(0, |d| d.output_rad()),
        rig.sim(1, |d| d.output_rad()),
    ];
    let (ds, dth) = g.body_increment(a1[0] - a0[0], a1[1] - a0[1]);
    let lag = 0.3 * 0.011;
    assert!(
        (o.yaw_rad - hal::angle::wrap(dth)).abs() < lag,
        "{o:?} vs {dth}"
    );
    let chord = o.x_m.hypot(o.y_m);
    let expected_chord = 2.0 * ds / dth * (dth / 2.0).sin();
    assert!(
        (chord - expected_chord).abs() < 0.5 * 0.011,
        "{chord} vs {expected_chord}"
    );
    assert!((o.linear_mps - 0.5).abs() < 0.02 && (o.angular_radps - 0.3).abs() < 0.02);
    assert_eq!(rig.allocations, 0);
}

#[test]
fn a_blocked_track_trips_over_current_both_stop_and_a_fault_reset_recovers() {
    let mut rig = Rig::new(2);
    for _ in 0..100 {
        rig.cycle(twist(0.5, 0.0)).expect("enabled");
    }
    rig.sim(0, |d| d.set_load_nm(2.0));
    let mut detected = None;
    for k in 0..100 {
        if rig.cycle(twist(0.5, 0.0)) == Err(ErrorKind::DeviceFault) {
            detected = Some(k);
            break;
        }
    }
    // The drive trips after 300 ms at its current limit.
    let k = detected.expect("over-current detected");
    assert!((25..45).contains(&k), "after {k} cycles");
    let f = rig.base.fault().expect("a fault");
    assert_eq!((f.fault, f.track), (BaseFault::OverCurrent, Some(0)));
    let r = rig.base.report();
    assert_eq!(r.faults[BaseFault::OverCurrent as usize], 1);
    assert!(r.detect_to_stop_cycles_max <= 2, "{r:?}");
    rig.sim(0, |d| d.set_load_nm(0.0));
    // The other track is commanded to zero; the faulted one stops in its fault reaction.
    let n = rig
        .cycles_to_standstill(twist(0.5, 0.0), 40)
        .expect("both tracks stop");
    eprintln!("over-current: both tracks at standstill {n} cycles after detection");
    // After the recovery delay, a fault reset; the base drives again.
    let mut ok = 0;
    for _ in 0..200 {
        if rig.cycle(twist(0.5, 0.0)).is_ok() {
            ok += 1;
        }
    }
    assert!(ok > 100, "recovered for {ok} cycles");
    let r = rig.base.report();
    assert_eq!((r.recoveries, r.latched), (1, None));
    assert!(rig.sprocket_speeds()[0] > 5.0);
    assert_eq!(rig.allocations, 0);
}

#[test]
fn bus_off_in_the_middle_of_a_motion_stops_the_base_and_a_restart_recovers() {
    let mut rig = Rig::new(3);
    for _ in 0..150 {
        rig.cycle(twist(0.8, 0.0)).expect("enabled");
    }
    let port = rig.port;
    rig.clock.net.with((), |n| n.bus.force_bus_off(port));
    assert_eq!(rig.cycle(twist(0.8, 0.0)), Err(ErrorKind::Disconnected));
    let f = rig.base.fault().expect("a fault");
    assert_eq!((f.fault, f.track), (BaseFault::BusOff, None));
    assert!(rig.base.report().detect_to_stop_cycles_max <= 2);
    // The drives lose SYNC: their watchdog (100 ms) faults them and they ramp down.
    let n = rig
        .cycles_to_standstill(twist(0.8, 0.0), 30)
        .expect("both tracks stop");
    eprintln!("bus-off: both tracks at standstill {n} cycles after detection");
    for _ in 0..5 {
        let _ = rig.cycle(twist(0.8, 0.0));
    }
    assert_eq!(rig.sim(0, |d| d.state()), State::Fault);
    let mut ok = 0;
    for _ in 0..400 {
        if rig.cycle(twist(0.8, 0.0)).is_ok() {
            ok += 1;
        }
    }
    assert!(
        ok > 100,
        "recovered for {ok} cycles: {:?}",
        rig.base.fault()
    );
    let r = rig.base.report();
    assert_eq!(r.faults[BaseFault::BusOff as usize], 1);
    assert_eq!((r.recoveries, r.latched), (1, None));
    assert!(rig.sprocket_speeds()[1] > 5.0);
    assert_eq!(rig.allocations, 0);
}

#[test]
fn corrupted_frames_are_counted_and_a_storm_stops_the_base_until_it_passes() {
    let mut rig = Rig::new(4);
    rig.clock
        .net
        .with((), |n| n.bus.faults.corrupt_probability = 0.005);
    for _ in 0..300 {
        rig.cycle(twist(0.5, 0.0))
            .expect("a few errors are tolerated");
    }
    assert!(rig.base.report().bus_errors > 0);
    rig.clock
        .net
        .with((), |n| n.bus.faults.corrupt_probability = 0.1);
    let mut detected = false;
    for _ in 0..200 {
        if rig.cycle(twist(0.5, 0.0)).is_err() {
            detected = true;
            break;
        }
    }
    assert!(detected, "{:?}", rig.base.report());
    let f = rig.base.fault().expect("a fault");
    assert!(
        matches!(f.fault, BaseFault::BusErrors | BaseFault::PdoTimeout),
        "{f:?}"
    );
    assert!(rig.base.report().detect_to_stop_cycles_max <= 2);
    let n = rig
        .cycles_to_standstill(twist(0.5, 0.0), 30)
        .expect("both tracks stop");
    eprintln!("bus-error storm: both tracks at standstill {n} cycles after detection");
    rig.clock
        .net
        .with((), |n| n.bus.faults.corrupt_probability = 0.0);
    let mut ok = 0;
    for _ in 0..500 {
        if rig.cycle(twist(0.5, 0.0)).is_ok() {
            ok += 1;
        }
    }
    assert!(
        ok > 100,
        "recovered for {ok} cycles: {:?}",
        rig.base.fault()
    );
    assert_eq!(rig.allocations, 0);
}

#[test]
fn quick_stop_is_the_safe_state() {
    let mut rig = Rig::new(5);
    for _ in 0..150 {
        rig.cycle(twist(0.8, 0.5)).expect("enabled");
    }
    let now = rig.clock.now;
    hal::Device::safe_state(&mut rig.base, now).expect("sent");
    let n = rig
        .cycles_to_standstill(twist(0.8, 0.5), 30)
        .expect("both tracks stop");
    eprintln!("quick stop: both tracks at standstill {n} cycles after the safe state");
    for _ in 0..5 {
        let _ = rig.cycle(twist(0.8, 0.5));
    }
    assert_eq!(rig.sim(0, |d| d.state()), State::SwitchOnDisabled);
    assert_eq!(rig.sim(1, |d| d.state()), State::SwitchOnDisabled);
    let [wl, wr] = rig.sprocket_speeds();
    assert!(wl.abs() < 1e-3 && wr.abs() < 1e-3);
    assert_eq!(rig.allocations, 0);
}
