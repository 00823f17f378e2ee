//! Proves that the loop allocates nothing and does not panic after start-up, for every graph of
//! the robot files, under faults: failed and NaN odometry, a base that rejects commands, garbage
//! plans over real iceoryx2, failed WiFi adapters and NaN RSS (`ugv.toml`); stale robots and
//! the Ruckig feed thread streaming beside the cycles (`formation_team.toml`).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use hal::base::{DriveBase, Odometry, VelocityCommand};
use hal::point::{PointRobot, PointState};
use hal::wifi::{AdapterPlacement, RssSample, WifiAdapters, WifiReadings};
use hal::{Device, ErrorKind, Nanos, Reading};
use ipc::catalogue;
use ipc::{FormationPlan, FormationState, Plan, Point2, Pong, formation_status, plan_status};
use runtime::alloc_count::{CountingAllocator, thread_allocations};
use runtime::assemble::{DeviceFactory, build_graph, unknown_device};
use runtime::bench::StepClock;
use runtime::hardware::{DriveBaseEndpoint, PointRobotEndpoint, WifiEndpoint};
use runtime::ipc_ports::{IpcInbound, IpcOutbound, IpcSetup};
use runtime::{BuildContext, ControlLoop, Endpoint, GraphError, PortBinder};
use settings::graph::DeviceSpec;
use tasks::AnyTask;
use tasks::formation::{FeedConfig, SetpointFeed, SetpointLimits};

#[global_allocator]
static ALLOCATOR: CountingAllocator<std::alloc::System> = CountingAllocator(std::alloc::System);

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn ipc_setup(tag: &str, robot: &str) -> IpcSetup {
    IpcSetup {
        config: Some(root().join("config/iceoryx2.toml")),
        namespace: format!("noalloc{}{tag}", std::process::id()),
        robot: robot.into(),
    }
}

/// A base whose odometry and command acceptance follow a script of faults.
struct ScriptedBase {
    cycle: u64,
    x: f64,
}

impl Device for ScriptedBase {
    type Error = ErrorKind;
    fn safe_state(&mut self, _: Nanos) -> Result<(), ErrorKind> {
        Ok(())
    }
}

impl DriveBase for ScriptedBase {
    fn read_odometry(&mut self, now: Nanos) -> Reading<Odometry> {
        self.cycle += 1;
        let odo = Odometry {
            x_m: self.x,
            y_m: 1.0,
            ..Odometry::default()
        };
        match self.cycle % 50 {
            10..=14 => Reading::failed(odo, ErrorKind::Timeout, now),
            20 => Reading::fresh(
                Odometry {
                    x_m: f64::NAN,
                    ..odo
                },
                now,
            ),
            _ => Reading::fresh(odo, now),
        }
    }

    fn command(&mut self, cmd: VelocityCommand, _now: Nanos) -> Result<(), ErrorKind> {
        assert!(cmd.linear_mps.is_finite() && cmd.angular_radps.is_finite());
        self.x += cmd.linear_mps * 0.01;
        if self.cycle.is_multiple_of(97) {
            Err(ErrorKind::Disconnected)
        } else {
            Ok(())
        }
    }
}

/// Simulated adapters around one AP, with a failed adapter and, now and then, NaN RSS and a
/// second adapter failing and recovering.
struct FaultyWifi {
    sim: sim_radio::SimWifi,
    n: u64,
}

impl FaultyWifi {
    fn new() -> Self {
        let world = sim_radio::RadioWorld::new(&sim_radio::WorldConfig {
            seed: 7,
            aps: vec![sim_radio::ApConfig {
                name: "ap".into(),
                bssid: [2, 0, 0, 0, 0, 1],
                network: 0,
                x_m: 20.0,
                y_m: 8.0,
                rss_d0_dbm: -40.0,
                events: vec![sim_radio::ApEvent::MoveTo {
                    at_s: 100.0,
                    x_m: -10.0,
                    y_m: 5.0,
                }],
            }],
            ..sim_radio::WorldConfig::default()
        })
        .expect("world");
        let mut sim = sim_radio::SimWifi::new(
            world,
            &sim_radio::SimWifiConfig {
                seed: 3,
                ..sim_radio::SimWifiConfig::default()
            },
        )
        .expect("adapters");
        sim.fail_adapter(1, 0);
        Self { sim, n: 0 }
    }
}

impl Device for FaultyWifi {
    type Error = ErrorKind;
    fn safe_state(&mut self, _: Nanos) -> Result<(), ErrorKind> {
        Ok(())
    }
}

impl WifiAdapters for FaultyWifi {
    fn adapter_count(&self) -> usize {
        self.sim.adapter_count()
    }
    fn placement(&self, index: usize) -> AdapterPlacement {
        self.sim.placement(index)
    }
    fn read_all(&mut self, now: Nanos, out: &mut WifiReadings) {
        self.n += 1;
        // The robot drives back and forth along y = 1.
        let x = (self.n % 4000) as f64 * 0.005;
        self.sim
            .set_pose(x, 1.0, 0.1 * (self.n as f64 * 0.01).sin(), now);
        match self.n % 3000 {
            500 => self.sim.fail_adapter(2, now),
            1500 => self.sim.restore_adapter(2),
            _ => {}
        }
        self.sim.read_all(now, out);
        if self.n.is_multiple_of(37) {
            out.adapters[0] = Reading::fresh(
                RssSample {
                    rss_dbm: f32::NAN,
                    ..out.adapters[0].value
                },
                now,
            );
        }
        if self.n.is_multiple_of(101) {
            out.adapters[3].value.rss_dbm = f32::INFINITY;
        }
    }
}

struct UgvDevices;

impl DeviceFactory for UgvDevices {
    fn device(
        &mut self,
        spec: &DeviceSpec,
        ports: &mut PortBinder<'_>,
    ) -> Result<Box<dyn Endpoint>, GraphError> {
        match spec.kind.as_str() {
            "drive_base" => DriveBaseEndpoint::bind(ScriptedBase { cycle: 0, x: 0.0 }, ports),
            "wifi" => WifiEndpoint::bind(FaultyWifi::new(), ports),
            _ => Err(unknown_device(spec, "test", &["drive_base", "wifi"])),
        }
    }
}

/// A planner thread that answers every request at once, sometimes with garbage, and every ping.
fn scripted_planner(setup: IpcSetup, stop: Arc<AtomicBool>) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        let node = ipc::open_node("noalloc-planner", setup.config.as_deref()).expect("node");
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
        let mut n = 0u64;
        while !stop.load(Ordering::Relaxed) {
            while let Ok(Some(r)) = requests.receive() {
                n += 1;
                let mut p = Plan {
                    request_seq: r.seq,
                    plan_seq: n,
                    status: plan_status::OK,
                    len: 3,
                    ..Plan::default()
                };
                p.waypoints[0] = Point2 { x: 0.0, y: 1.0 };
                p.waypoints[1] = Point2 { x: 5.0, y: 1.0 };
                p.waypoints[2] = Point2 { x: 10.0, y: 3.0 };
                if n.is_multiple_of(7) {
                    p.len = u32::MAX; // garbage length: must be clamped, not indexed
                    p.waypoints[1] = Point2 {
                        x: f64::NAN,
                        y: f64::INFINITY,
                    };
                }
                let _ = plans.send_copy(p);
            }
            while let Ok(Some(p)) = pings.receive() {
                let _ = pongs.send_copy(Pong {
                    seq: p.seq,
                    stamp_ns: 0,
                    map_epoch: 0,
                });
            }
            std::thread::sleep(Duration::from_micros(50));
        }
    })
}

/// Between cycles: waits (up to 200 ms) for the answers to what the cycle asked.
fn wait_for_answers(lp: &mut ControlLoop<StepClock, AnyTask>) {
    let sent: Vec<_> = lp
        .endpoint::<IpcOutbound>(runtime::ipc_ports::IPC_PUBLISH)
        .map(|o| o.sent_requests().to_vec())
        .unwrap_or_default();
    let start = Instant::now();
    while start.elapsed() < Duration::from_millis(200) {
        let Some(inbound) = lp.endpoint::<IpcInbound>("ipc") else {
            return;
        };
        inbound.poll();
        if sent.iter().all(|r| {
            inbound
                .seen(r.replied_by)
                .is_some_and(|s| s.answered >= r.id)
        }) {
            return;
        }
        std::thread::sleep(Duration::from_micros(20));
    }
}

fn ugv_loop(estimator: &str, tag: &str) -> (ControlLoop<StepClock, AnyTask>, IpcSetup) {
    let mut robot = settings::load_robot(&root().join("config/robots/ugv.toml")).expect("robot");
    for t in &mut robot.graph.tasks {
        if t.kind == "radio" {
            t.config
                .insert("estimator".into(), toml::Value::String(estimator.into()));
        }
    }
    let goals = [settings::mission::Goal {
        x: 100.0,
        y: 100.0,
        tolerance_m: 0.3,
    }];
    let ctx = BuildContext {
        robot: &robot,
        mission: None,
        goals: &goals,
        period_ns: robot.period_ns(),
    };
    let setup = ipc_setup(tag, &robot.name);
    let graph = build_graph::<AnyTask>(&robot.graph, &ctx, &mut UgvDevices, &setup).expect("graph");
    let mut lp = ControlLoop::new(StepClock(0), graph, false).expect("loop");
    lp.activate().expect("activates");
    (lp, setup)
}

#[test]
fn the_ugv_graph_never_allocates_even_under_faults() {
    for (estimator, tag) in [("world_fit", "wf"), ("finite_difference", "fd")] {
        let (mut lp, setup) = ugv_loop(estimator, tag);
        let stop = Arc::new(AtomicBool::new(false));
        let planner = scripted_planner(setup, stop.clone());
        let safe = lp.slot::<ipc::SafeReasons>("safety.reasons").expect("slot");
        let sample = lp
            .slot::<Option<ipc::RadioSample>>("radio.sample")
            .expect("slot");
        let doa = lp
            .slot::<Option<ipc::DoaReport>>("radio.doa")
            .expect("slot");
        let accepted = lp
            .slot::<tasks::ugv::ActivePlan>("plan_client.plan")
            .expect("slot");
        // Start-up: the first cycles may touch lazily initialised state.
        for _ in 0..5 {
            lp.cycle();
            lp.log_events();
            wait_for_answers(&mut lp);
            lp.sleep();
        }
        let (mut safe_seen, mut samples, mut reports, mut valid, mut plans) =
            (0, 0u64, 0u64, 0u64, 0);
        for _ in 0..20_000 {
            lp.cycle();
            let alloc_free = thread_allocations();
            safe_seen += u32::from(!lp.read(safe).expect("read").is_empty());
            samples += u64::from(lp.read(sample).expect("read").is_some());
            if let Some(d) = *lp.read(doa).expect("read") {
                reports += 1;
                valid += u64::from(d.status == 0);
                assert!(d.doa_robot_rad.is_finite() && d.confidence.is_finite());
            }
            plans += u32::from(lp.read(accepted).expect("read").valid);
            // Reading slots between cycles does not allocate either; waiting for the planner is
            // the runner's work between cycles, not the loop's.
            assert_eq!(thread_allocations(), alloc_free);
            wait_for_answers(&mut lp);
            lp.sleep();
        }
        assert_eq!(
            lp.stats().alloc_per_cycle_max,
            0,
            "a cycle allocated ({estimator})"
        );
        assert_eq!(lp.stats().cycles, 20_005);
        // The scripted faults drove the safe state, plans were followed, and every radio sample
        // (200 s at 5 Hz) went out with DoA reports on them.
        assert!(safe_seen > 100, "safe state seen in {safe_seen} cycles");
        assert!(plans > 1000, "a plan was followed in {plans} cycles");
        assert!(samples >= 990, "{samples} radio samples");
        assert!(reports >= samples / 2, "{reports} DoA reports");
        if estimator == "world_fit" {
            assert!(valid > 0, "no valid DoA in {reports} reports");
        }
        stop.store(true, Ordering::Relaxed);
        planner.join().expect("planner");
        lp.shut_down();
    }
}

/// An operator station stand-in on real iceoryx2: commands at 20 Hz (wall time) in both modes,
/// with garbage among them (NaN, out of range, unknown modes) and silent stretches.
fn scripted_operator(setup: IpcSetup, stop: Arc<AtomicBool>) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        let node = ipc::open_node("noalloc-operator", setup.config.as_deref()).expect("node");
        let port = catalogue::OPERATOR_COMMAND
            .publisher(&node, &setup.namespace, &setup.robot)
            .expect("publisher");
        let mut seq = 0u64;
        while !stop.load(Ordering::Relaxed) {
            seq += 1;
            let phase = seq % 40;
            if phase >= 30 {
                // Silence: the teleop task times out and the base stops.
                std::thread::sleep(Duration::from_millis(5));
                continue;
            }
            let garbage = seq.is_multiple_of(7);
            let c = ipc::OperatorCommand {
                seq,
                sent_unix_ns: 0,
                mode: if garbage { 9 } else { (seq / 40 % 2) as u32 },
                reserved: 0,
                forward: if seq.is_multiple_of(11) {
                    f64::NAN
                } else {
                    0.8
                },
                turn: if seq.is_multiple_of(13) { 4.0 } else { -0.3 },
                pan: 0.5,
            };
            let _ = port.send_copy(c);
            std::thread::sleep(Duration::from_millis(1));
        }
    })
}

/// The teleoperation graph of `config/robots/ugv_operated.toml` on the scripted devices, in
/// iceoryx2 namespace tag `tag`.
fn operated_graph(tag: &str) -> (runtime::Graph<AnyTask>, IpcSetup) {
    let robot =
        settings::load_robot(&root().join("config/robots/ugv_operated.toml")).expect("robot");
    let ctx = BuildContext {
        robot: &robot,
        mission: None,
        goals: &[],
        period_ns: robot.period_ns(),
    };
    let setup = ipc_setup(tag, &robot.name);
    let graph = build_graph::<AnyTask>(&robot.graph, &ctx, &mut UgvDevices, &setup).expect("graph");
    (graph, setup)
}

#[test]
fn the_operated_ugv_graph_never_allocates_with_commands_garbage_and_silence() {
    let (graph, setup) = operated_graph("op");
    let mut lp = ControlLoop::new(StepClock(0), graph, false).expect("loop");
    lp.activate().expect("activates");
    let stop = Arc::new(AtomicBool::new(false));
    let operator = scripted_operator(setup, stop.clone());
    let command = lp.slot::<VelocityCommand>("safety.command").expect("slot");
    let received = lp
        .slot::<Option<ipc::OperatorCommand>>("ipc.operator_command")
        .expect("slot");
    lp.between_cycles();
    for _ in 0..5 {
        lp.cycle();
        lp.log_events();
        lp.between_cycles();
        lp.sleep();
    }
    let (mut moving, mut stopped, mut commands) = (0u32, 0u32, 0u32);
    for _ in 0..5_000 {
        lp.cycle();
        let alloc_free = thread_allocations();
        let c = *lp.read(command).expect("read");
        assert!(c.linear_mps.is_finite() && c.angular_radps.is_finite());
        if c == VelocityCommand::STOP {
            stopped += 1;
        } else {
            moving += 1;
        }
        commands += u32::from(lp.read(received).expect("read").is_some());
        assert_eq!(thread_allocations(), alloc_free);
        // The operator thread runs on wall time; a cycle here is simulated time.
        std::thread::sleep(Duration::from_micros(200));
        // A station or bridge may connect at any time: its connection (which allocates) is
        // taken between cycles, as every runner does.
        lp.between_cycles();
        lp.sleep();
    }
    assert_eq!(lp.stats().alloc_per_cycle_max, 0, "a cycle allocated");
    assert!(commands > 100, "{commands} operator commands received");
    assert!(
        moving > 100 && stopped > 10,
        "moving {moving}, stopped {stopped} cycles"
    );
    stop.store(true, Ordering::Relaxed);
    operator.join().expect("operator");
    lp.shut_down();
}

/// A clock whose sleep is when the operator's side comes up: the bridge (a new iceoryx2
/// publisher) appears while the loop sleeps, as it does when a bridge restarts mid-run.
struct PublisherDuringSleep {
    now: Nanos,
    setup: IpcSetup,
    node: Option<ipc::IpcNode>,
    port: Option<ipc::IpcPublisher<ipc::OperatorCommand>>,
    at_cycle: u64,
    sleeps: u64,
}

impl hal::clock::Clock for PublisherDuringSleep {
    fn now(&self) -> Nanos {
        self.now
    }

    fn sleep_until(&mut self, deadline: Nanos) {
        self.now = self.now.max(deadline);
        self.sleeps += 1;
        if self.sleeps == self.at_cycle {
            let node =
                ipc::open_node("noalloc-late-bridge", self.setup.config.as_deref()).expect("node");
            let port = catalogue::OPERATOR_COMMAND
                .publisher(&node, &self.setup.namespace, &self.setup.robot)
                .expect("publisher");
            let c = ipc::OperatorCommand {
                seq: 1,
                forward: 0.5,
                ..Default::default()
            };
            port.send_copy(c).expect("sent");
            self.node = Some(node);
            self.port = Some(port);
        }
    }
}

#[test]
fn a_publisher_that_appears_while_the_loop_sleeps_is_connected_outside_the_cycle() {
    let (graph, setup) = operated_graph("late");
    let clock = PublisherDuringSleep {
        now: 0,
        setup: setup.clone(),
        node: None,
        port: None,
        at_cycle: 20,
        sleeps: 0,
    };
    let mut lp = ControlLoop::new(clock, graph, false).expect("loop");
    lp.activate().expect("activates");
    let received = lp
        .slot::<Option<ipc::OperatorCommand>>("ipc.operator_command")
        .expect("slot");
    lp.between_cycles();
    let mut got = false;
    for _ in 0..40 {
        lp.cycle();
        got |= lp.read(received).expect("read").is_some();
        lp.between_cycles();
        lp.sleep();
    }
    assert!(lp.clock().port.is_some(), "the publisher came up");
    assert!(got, "its command reached the loop");
    assert_eq!(
        lp.stats().alloc_per_cycle_max,
        0,
        "connecting to the new publisher happened inside a cycle"
    );
    lp.shut_down();
}

/// A point robot that integrates its commands, with stale stretches and NaN readings.
struct ScriptedRobot {
    p: [f64; 2],
    v: [f64; 2],
    n: u64,
    index: usize,
}

impl Device for ScriptedRobot {
    type Error = ErrorKind;
    fn safe_state(&mut self, _: Nanos) -> Result<(), ErrorKind> {
        self.v = [0.0; 2];
        Ok(())
    }
}

impl PointRobot for ScriptedRobot {
    fn read_state(&mut self, now: Nanos) -> Reading<PointState> {
        self.n += 1;
        let s = PointState {
            p: self.p,
            v: self.v,
        };
        match (self.n + self.index as u64 * 13) % 400 {
            100..=140 => Reading::failed(s, ErrorKind::Timeout, now),
            200 => Reading::fresh(
                PointState {
                    p: [f64::NAN, 0.0],
                    v: self.v,
                },
                now,
            ),
            _ => Reading::fresh(s, now),
        }
    }

    fn command(&mut self, a: [f64; 2], _now: Nanos) -> Result<(), ErrorKind> {
        assert!(a[0].is_finite() && a[1].is_finite());
        for ((v, p), a) in self.v.iter_mut().zip(&mut self.p).zip(a) {
            *v += a * 0.01;
            *p += *v * 0.01;
        }
        if self.n.is_multiple_of(53) {
            Err(ErrorKind::Busy)
        } else {
            Ok(())
        }
    }
}

/// A straight timed path of `n` states, 0.2 s apart.
fn straight_plan(n: usize) -> FormationPlan {
    let mut p = FormationPlan {
        request_seq: 1,
        plan_seq: 1,
        dt_s: 0.2,
        status: formation_status::OK,
        len: n as u32,
        ..FormationPlan::default()
    };
    for k in 0..n {
        let t = 0.2 * k as f64;
        let total = 0.2 * (n - 1) as f64;
        let v = (0.1 * t).min(0.4).min(0.1 * (total - t)).max(0.0);
        let x = if k == 0 {
            0.0
        } else {
            p.states[k - 1].x + v * 0.2
        };
        p.states[k] = FormationState {
            t_s: t,
            x,
            y: 0.0,
            theta: 0.0,
        };
    }
    p
}

struct TeamDevices {
    offsets: Vec<[f64; 2]>,
    /// One robot of a distributed team: its slot (its robot is the graph's robot 0).
    member: Option<usize>,
    /// The plan's common start, ns (`ipc::START_ON_ARRIVAL`: when it reaches the loop).
    start_ns: u64,
}

impl DeviceFactory for TeamDevices {
    fn device(
        &mut self,
        spec: &DeviceSpec,
        ports: &mut PortBinder<'_>,
    ) -> Result<Box<dyn Endpoint>, GraphError> {
        match spec.kind.as_str() {
            "point_robot" => {
                let index = spec.config["index"].as_integer().expect("index") as usize;
                let robot = ScriptedRobot {
                    p: self.offsets[self.member.unwrap_or(index)],
                    v: [0.0; 2],
                    n: 0,
                    index,
                };
                PointRobotEndpoint::bind(robot, ports)
            }
            "setpoint_feed" => {
                let cfg = FeedConfig {
                    period_s: 0.01,
                    offsets: self.offsets.clone(),
                    limits: SetpointLimits {
                        max_velocity_mps: 0.6,
                        max_acceleration_mps2: 0.5,
                        max_jerk_mps3: 1.5,
                    },
                    request_seq: 1,
                    member: self.member,
                };
                let mut plan = straight_plan(400);
                plan.start_ns = self.start_ns;
                let mut script = Some(plan);
                let plans = move || {
                    Ok(Box::new(move || script.take()) as tasks::formation::feed::PlanSource)
                };
                Ok(Box::new(SetpointFeed::bind(cfg, plans, ports)?))
            }
            _ => Err(unknown_device(
                spec,
                "test",
                &["point_robot", "setpoint_feed"],
            )),
        }
    }
}

#[test]
fn the_formation_graph_never_allocates_while_ruckig_runs_beside_it() {
    let (mission, robot) =
        settings::load_mission(&root().join("config/missions/formation_carry.toml"))
            .expect("mission");
    let ctx = BuildContext {
        robot: &robot,
        mission: Some(&mission),
        goals: &mission.goals,
        period_ns: robot.period_ns(),
    };
    let offsets = mission
        .formation
        .as_ref()
        .expect("formation")
        .offsets
        .clone();
    let graph = build_graph::<AnyTask>(
        &robot.graph,
        &ctx,
        &mut TeamDevices {
            offsets,
            member: None,
            start_ns: ipc::START_ON_ARRIVAL,
        },
        &ipc_setup("team", &robot.name),
    )
    .expect("graph");
    let mut lp = ControlLoop::new(StepClock(0), graph, false).expect("loop");
    lp.activate().expect("activates");
    let guard = lp.slot::<ipc::SafeReasons>("guard.reasons").expect("slot");
    let mut braked = 0;
    for k in 0..12_000 {
        if let Some(feed) = lp.endpoint::<SetpointFeed>("trajectory") {
            feed.wait_ready(Duration::from_secs(5));
        }
        lp.cycle();
        braked += u32::from(k > 100 && !lp.read(guard).expect("read").is_empty());
        lp.log_events();
        lp.sleep();
    }
    assert_eq!(lp.stats().alloc_per_cycle_max, 0, "a cycle allocated");
    assert!(
        braked > 100,
        "the stale readings braked the team in {braked} cycles"
    );
    let feed = lp.endpoint::<SetpointFeed>("trajectory").expect("feed");
    assert!(feed.produced() > 7000, "{} frames", feed.produced());
    lp.shut_down();
}

#[test]
fn a_distributed_members_graph_never_allocates_waiting_for_the_start_or_publishing_its_state() {
    let (mut mission, mut robot) =
        settings::load_mission(&root().join("config/missions/formation_carry_distributed.toml"))
            .expect("mission");
    let offsets = mission
        .formation
        .as_ref()
        .expect("formation")
        .offsets
        .clone();
    // What `formation-member --member 3` builds: a one-robot formation of slot 3.
    if let Some(f) = mission.formation.as_mut() {
        f.offsets = vec![offsets[3]];
    }
    robot.name = "carrier3".into();
    let ctx = BuildContext {
        robot: &robot,
        mission: Some(&mission),
        goals: &mission.goals,
        period_ns: robot.period_ns(),
    };
    let graph = build_graph::<AnyTask>(
        &robot.graph,
        &ctx,
        &mut TeamDevices {
            offsets,
            member: Some(3),
            // The motion starts 2 s in: 200 cycles of waiting with the plan's frames queued.
            start_ns: 2_000_000_000,
        },
        &ipc_setup("member", &robot.name),
    )
    .expect("graph");
    let mut lp = ControlLoop::new(StepClock(0), graph, false).expect("loop");
    lp.activate().expect("activates");
    let state = lp
        .slot::<Option<ipc::FormationMemberState>>("member.state")
        .expect("slot");
    let mut moving = 0;
    for _ in 0..6_000 {
        if let Some(feed) = lp.endpoint::<SetpointFeed>("trajectory") {
            feed.wait_ready(Duration::from_secs(5));
        }
        lp.cycle();
        let s = lp.read(state).expect("read").expect("a state every cycle");
        moving += s.moving;
        lp.log_events();
        lp.sleep();
    }
    assert_eq!(lp.stats().alloc_per_cycle_max, 0, "a cycle allocated");
    let feed = lp.endpoint::<SetpointFeed>("trajectory").expect("feed");
    assert_eq!(feed.motion_start_ns(), Some(2_000_000_000));
    // Still for the 200 cycles before the start and the start's own (frame 0), then moving:
    // the 80 s plan outlasts the 60 s run.
    assert_eq!(moving, 6_000 - 201, "moving in {moving} of 6000 cycles");
    lp.shut_down();
}

#[test]
fn the_counter_counts() {
    let before = thread_allocations();
    let v: Vec<u8> = Vec::with_capacity(16);
    assert!(thread_allocations() > before);
    drop(v);
}
