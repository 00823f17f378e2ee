//! The simulated CAN bus: bit timing, arbitration by identifier, load and latency, injected
//! faults (lost, corrupted and error frames, bus-off and restart), determinism by seed, and the
//! bridge to another process over iceoryx2.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use canopen::drive::{
    Cia402Drive, CyclicMode, DriveCommand, DriveConfig, DrivePhase, DriveScaling,
};
use canopen::{NodeId, TxQueue, io};
use hal::Clock;
use hal::can::{BusState, CanErrorKind, CanFault, CanFrame};
use sim_hal::can::timing::{bits_ns, frame_bits};
use sim_hal::can::{BusConfig, SimCanBus, SimCanNetwork, SimDrive, SimDriveConfig, hil};

fn frame(id: u16, n: usize) -> CanFrame {
    CanFrame::standard(id, &[0xA5; 8][..n]).expect("valid")
}

fn drain(
    bus: &mut SimCanBus,
    node: sim_hal::can::NodeHandle,
) -> Vec<Result<(CanFrame, u64), CanFault>> {
    std::iter::from_fn(|| bus.receive(node)).collect()
}

#[test]
fn frames_are_timed_and_arbitrated_by_identifier() {
    let mut bus = SimCanBus::new(BusConfig::default());
    let (a, b, c, rx) = (bus.attach(), bus.attach(), bus.attach(), bus.attach());
    bus.transmit(a, frame(0x300, 8)).expect("room");
    bus.transmit(b, frame(0x100, 2)).expect("room");
    bus.transmit(c, frame(0x200, 0)).expect("room");
    bus.step_to(1_000_000);
    let got = drain(&mut bus, rx);
    let ids: Vec<u32> = got.iter().map(|r| r.expect("frame").0.raw_id()).collect();
    assert_eq!(ids, [0x100, 0x200, 0x300]);
    // Back to back at 1 Mbit/s: each frame ends its own bit count after the previous one.
    let mut t = 0;
    for r in &got {
        let (f, end) = r.expect("frame");
        t += bits_ns(frame_bits(&f), 1_000_000);
        assert_eq!(end, t);
    }
    // The sender does not receive its own frame.
    assert_eq!(drain(&mut bus, b).len(), 2);

    // A frame queued while the bus is busy waits; a lower id queued later, still before the bus
    // is free, wins the next arbitration.
    bus.transmit(a, frame(0x400, 8)).expect("room");
    bus.step_to(1_000_010);
    bus.transmit(b, frame(0x500, 8)).expect("room");
    bus.transmit(c, frame(0x050, 8)).expect("room");
    bus.step_to(2_000_000);
    let ids: Vec<u32> = drain(&mut bus, rx)
        .iter()
        .map(|r| r.expect("frame").0.raw_id())
        .collect();
    assert_eq!(ids, [0x400, 0x050, 0x500]);
    let s = bus.stats();
    assert_eq!(s.counters.frames, 6);
    assert!(
        s.latency_percentile(1.0).expect("frames")
            >= bits_ns(frame_bits(&frame(0x400, 8)), 1_000_000)
    );
}

#[test]
fn load_is_the_busy_fraction_of_the_window() {
    let mut bus = SimCanBus::new(BusConfig::default());
    let (a, _rx) = (bus.attach(), bus.attach());
    let f = frame(0x181, 8);
    for k in 0..1_000u64 {
        bus.step_to(k * 1_000_000);
        bus.transmit(a, f).expect("room");
    }
    bus.step_to(1_000_000_000);
    let expected = bits_ns(frame_bits(&f), 1_000_000) as f64 / 1e6;
    assert!(
        (bus.load() - expected).abs() < 0.01 * expected + 1e-3,
        "{} vs {expected}",
        bus.load()
    );
    assert!((bus.stats().mean_load(bus.now()) - expected).abs() < 0.01);
    // Nothing waited: every latency is the frame's own duration.
    assert_eq!(
        bus.stats().latency_max(),
        bits_ns(frame_bits(&f), 1_000_000)
    );
}

#[test]
fn lost_corrupted_and_error_frames_and_bus_off() {
    let mut bus = SimCanBus::new(BusConfig::default());
    let (a, rx) = (bus.attach(), bus.attach());
    bus.faults.drop_probability = 1.0;
    bus.transmit(a, frame(0x181, 8)).expect("room");
    bus.step_to(1_000_000);
    assert!(drain(&mut bus, rx).is_empty());
    assert_eq!(bus.stats().counters.dropped, 1);

    // Every frame corrupted: the receiver sees CRC errors, the sender retries, its TEC climbs by
    // 8 per attempt: error passive at 128, bus-off above 255.
    bus.faults.drop_probability = 0.0;
    bus.faults.corrupt_probability = 1.0;
    bus.transmit(a, frame(0x181, 8)).expect("room");
    bus.step_to(10_000_000);
    assert!(
        drain(&mut bus, rx)
            .iter()
            .all(|r| *r == Err(CanFault::Bus(CanErrorKind::Crc)))
    );
    let faults = drain(&mut bus, a);
    assert_eq!(faults, [Err(CanFault::ErrorPassive), Err(CanFault::BusOff)]);
    assert_eq!(bus.bus_state(a), BusState::BusOff);
    assert_eq!(
        bus.transmit(a, frame(1, 0)),
        Err(nb::Error::Other(CanFault::BusOff))
    );
    assert_eq!(bus.stats().counters.corrupted, 32);

    // A restart: the node rejoins after 128 × 11 bit times.
    bus.faults.corrupt_probability = 0.0;
    let t = bus.now();
    bus.restart(a);
    bus.step_to(t + 1_407_999);
    assert_eq!(bus.bus_state(a), BusState::BusOff);
    bus.step_to(t + 1_408_000);
    assert_eq!(
        (bus.bus_state(a), drain(&mut bus, a)),
        (BusState::ErrorActive, vec![Err(CanFault::Restarted)])
    );
    bus.transmit(a, frame(0x181, 1)).expect("room");
    bus.step_to(t + 3_000_000);
    assert!(matches!(drain(&mut bus, rx)[..], [Ok(_)]));

    // An error frame on the idle bus, and one that destroys a frame in flight (sent again).
    let t = bus.now();
    bus.inject_error_frame(t + 10);
    bus.step_to(t + 100_000);
    assert_eq!(
        drain(&mut bus, rx),
        [Err(CanFault::Bus(CanErrorKind::Form))]
    );
    let t = bus.now();
    bus.transmit(a, frame(0x181, 8)).expect("room");
    bus.inject_error_frame(t + 20_000);
    bus.step_to(t + 1_000_000);
    let r = drain(&mut bus, rx);
    assert!(
        matches!(r[..], [Err(CanFault::Bus(CanErrorKind::Crc)), Ok(_)]),
        "{r:?}"
    );

    // A forced bus-off (a transceiver fault) of the receiver.
    bus.force_bus_off(rx);
    assert_eq!(drain(&mut bus, rx), [Err(CanFault::BusOff)]);
}

/// Two drives at 1 kHz with random corruption and losses; the bus's trace hash and counters.
fn seeded_run(seed: u64) -> (u64, u64, u64) {
    let mut net = SimCanNetwork::new(BusConfig {
        seed,
        ..BusConfig::default()
    });
    net.bus.faults.corrupt_probability = 0.02;
    net.bus.faults.drop_probability = 0.01;
    for id in 1..=2 {
        net.add_device(Box::new(
            SimDrive::new(SimDriveConfig::new(id, "d")).expect("valid"),
        ));
    }
    let net = sim_hal::can::SharedCanNetwork::new(net);
    let mut port = net.port();
    let scaling = DriveScaling {
        counts_per_motor_rev: 16_384.0,
        gear_ratio: 50.0,
        rated_torque_nm: 0.32,
    };
    let mut drives: Vec<Cia402Drive> = (1..=2)
        .map(|id| {
            Cia402Drive::new(DriveConfig::new(
                NodeId::new(id).expect("valid"),
                CyclicMode::Velocity,
                scaling,
            ))
        })
        .collect();
    let mut tx = TxQueue::new();
    let cmd = DriveCommand {
        enable: true,
        target: 1.0,
        ..DriveCommand::default()
    };
    for k in 1..=1_000u64 {
        let now = k * 1_000_000;
        net.step_to(now);
        io::receive(&mut port, 256, |r| {
            for d in drives.iter_mut() {
                match r {
                    Ok(f) => {
                        d.on_frame(now, &f);
                    }
                    Err(e) => d.on_bus_fault(e),
                }
            }
        });
        for d in &mut drives {
            d.update(now, &cmd, &mut tx);
        }
        tx.push(CanFrame::standard(0x80, &[]).expect("valid"));
        let _ = tx.flush(&mut port);
    }
    net.with((0, 0, 0), |n| {
        let s = n.bus.stats();
        (s.trace_hash(), s.counters.frames, s.counters.corrupted)
    })
}

#[test]
fn same_seed_same_frames() {
    let a = seeded_run(7);
    assert_eq!(a, seeded_run(7));
    assert!(a.1 > 3_000 && a.2 > 0, "{a:?}");
    assert_ne!(a.0, seeded_run(8).0);
}

/// A real-time world in its own thread with one simulated drive; the controller's driver
/// reaches it over iceoryx2 through `HilCanBus` and brings it to operation enabled.
#[test]
fn a_drive_in_a_world_process_is_brought_up_over_iceoryx2() {
    let config = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/iceoryx2.toml");
    let ns = format!("canhil{}", std::process::id());
    let stop = Arc::new(AtomicBool::new(false));
    let world = {
        let (stop, ns, config) = (stop.clone(), ns.clone(), config.clone());
        std::thread::spawn(move || {
            let node = ipc::open_node(&format!("canworld{}", std::process::id()), Some(&config))
                .expect("node");
            let mut net = SimCanNetwork::new(BusConfig::default());
            net.add_device(Box::new(
                SimDrive::new(SimDriveConfig::new(3, "d")).expect("valid"),
            ));
            hil::run_can_world(
                sim_hal::can::SharedCanNetwork::new(net),
                RealClock::default(),
                &node,
                &ns,
                "ugv1",
                &stop,
            )
            .expect("runs");
        })
    };
    let node = ipc::open_node(
        &format!("cancontroller{}", std::process::id()),
        Some(&config),
    )
    .expect("node");
    let mut bus = hil::HilCanBus::connect(&node, Some(&config), &ns, "ugv1").expect("connects");
    let scaling = DriveScaling {
        counts_per_motor_rev: 16_384.0,
        gear_ratio: 50.0,
        rated_torque_nm: 0.32,
    };
    let mut cfg = DriveConfig::new(
        NodeId::new(3).expect("valid"),
        CyclicMode::Velocity,
        scaling,
    );
    // Wall-clock scheduling of a test machine: generous timeouts.
    cfg.heartbeat_timeout_ns = 500_000_000;
    cfg.pdo_timeout_ns = 500_000_000;
    cfg.sdo_timeout_ns = 200_000_000;
    let mut drive = Cia402Drive::new(cfg);
    let mut tx = TxQueue::new();
    let clock = RealClock::default();
    let cmd = DriveCommand {
        enable: true,
        target: 1.0,
        ..DriveCommand::default()
    };
    let t0 = Instant::now();
    let mut status = *drive.status();
    // The world needs a moment to create its services; the driver's boot timeout restarts.
    while t0.elapsed() < Duration::from_secs(10) {
        let now = clock.now();
        io::receive(&mut bus, 256, |r| match r {
            Ok(f) => {
                drive.on_frame(now, &f);
            }
            Err(e) => drive.on_bus_fault(e),
        });
        let reset = status.phase == DrivePhase::Faulted;
        status = drive.update(
            now,
            &DriveCommand {
                fault_reset: reset,
                ..cmd
            },
            &mut tx,
        );
        tx.push(CanFrame::standard(0x80, &[]).expect("valid"));
        let _ = tx.flush(&mut bus);
        if status.phase == DrivePhase::Enabled && (status.velocity_radps - 1.0).abs() < 0.05 {
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    stop.store(true, Ordering::Relaxed);
    world.join().expect("world ends");
    assert_eq!(status.phase, DrivePhase::Enabled, "{status:?}");
    assert!((status.velocity_radps - 1.0).abs() < 0.05, "{status:?}");
}

/// A monotonic clock from `Instant`, here, so the simulator's tests need not depend on the real
/// drivers.
struct RealClock(Instant);

impl Default for RealClock {
    fn default() -> Self {
        Self(Instant::now())
    }
}

impl Clock for RealClock {
    fn now(&self) -> u64 {
        self.0.elapsed().as_nanos() as u64
    }

    fn sleep_until(&mut self, deadline: u64) {
        let now = self.now();
        if deadline > now {
            std::thread::sleep(Duration::from_nanos(deadline - now));
        }
    }
}
