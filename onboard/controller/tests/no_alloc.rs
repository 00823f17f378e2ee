//! Proves the control loop allocates nothing and does not panic after start-up, under normal
//! inputs and under faults (failed and NaN odometry, a failing base, garbage plans, failed WiFi
//! adapters and NaN RSS).

use controller::alloc_count::{CountingAllocator, thread_allocations};
use controller::ports::MessagePorts;
use controller::ugv::{UgvInputs, UgvOutputs, UgvTaskConfig};
use controller::ugv_loop::UgvLoop;
use hal::base::{DriveBase, Odometry, VelocityCommand};
use hal::wifi::{AdapterPlacement, NoWifi, RssSample, WifiAdapters, WifiReadings};
use hal::{ErrorKind, Nanos, Reading};
use ipc::{Plan, Point2, Pong, Telemetry, plan_status};

#[global_allocator]
static ALLOCATOR: CountingAllocator<std::alloc::System> = CountingAllocator(std::alloc::System);

/// A clock that advances by whatever it is asked to sleep to.
struct StepClock(Nanos);

impl hal::Clock for StepClock {
    fn now(&self) -> Nanos {
        self.0
    }
    fn sleep_until(&mut self, deadline: Nanos) {
        self.0 = self.0.max(deadline);
    }
}

/// A base whose odometry and command acceptance follow a script of faults.
struct ScriptedBase {
    cycle: u64,
    x: f64,
}

impl DriveBase for ScriptedBase {
    type Error = ErrorKind;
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

/// A planner that answers every request at once, sometimes with garbage.
#[derive(Default)]
struct ScriptedPorts {
    pending_request: Option<u64>,
    pending_ping: Option<u64>,
    n: u64,
}

impl MessagePorts for ScriptedPorts {
    fn receive(&mut self, inputs: &mut UgvInputs) {
        self.n += 1;
        inputs.plan = self.pending_request.take().map(|seq| {
            let mut p = Plan {
                request_seq: seq,
                plan_seq: self.n,
                status: plan_status::OK,
                len: 3,
                ..Plan::default()
            };
            p.waypoints[0] = Point2 { x: 0.0, y: 1.0 };
            p.waypoints[1] = Point2 { x: 5.0, y: 1.0 };
            p.waypoints[2] = Point2 { x: 10.0, y: 3.0 };
            if self.n.is_multiple_of(7) {
                p.len = u32::MAX; // garbage length: must be clamped, not indexed
                p.waypoints[1] = Point2 {
                    x: f64::NAN,
                    y: f64::INFINITY,
                };
            }
            p
        });
        inputs.pong = self.pending_ping.take().map(|seq| Pong {
            seq,
            stamp_ns: 0,
            map_epoch: 0,
        });
    }
    fn publish(&mut self, o: &UgvOutputs) {
        if let Some(r) = o.plan_request {
            self.pending_request = Some(r.seq);
        }
        if let Some(p) = o.ping {
            self.pending_ping = Some(p.seq);
        }
    }
    fn publish_telemetry(&mut self, _: &Telemetry) {}
}

fn config() -> UgvTaskConfig {
    UgvTaskConfig {
        period_ns: 10_000_000,
        max_linear_mps: 1.0,
        max_angular_radps: 1.0,
        max_linear_accel_mps2: 1.0,
        max_angular_accel_radps2: 2.0,
        lookahead_m: 0.6,
        odometry_timeout_ns: 30_000_000,
        planner_timeout_ns: 500_000_000,
        ping_period_ns: 100_000_000,
        overrun_limit: 10,
        budgets_ns: [20_000; 5],
        goals: vec![controller::ugv::GoalSpec {
            x: 100.0,
            y: 100.0,
            tolerance_m: 0.3,
        }],
        radio: None,
    }
}

/// Simulated adapters in a radio world around one AP, with a failed adapter and, now and then,
/// NaN RSS and a second adapter failing and recovering.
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

impl WifiAdapters for FaultyWifi {
    fn adapter_count(&self) -> usize {
        self.sim.adapter_count()
    }
    fn placement(&self, index: usize) -> AdapterPlacement {
        self.sim.placement(index)
    }
    fn read_all(&mut self, now: Nanos, out: &mut WifiReadings) {
        self.n += 1;
        // The robot drives back and forth along y = 1 (the base's x follows its commands).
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

fn radio_config() -> UgvTaskConfig {
    UgvTaskConfig {
        radio: Some(controller::ugv::RadioTaskConfig::new(
            &settings::radio::RobotRadio::default(),
        )),
        ..config()
    }
}

#[test]
fn cycles_after_start_up_never_allocate_even_under_faults() {
    let mut lp = UgvLoop::new(
        StepClock(0),
        ScriptedBase { cycle: 0, x: 0.0 },
        NoWifi,
        &config(),
        true,
        false,
    );
    let mut ports = ScriptedPorts::default();
    // Start-up: the first cycles may touch lazily initialised state.
    for _ in 0..5 {
        lp.cycle(&mut ports);
        lp.clear_events();
        lp.sleep();
    }
    let before = thread_allocations();
    let mut safe_seen = 0;
    for _ in 0..20_000 {
        lp.cycle(&mut ports);
        if lp.outputs().state.safe_state != 0 {
            safe_seen += 1;
        }
        lp.clear_events();
        lp.sleep();
    }
    assert_eq!(thread_allocations() - before, 0, "the loop allocated");
    assert_eq!(lp.stats().alloc_per_cycle_max, 0);
    assert_eq!(lp.stats().cycles, 20_005);
    // The scripted faults must have driven the safe state (the test exercises the fault paths).
    assert!(safe_seen > 100, "safe state seen in {safe_seen} cycles");
}

#[test]
fn cycles_with_wifi_and_doa_never_allocate_even_under_faults() {
    for estimator in [
        doa::EstimatorKind::WorldFit,
        doa::EstimatorKind::FiniteDifference,
    ] {
        let mut config = radio_config();
        if let Some(r) = config.radio.as_mut() {
            r.doa.estimator = estimator;
        }
        let mut lp = UgvLoop::new(
            StepClock(0),
            ScriptedBase { cycle: 0, x: 0.0 },
            FaultyWifi::new(),
            &config,
            true,
            false,
        );
        let mut ports = ScriptedPorts::default();
        for _ in 0..5 {
            lp.cycle(&mut ports);
            lp.clear_events();
            lp.sleep();
        }
        let before = thread_allocations();
        let (mut samples, mut reports, mut valid) = (0u64, 0u64, 0u64);
        for _ in 0..20_000 {
            lp.cycle(&mut ports);
            let o = lp.outputs();
            samples += u64::from(o.radio_sample.is_some());
            if let Some(d) = o.doa {
                reports += 1;
                valid += u64::from(d.status == 0);
                assert!(d.doa_robot_rad.is_finite() && d.confidence.is_finite());
            }
            lp.clear_events();
            lp.sleep();
        }
        assert_eq!(
            thread_allocations() - before,
            0,
            "the loop allocated ({estimator:?})"
        );
        assert_eq!(lp.stats().alloc_per_cycle_max, 0);
        // 200 s at 5 Hz: every sample went out, and the DoA reported on them.
        assert!(samples >= 990, "{samples} radio samples");
        assert!(reports >= samples / 2, "{reports} DoA reports");
        if estimator == doa::EstimatorKind::WorldFit {
            assert!(valid > 0, "no valid DoA in {reports} reports");
        }
    }
}

#[test]
fn the_counter_counts() {
    let before = thread_allocations();
    let v: Vec<u8> = Vec::with_capacity(16);
    assert!(thread_allocations() > before);
    drop(v);
}
