//! One cycle of the tracked base over CANopen: `read_odometry` (every frame of the two drives'
//! SYNC answer decoded: 2 TPDOs each, odometry integrated) and `command` (ramp, kinematics,
//! two RPDOs and SYNC encoded and handed to the bus), with both drives enabled at 100 Hz on the
//! simulated bus. The bus and drives are stepped outside the timed part; the simulated port's
//! queue operations are inside it, as a SocketCAN socket's calls would be.
//!
//! `cargo bench -p drivers --bench tracks_cycle`.

use std::hint::black_box;
use std::time::Instant;

use canopen::NodeId;
use canopen::drive::{CyclicMode, DriveConfig, DriveScaling};
use drivers::tracks::kinematics::{TrackGeometry, TwistLimits};
use drivers::tracks::{TrackedBase, TrackedBaseConfig};
use hal::base::{DriveBase, Odometry, VelocityCommand};
use hal::{Clock, Nanos};
use sim_hal::can::{BusConfig, SharedCanNetwork, SimCanNetwork, SimDrive, SimDriveConfig};

const PERIOD: Nanos = 10_000_000;
const WARM_UP: usize = 500;
const MEASURED: usize = 20_000;

struct NetClock(SharedCanNetwork, Nanos);

impl Clock for NetClock {
    fn now(&self) -> Nanos {
        self.1
    }
    fn sleep_until(&mut self, t: Nanos) {
        self.1 = self.1.max(t);
        self.0.step_to(self.1);
    }
}

fn main() {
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
    let cfg = TrackedBaseConfig {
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
        recovery_delay_ns: 1_000_000_000,
    };
    let mut net = SimCanNetwork::new(BusConfig::default());
    for n in [1, 2] {
        net.add_device(Box::new(
            SimDrive::new(SimDriveConfig::new(n, "track")).expect("valid"),
        ));
    }
    let net = SharedCanNetwork::new(net);
    let port = net.port();
    let mut clock = NetClock(net.clone(), 0);
    let mut base = TrackedBase::new(cfg, port, Odometry::default());
    base.bring_up(&mut clock, 2_000_000_000)
        .expect("brought up");
    let cmd = VelocityCommand {
        linear_mps: 0.6,
        angular_radps: 0.3,
    };
    let mut times = Vec::with_capacity(MEASURED);
    for k in 0..WARM_UP + MEASURED {
        let t = clock.now() + PERIOD;
        clock.sleep_until(t);
        let start = Instant::now();
        black_box(base.read_odometry(t));
        black_box(base.command(cmd, t)).expect("enabled");
        let dt = start.elapsed().as_secs_f64() * 1e6;
        if k >= WARM_UP {
            times.push(dt);
        }
    }
    times.sort_by(f64::total_cmp);
    let p = |q: f64| times[((times.len() - 1) as f64 * q).round() as usize];
    println!(
        "tracks_cycle: one drive-base cycle (4 TPDOs decoded, odometry, 2 RPDOs + SYNC encoded): median {:.2} µs, p99 {:.2} µs, max {:.2} µs over {} cycles; frames rx {} tx {}",
        p(0.5),
        p(0.99),
        times[times.len() - 1],
        times.len(),
        base.report().frames_rx,
        base.report().frames_tx
    );
}
