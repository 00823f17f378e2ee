//! A property test of the one loop on the UGV graph (`config/robots/ugv.toml`): random
//! sequences of device faults (failed, stale, NaN and infinite odometry; a base that rejects its
//! command; failed adapters, NaN and infinite RSS), planner loss and garbage plans and pongs over
//! real iceoryx2 never make a cycle allocate or panic, and never leave the safe state undefined:
//! every reason is a named one, a set reason means the base was commanded to stop in that very
//! cycle, and each fault the model can see sets its reason in time.

use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use hal::base::{DriveBase, Odometry, VelocityCommand};
use hal::wifi::{AdapterPlacement, RssSample, WifiAdapters, WifiReadings};
use hal::{Clock, Device, ErrorKind, Nanos, Reading, Status};
use ipc::{Plan, Point2, Pong, SafeReason, SafeReasons, catalogue};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use runtime::alloc_count::{CountingAllocator, thread_allocations};
use runtime::assemble::{DeviceFactory, build_graph, unknown_device};
use runtime::bench::StepClock;
use runtime::hardware::{DriveBaseEndpoint, WifiEndpoint};
use runtime::ipc_ports::{IPC_PUBLISH, IpcOutbound, IpcSetup, SentRequest};
use runtime::{BuildContext, ControlLoop, Endpoint, GraphError, PortBinder};
use settings::graph::DeviceSpec;
use tasks::AnyTask;

#[global_allocator]
static ALLOCATOR: CountingAllocator<std::alloc::System> = CountingAllocator(std::alloc::System);

const PERIOD_NS: Nanos = 10_000_000;
/// The robot file's `odometry_timeout_s` and `planner_timeout_s`, in ns.
const ODOMETRY_TIMEOUT_NS: Nanos = 200_000_000;
const PLANNER_TIMEOUT_NS: Nanos = 500_000_000;

/// What the odometry does in a cycle.
#[derive(Debug, Clone, Copy)]
enum Odo {
    Fresh,
    Failed,
    /// Fresh but its stamp 1 s old.
    OldStamp,
    Stale,
    Nan,
    Infinite,
}

/// What the planner does in a cycle.
#[derive(Debug, Clone, Copy)]
enum Planner {
    /// Answers the newest request with a straight plan and the newest ping with its pong.
    Answers,
    /// Silent: lost.
    Silent,
    /// A plan and a pong of arbitrary bits.
    Garbage(GarbagePlan),
}

#[derive(Debug, Clone, Copy)]
struct GarbagePlan {
    answers_request: bool,
    plan_seq: u64,
    status: u32,
    len: u32,
    point: (f64, f64),
    pong_seq: u64,
}

/// One stretch of cycles with the same faults.
#[derive(Debug, Clone, Copy)]
struct Stretch {
    cycles: usize,
    odo: Odo,
    planner: Planner,
    base_rejects: bool,
    /// Adapter to fail (none when out of range), and RSS made NaN or infinite.
    failed_adapter: usize,
    rss: Option<f32>,
}

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(1e300),
        -50.0..50.0f64,
        any::<f64>(),
    ]
}

fn stretch() -> impl Strategy<Value = Stretch> {
    let odo = prop_oneof![
        3 => Just(Odo::Fresh),
        1 => Just(Odo::Failed),
        1 => Just(Odo::OldStamp),
        1 => Just(Odo::Stale),
        1 => Just(Odo::Nan),
        1 => Just(Odo::Infinite),
    ];
    let garbage = (
        any::<bool>(),
        any::<u64>(),
        prop_oneof![0..8u32, any::<u32>()],
        prop_oneof![0..4u32, any::<u32>()],
        (any_f64(), any_f64()),
        prop_oneof![0..64u64, any::<u64>()],
    )
        .prop_map(|(a, s, st, l, p, q)| GarbagePlan {
            answers_request: a,
            plan_seq: s,
            status: st,
            len: l,
            point: p,
            pong_seq: q,
        });
    let planner = prop_oneof![
        3 => Just(Planner::Answers),
        1 => Just(Planner::Silent),
        2 => garbage.prop_map(Planner::Garbage),
    ];
    let rss = prop_oneof![
        3 => Just(None),
        1 => Just(Some(f32::NAN)),
        1 => Just(Some(f32::INFINITY)),
    ];
    (
        1..80usize,
        odo,
        planner,
        prop::bool::weighted(0.15),
        0..8usize,
        rss,
    )
        .prop_map(
            |(cycles, odo, planner, base_rejects, failed_adapter, rss)| Stretch {
                cycles,
                odo,
                planner,
                base_rejects,
                failed_adapter,
                rss,
            },
        )
}

/// What the devices do this cycle, and what the base was told.
#[derive(Default)]
struct Script {
    now: Nanos,
    odo: Option<Odo>,
    base_rejects: bool,
    failed_adapter: usize,
    rss: Option<f32>,
    pose: (f64, f64, f64),
    last_command: Option<VelocityCommand>,
    rejected: bool,
}

type Shared = Rc<RefCell<Script>>;

struct Base(Shared);

impl Device for Base {
    type Error = ErrorKind;
    fn safe_state(&mut self, _: Nanos) -> Result<(), ErrorKind> {
        Ok(())
    }
}

impl DriveBase for Base {
    fn read_odometry(&mut self, now: Nanos) -> Reading<Odometry> {
        let s = self.0.borrow();
        let (x, y, yaw) = s.pose;
        let odo = Odometry {
            x_m: x,
            y_m: y,
            yaw_rad: yaw,
            ..Odometry::default()
        };
        match s.odo.unwrap_or(Odo::Fresh) {
            Odo::Fresh => Reading::fresh(odo, now),
            Odo::Failed => Reading::failed(odo, ErrorKind::Timeout, now),
            Odo::OldStamp => Reading::fresh(odo, now.saturating_sub(1_000_000_000)),
            Odo::Stale => Reading {
                status: Status::Stale,
                ..Reading::fresh(odo, now)
            },
            Odo::Nan => Reading::fresh(
                Odometry {
                    x_m: f64::NAN,
                    ..odo
                },
                now,
            ),
            Odo::Infinite => Reading::fresh(
                Odometry {
                    yaw_rad: f64::INFINITY,
                    ..odo
                },
                now,
            ),
        }
    }

    fn command(&mut self, cmd: VelocityCommand, _now: Nanos) -> Result<(), ErrorKind> {
        let mut s = self.0.borrow_mut();
        s.last_command = Some(cmd);
        if cmd.linear_mps.is_finite() && cmd.angular_radps.is_finite() {
            let (x, y, yaw) = s.pose;
            let dt = PERIOD_NS as f64 * 1e-9;
            let yaw = yaw + cmd.angular_radps * dt;
            s.pose = (
                x + cmd.linear_mps * dt * yaw.cos(),
                y + cmd.linear_mps * dt * yaw.sin(),
                yaw,
            );
        }
        s.rejected = s.base_rejects;
        if s.base_rejects {
            Err(ErrorKind::Disconnected)
        } else {
            Ok(())
        }
    }
}

struct Wifi {
    sim: sim_radio::SimWifi,
    failed: Option<usize>,
    script: Shared,
}

impl Device for Wifi {
    type Error = ErrorKind;
    fn safe_state(&mut self, _: Nanos) -> Result<(), ErrorKind> {
        Ok(())
    }
}

impl WifiAdapters for Wifi {
    fn adapter_count(&self) -> usize {
        self.sim.adapter_count()
    }
    fn placement(&self, index: usize) -> AdapterPlacement {
        self.sim.placement(index)
    }
    fn read_all(&mut self, now: Nanos, out: &mut WifiReadings) {
        let s = self.script.borrow();
        let want = (s.failed_adapter < self.sim.adapter_count()).then_some(s.failed_adapter);
        if want != self.failed {
            if let Some(k) = self.failed {
                self.sim.restore_adapter(k);
            }
            if let Some(k) = want {
                self.sim.fail_adapter(k, now);
            }
            self.failed = want;
        }
        let (x, y, yaw) = s.pose;
        if x.is_finite() && y.is_finite() && yaw.is_finite() {
            self.sim.set_pose(x, y, yaw, now);
        }
        self.sim.read_all(now, out);
        if let Some(v) = s.rss {
            out.adapters[0] = Reading::fresh(
                RssSample {
                    rss_dbm: v,
                    ..out.adapters[0].value
                },
                now,
            );
        }
    }
}

struct Devices(Shared);

impl DeviceFactory for Devices {
    fn device(
        &mut self,
        spec: &DeviceSpec,
        ports: &mut PortBinder<'_>,
    ) -> Result<Box<dyn Endpoint>, GraphError> {
        match spec.kind.as_str() {
            "drive_base" => DriveBaseEndpoint::bind(Base(self.0.clone()), ports),
            "wifi" => WifiEndpoint::bind(
                Wifi {
                    sim: wifi_sim(),
                    failed: None,
                    script: self.0.clone(),
                },
                ports,
            ),
            _ => Err(unknown_device(spec, "test", &["drive_base", "wifi"])),
        }
    }
}

fn wifi_sim() -> sim_radio::SimWifi {
    let world = sim_radio::RadioWorld::new(&sim_radio::WorldConfig {
        seed: 7,
        aps: vec![sim_radio::ApConfig {
            name: "ap".into(),
            bssid: [2, 0, 0, 0, 0, 1],
            network: 0,
            x_m: 20.0,
            y_m: 8.0,
            rss_d0_dbm: -40.0,
            events: Vec::new(),
        }],
        ..sim_radio::WorldConfig::default()
    })
    .expect("world");
    sim_radio::SimWifi::new(
        world,
        &sim_radio::SimWifiConfig {
            seed: 3,
            ..sim_radio::SimWifiConfig::default()
        },
    )
    .expect("adapters")
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Each case its own services.
static CASE: AtomicU64 = AtomicU64::new(0);

/// Runs the UGV graph through `stretches`; every property is checked in every cycle.
fn run_case(stretches: &[Stretch]) -> Result<(), TestCaseError> {
    let robot = settings::load_robot(&root().join("config/robots/ugv.toml")).expect("robot");
    let goals = [settings::mission::Goal {
        x: 30.0,
        y: 10.0,
        tolerance_m: 0.3,
    }];
    let ctx = BuildContext {
        robot: &robot,
        mission: None,
        goals: &goals,
        period_ns: robot.period_ns(),
    };
    prop_assert_eq!(robot.period_ns(), PERIOD_NS);
    let setup = IpcSetup {
        config: Some(root().join("config/iceoryx2.toml")),
        namespace: format!(
            "prop{}c{}",
            std::process::id(),
            CASE.fetch_add(1, Ordering::Relaxed)
        ),
        robot: robot.name.clone(),
    };
    let script: Shared = Rc::default();
    let graph = build_graph::<AnyTask>(&robot.graph, &ctx, &mut Devices(script.clone()), &setup)
        .expect("graph");
    let mut lp = ControlLoop::new(StepClock(0), graph, false).expect("loop");
    lp.activate().expect("activates");
    let reasons = lp.slot::<SafeReasons>("safety.reasons").expect("slot");

    // The planner's side, in this thread: what it answers is decided before each cycle.
    let node = ipc::open_node("prop-planner", setup.config.as_deref()).expect("node");
    let (ns, rb) = (&setup.namespace, &setup.robot);
    let requests = catalogue::PLAN_REQUEST
        .subscriber(&node, ns, rb)
        .expect("sub");
    let pings = catalogue::PLANNER_PING
        .subscriber(&node, ns, rb)
        .expect("sub");
    let plans = catalogue::PLAN.publisher(&node, ns, rb).expect("pub");
    let pongs = catalogue::PLANNER_PONG
        .publisher(&node, ns, rb)
        .expect("pub");

    let mut cycle = 0u64;
    let known = SafeReason::ALL.iter().fold(0u32, |m, r| m | r.bit());
    let mut last_request: Option<ipc::PlanRequest> = None;
    let (mut last_ping, mut plan_seq) = (0u64, 0u64);
    // The model: when odometry was last fresh and finite (as the estimator judges it), when the
    // planner last answered a ping, whether the base rejected the last command.
    let mut last_fresh_ns: Option<Nanos> = None;
    let mut last_pong_ns: Nanos = 0;
    let mut rejected_before = false;
    for s in stretches {
        for _ in 0..s.cycles {
            let now = cycle * PERIOD_NS;
            match s.planner {
                Planner::Silent => {}
                Planner::Answers => {
                    if let Some(r) = last_request {
                        plan_seq += 1;
                        let mut p = Plan {
                            request_seq: r.seq,
                            plan_seq,
                            len: 2,
                            ..Plan::default()
                        };
                        p.waypoints[0] = Point2 {
                            x: r.start.x,
                            y: r.start.y,
                        };
                        p.waypoints[1] = r.goal;
                        let _ = plans.send_copy(p);
                    }
                    if last_ping > 0 {
                        let _ = pongs.send_copy(Pong {
                            seq: last_ping,
                            stamp_ns: now,
                            map_epoch: 0,
                        });
                        last_pong_ns = now;
                    }
                }
                Planner::Garbage(g) => {
                    let mut p = Plan {
                        request_seq: match (g.answers_request, last_request) {
                            (true, Some(r)) => r.seq,
                            _ => g.plan_seq,
                        },
                        plan_seq: g.plan_seq,
                        status: g.status,
                        len: g.len,
                        ..Plan::default()
                    };
                    for (k, w) in p.waypoints.iter_mut().enumerate().take(64) {
                        *w = Point2 {
                            x: g.point.0 + k as f64,
                            y: g.point.1,
                        };
                    }
                    let _ = plans.send_copy(p);
                    let _ = pongs.send_copy(Pong {
                        seq: g.pong_seq,
                        stamp_ns: 0,
                        map_epoch: 0,
                    });
                    if g.pong_seq > 0 && g.pong_seq <= last_ping {
                        last_pong_ns = now;
                    }
                }
            }
            {
                let mut sc = script.borrow_mut();
                sc.now = now;
                sc.odo = Some(s.odo);
                sc.base_rejects = s.base_rejects;
                sc.failed_adapter = s.failed_adapter;
                sc.rss = s.rss;
                sc.last_command = None;
            }
            prop_assert_eq!(lp.clock().now(), now);
            // As every driver does: the endpoints' own work (iceoryx2 connections) outside the
            // measured cycle.
            lp.between_cycles();
            let before = thread_allocations();
            lp.cycle();
            prop_assert_eq!(thread_allocations(), before, "cycle {} allocated", cycle);

            let r = *lp.read(reasons).expect("read");
            let sc = script.borrow();
            // The estimator's rule: a fresh, finite reading dates the estimate by its stamp
            // (the pose itself stays finite: the base moves only on finite commands).
            match s.odo {
                Odo::Fresh => last_fresh_ns = Some(now),
                Odo::OldStamp => last_fresh_ns = Some(now - now.min(1_000_000_000)),
                _ => {}
            }
            let cmd = sc.last_command.expect("the base is commanded every cycle");
            prop_assert!(cmd.linear_mps.is_finite() && cmd.angular_radps.is_finite());
            prop_assert_eq!(r.0 & !known, 0, "an unnamed reason bit: {:#x}", r.0);
            if !r.is_empty() {
                prop_assert_eq!(
                    cmd,
                    VelocityCommand::STOP,
                    "cycle {}: {:?} but moving",
                    cycle,
                    r
                );
            }
            let odo_age = last_fresh_ns.map(|t| now - t);
            if odo_age.is_none_or(|a| a > ODOMETRY_TIMEOUT_NS) {
                prop_assert!(
                    r.contains(SafeReason::Odometry),
                    "cycle {}: stale odometry, {:?}",
                    cycle,
                    r
                );
            }
            // One ping period and a cycle of slack beside the timeout: the model does not
            // know exactly when the client pinged.
            if now.saturating_sub(last_pong_ns) > PLANNER_TIMEOUT_NS + 120_000_000 {
                prop_assert!(
                    r.contains(SafeReason::PlannerLost),
                    "cycle {}: planner silent since {} ns (pings to {}), {:?}",
                    cycle,
                    last_pong_ns,
                    last_ping,
                    r
                );
            }
            if rejected_before {
                prop_assert!(
                    r.contains(SafeReason::DeviceFault),
                    "cycle {}: base rejected, {:?}",
                    cycle,
                    r
                );
            }
            rejected_before = sc.rejected;
            drop(sc);
            lp.log_events();
            // The loop publishes from a helper thread: wait (outside the cycle, as the lock-step
            // drivers do) until this cycle's ping and plan request have arrived, so the planner
            // side answers in sim time, not in wall time.
            let sent: Vec<SentRequest> = lp
                .endpoint::<IpcOutbound>(IPC_PUBLISH)
                .map(|o| o.sent_requests().to_vec())
                .unwrap_or_default();
            let start = Instant::now();
            loop {
                while let Ok(Some(r)) = requests.receive() {
                    last_request = Some(*r);
                }
                while let Ok(Some(p)) = pings.receive() {
                    last_ping = last_ping.max(p.seq);
                }
                let arrived = |r: &SentRequest| match r.replied_by {
                    "planner_pong" => last_ping >= r.id,
                    "plan" => last_request.is_some_and(|q| q.seq >= r.id),
                    _ => true,
                };
                if sent.iter().all(arrived) {
                    break;
                }
                prop_assert!(
                    start.elapsed() < Duration::from_secs(5),
                    "cycle {}: {:?} not published",
                    cycle,
                    sent
                );
                std::thread::yield_now();
            }
            lp.sleep();
            cycle += 1;
        }
    }
    prop_assert_eq!(lp.stats().alloc_per_cycle_max, 0);
    lp.shut_down();
    Ok(())
}

/// 64 cases from a fixed seed, so CI sees the same cases each run; `PROPTEST_CASES` and
/// `PROPTEST_RNG_SEED` change them by hand (a longer run: `PROPTEST_CASES=1024`).
fn config() -> Config {
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<u64>().ok());
    Config {
        cases: env("PROPTEST_CASES").map_or(64, |c| c as u32),
        rng_seed: RngSeed::Fixed(env("PROPTEST_RNG_SEED").unwrap_or(0x0009_2026)),
        failure_persistence: None,
        ..Config::default()
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn faults_never_allocate_panic_or_leave_the_safe_state_undefined(
        stretches in prop::collection::vec(stretch(), 3..12)
    ) {
        run_case(&stretches)?;
    }
}
