//! Hardware in the loop: the world runs in real time in its own process and the controller
//! reaches it over iceoryx2 through the same `hal` traits as the real base.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use hal::base::{DriveBase, Odometry, VelocityCommand};
use hal::{Clock, ErrorKind, Nanos, Reading, Status};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use ipc::catalogue::{self, Message};
use ipc::node::IpcError;
use ipc::{CircleMsg, HilBaseCommand, HilOdometry, HilTruth, MAX_MAP_CIRCLES, MapUpdate, Pose2};

use crate::ugv::UgvWorld;

/// The world process's step period: 1 kHz, faster than any controller rate we run in HIL, so
/// the controller always finds odometry less than a millisecond old.
const WORLD_PERIOD_NS: Nanos = 1_000_000;

/// Ground truth is published at 50 Hz: metrics need no more.
const TRUTH_EVERY: u64 = 20;

/// Runs `world` in real time on `clock` (the real monotonic clock) until `stop` is set,
/// publishing odometry and ground truth and following base commands. Scripted world events are
/// published as map updates.
pub fn run_world(
    mut world: UgvWorld,
    mut clock: impl Clock,
    node: &ipc::IpcNode,
    namespace: &str,
    robot: &str,
    stop: &AtomicBool,
) -> Result<(), IpcError> {
    let odom_pub = catalogue::HIL_ODOMETRY.publisher(node, namespace, robot)?;
    let truth_pub = catalogue::HIL_TRUTH.publisher(node, namespace, robot)?;
    let map_pub = catalogue::MAP_UPDATE.publisher(node, namespace, robot)?;
    let cmd_sub = catalogue::HIL_BASE_COMMAND.subscriber(node, namespace, robot)?;
    let t0 = clock.now();
    let mut epoch = 0u64;
    let mut k = 0u64;
    while !stop.load(Ordering::Relaxed) {
        k += 1;
        let deadline = t0 + k * WORLD_PERIOD_NS;
        clock.sleep_until(deadline);
        while let Ok(Some(sample)) = cmd_sub.receive() {
            let c = *sample;
            world.command(VelocityCommand {
                linear_mps: c.linear_mps,
                angular_radps: c.angular_radps,
            });
        }
        world.advance_to(clock.now().saturating_sub(t0));
        let r = world.read_odometry();
        let stamp = t0 + r.stamp_ns;
        send(
            &odom_pub,
            HilOdometry {
                stamp_ns: stamp,
                x_m: r.value.x_m,
                y_m: r.value.y_m,
                yaw_rad: r.value.yaw_rad,
                linear_mps: r.value.linear_mps,
                angular_radps: r.value.angular_radps,
                status: r.status.to_u8() as u32,
                reserved: 0,
            },
        );
        for event in world.take_fired_events() {
            epoch += 1;
            send(&map_pub, map_update(epoch, &event.circles));
        }
        if k.is_multiple_of(TRUTH_EVERY) {
            let t = world.truth();
            send(
                &truth_pub,
                HilTruth {
                    stamp_ns: t0 + t.now_ns,
                    pose: Pose2 {
                        x: t.x_m,
                        y: t.y_m,
                        yaw: t.yaw_rad,
                    },
                    collisions: t.collisions,
                    min_clearance_m: t.min_clearance_m,
                    path_length_m: t.path_length_m,
                },
            );
        }
    }
    Ok(())
}

/// A map update carrying `circles` (the first [`MAX_MAP_CIRCLES`] of them).
pub fn map_update(epoch: u64, circles: &[settings::world::Circle]) -> MapUpdate {
    let mut m = MapUpdate {
        epoch,
        ..MapUpdate::default()
    };
    if circles.len() > MAX_MAP_CIRCLES {
        log::warn!(
            "map update {epoch}: {} circles, only {MAX_MAP_CIRCLES} sent",
            circles.len()
        );
    }
    for (slot, c) in m.circles.iter_mut().zip(circles) {
        *slot = CircleMsg {
            x: c.x,
            y: c.y,
            r: c.r,
        };
    }
    m.len = circles.len().min(MAX_MAP_CIRCLES) as u32;
    m
}

fn send<T: Message>(p: &Publisher<ipc::Transport, T, ()>, msg: T) {
    if let Err(e) = p.send_copy(msg) {
        log::warn!("world: publish failed: {e:?}");
    }
}

/// The drive base of a world in another process. Commands leave through an outbox thread, so
/// the control thread does not allocate (see `ipc::outbox`).
pub struct HilBase {
    cmd_out: ipc::outbox::Outbox<HilBaseCommand>,
    odom_sub: Subscriber<ipc::Transport, HilOdometry, ()>,
    last: Reading<Odometry>,
    max_age_ns: Nanos,
}

impl HilBase {
    /// Connects to the world's services; odometry older than `max_age_ns` reads as stale.
    pub fn connect(
        node: &ipc::IpcNode,
        config: Option<&std::path::Path>,
        namespace: &str,
        robot: &str,
        max_age_ns: Nanos,
    ) -> Result<Self, IpcError> {
        let cmd_out = outbox(
            "hil-base-outbox",
            &catalogue::HIL_BASE_COMMAND,
            config,
            namespace,
            robot,
        )?;
        Ok(Self {
            cmd_out,
            odom_sub: catalogue::HIL_ODOMETRY.subscriber(node, namespace, robot)?,
            last: Reading::failed(Odometry::default(), ErrorKind::Disconnected, 0),
            max_age_ns,
        })
    }
}

impl hal::Device for HilBase {
    type Error = ErrorKind;

    /// Stopped: a zero command.
    fn safe_state(&mut self, now: Nanos) -> Result<(), ErrorKind> {
        self.command(VelocityCommand::STOP, now)
    }
}

impl DriveBase for HilBase {
    fn read_odometry(&mut self, now: Nanos) -> Reading<Odometry> {
        loop {
            match self.odom_sub.receive() {
                Ok(Some(s)) => {
                    let m = *s;
                    let value = Odometry {
                        x_m: m.x_m,
                        y_m: m.y_m,
                        yaw_rad: m.yaw_rad,
                        linear_mps: m.linear_mps,
                        angular_radps: m.angular_radps,
                    };
                    let status = Status::from_u8(m.status as u8)
                        .unwrap_or(Status::Failed(ErrorKind::InvalidData));
                    self.last = Reading {
                        value,
                        status,
                        stamp_ns: m.stamp_ns,
                    };
                }
                Ok(None) => break,
                Err(_) => {
                    self.last.status = Status::Failed(ErrorKind::Disconnected);
                    break;
                }
            }
        }
        self.last.aged(now, self.max_age_ns)
    }

    fn command(&mut self, cmd: VelocityCommand, now: Nanos) -> Result<(), ErrorKind> {
        let sent = self.cmd_out.send(HilBaseCommand {
            stamp_ns: now,
            linear_mps: cmd.linear_mps,
            angular_radps: cmd.angular_radps,
        });
        self.cmd_out.flush();
        if sent { Ok(()) } else { Err(ErrorKind::Busy) }
    }
}

/// A publisher thread for `service` (the controller's side of a HIL link: a publish allocates,
/// so it leaves the control thread; see `ipc::outbox`).
pub(crate) fn outbox<T: Message>(
    name: &str,
    service: &'static ipc::Service<T>,
    config: Option<&std::path::Path>,
    namespace: &str,
    robot: &str,
) -> Result<ipc::outbox::Outbox<T>, IpcError> {
    let (ns, rb) = (namespace.to_string(), robot.to_string());
    ipc::outbox::Outbox::spawn(
        name,
        config.map(|p| p.to_path_buf()),
        move |node: &ipc::IpcNode| {
            let p = service.publisher(node, &ns, &rb)?;
            Ok(move |m: T| p.send_copy(m).is_ok())
        },
    )
}

/// Ground truth from a world in another process, for mission metrics.
pub struct HilTruthReader {
    sub: Subscriber<ipc::Transport, HilTruth, ()>,
    last: Option<HilTruth>,
}

impl HilTruthReader {
    /// Subscribes to the world's ground truth.
    pub fn connect(node: &ipc::IpcNode, namespace: &str, robot: &str) -> Result<Self, IpcError> {
        Ok(Self {
            sub: catalogue::HIL_TRUTH.subscriber(node, namespace, robot)?,
            last: None,
        })
    }

    /// The newest ground truth received.
    pub fn latest(&mut self) -> Option<HilTruth> {
        while let Ok(Some(s)) = self.sub.receive() {
            self.last = Some(*s);
        }
        self.last
    }
}

/// Waits up to `timeout` (wall time) for the first odometry of a world process; `clock` is the
/// real monotonic clock the world stamps with.
pub fn wait_for_world(base: &mut HilBase, clock: &impl Clock, timeout: Duration) -> bool {
    let start = std::time::Instant::now();
    while start.elapsed() < timeout {
        if base.read_odometry(clock.now()).is_fresh() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    false
}
