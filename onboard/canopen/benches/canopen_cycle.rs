//! One CANopen cycle of the UGV with its arm, and the bus load that traffic makes.
//!
//! `cargo bench -p canopen --bench canopen_cycle`.
//!
//! 1. Cycle: every PDO of two CSV track drives, six CSP joints and a force sensor decoded
//!    (`on_frame`: 2 TPDOs per drive, one sensor frame) and every RPDO and SYNC encoded
//!    (`update`), with the drives enabled; median and p99 over many cycles after a warm-up.
//! 2. Bus load at 1 Mbit/s on the simulated bus (exact bit stuffing): per SYNC each drive's
//!    RPDO and two TPDOs, the SYNC, the sensor's 8-byte frame at 1 kHz and every node's
//!    heartbeat at 20 ms, for track and arm rates from 100 Hz to 1 kHz (arm and tracks on
//!    their own SYNC grids); mean and worst 100 ms load and frame latency (queued to received).

use std::hint::black_box;
use std::time::Instant;

use canopen::drive::{
    Cia402Drive, CyclicMode, DriveCommand, DriveConfig, DrivePhase, DriveScaling,
};
use canopen::pdo::{MappedObject, PdoMapping};
use canopen::{NodeId, TxQueue, io};
use hal::can::CanFrame;
use sim_hal::can::{
    BusConfig, SharedCanNetwork, SimCanBus, SimCanNetwork, SimDrive, SimDriveConfig,
};

const WARM_UP: usize = 2_000;
const MEASURED: usize = 50_000;
/// The sensor's COB-ID in this bench (our choice; the Optoforce driver configures its own).
const SENSOR_ID: u16 = 0x1A0;

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn scaling() -> DriveScaling {
    DriveScaling {
        counts_per_motor_rev: 16_384.0,
        gear_ratio: 50.0,
        rated_torque_nm: 0.32,
    }
}

/// Eight drives brought up on the simulated bus; the TPDO frames of one SYNC.
fn enabled_drives() -> (Vec<Cia402Drive>, Vec<CanFrame>) {
    let mut net = SimCanNetwork::new(BusConfig::default());
    let modes: Vec<CyclicMode> = (0..8)
        .map(|k| {
            if k < 2 {
                CyclicMode::Velocity
            } else {
                CyclicMode::Position
            }
        })
        .collect();
    for k in 0..8 {
        net.add_device(Box::new(
            SimDrive::new(SimDriveConfig::new(k + 1, "d")).expect("valid"),
        ));
    }
    let net = SharedCanNetwork::new(net);
    let mut port = net.port();
    let mut drives: Vec<Cia402Drive> = modes
        .iter()
        .enumerate()
        .map(|(k, &m)| {
            Cia402Drive::new(DriveConfig::new(
                NodeId::new(k as u8 + 1).expect("valid"),
                m,
                scaling(),
            ))
        })
        .collect();
    let mut tx = TxQueue::new();
    let cmd = DriveCommand {
        enable: true,
        ..DriveCommand::default()
    };
    let mut last = Vec::new();
    for k in 1..=2_000u64 {
        let now = k * 5_000_000;
        net.step_to(now);
        last.clear();
        io::receive(&mut port, 256, |r| {
            if let Ok(f) = r {
                last.push(f);
                drives.iter_mut().any(|d| d.on_frame(now, &f));
            }
        });
        for d in &mut drives {
            d.update(now, &cmd, &mut tx);
        }
        tx.push(CanFrame::standard(0x80, &[]).expect("valid"));
        let _ = tx.flush(&mut port);
        if k > 10
            && drives
                .iter()
                .all(|d| d.status().phase == DrivePhase::Enabled)
            && last.len() >= 16
        {
            break;
        }
    }
    assert!(
        drives
            .iter()
            .all(|d| d.status().phase == DrivePhase::Enabled),
        "bring-up"
    );
    let tpdos = last
        .into_iter()
        .filter(|f| matches!(f.raw_id() & 0x780, 0x180 | 0x280))
        .collect();
    (drives, tpdos)
}

fn bench_cycle() {
    let (mut drives, mut frames) = enabled_drives();
    // The force sensor's frame: sample counter, status, Fx, Fy, Fz as 16-bit counts (issue 11
    // part 4), decoded through the same PDO fields.
    let sensor = PdoMapping::new(&[
        MappedObject::new(0x2000, 1, 8),
        MappedObject::new(0x2000, 2, 8),
        MappedObject::new(0x2000, 3, 16),
        MappedObject::new(0x2000, 4, 16),
        MappedObject::new(0x2000, 5, 16),
    ])
    .expect("fits");
    let fields: Vec<_> = (1..=5)
        .map(|s| sensor.field(0x2000, s).expect("mapped"))
        .collect();
    frames.push(
        CanFrame::standard(SENSOR_ID, &[7, 0, 0x10, 0, 0xF0, 0xFF, 0x00, 0x02]).expect("valid"),
    );
    let mut tx = TxQueue::new();
    let mut times = Vec::with_capacity(MEASURED);
    let mut t = 1u64 << 40;
    for k in 0..WARM_UP + MEASURED {
        t += 1_000_000;
        let start = Instant::now();
        let mut force = 0i32;
        for f in &frames {
            if f.standard_id() == Some(SENSOR_ID) {
                force += fields
                    .iter()
                    .map(|fl| fl.get_signed(f.data8()))
                    .sum::<i32>();
            } else {
                drives.iter_mut().any(|d| d.on_frame(t, f));
            }
        }
        for (j, d) in drives.iter_mut().enumerate() {
            let cmd = DriveCommand {
                enable: true,
                target: j as f64 * 0.1,
                ..DriveCommand::default()
            };
            black_box(d.update(t, &cmd, &mut tx));
        }
        tx.push(CanFrame::standard(0x80, &[]).expect("valid"));
        while let Some(f) = tx.pop() {
            black_box(f);
        }
        black_box(force);
        let dt = start.elapsed().as_secs_f64() * 1e6;
        if k >= WARM_UP {
            times.push(dt);
        }
    }
    times.sort_by(f64::total_cmp);
    println!(
        "canopen cycle (2 CSV + 6 CSP drives, 17 frames decoded, 9 encoded): median {:.2} us, p99 {:.2} us, max {:.2} us ({} cycles)",
        percentile(&times, 0.5),
        percentile(&times, 0.99),
        times.last().copied().unwrap_or(f64::NAN),
        times.len()
    );
}

/// Simulated traffic: tracks (nodes 1-2) and arm (3-8) at their rates, sensor (node 9) at
/// 1 kHz, the master (node 0) sending RPDOs and SYNC; 2 s of bus time.
fn bus_load(track_hz: u64, arm_hz: u64) {
    let mut bus = SimCanBus::new(BusConfig::default());
    let master = bus.attach();
    let nodes: Vec<_> = (1..=9).map(|_| bus.attach()).collect();
    let rx = bus.attach();
    let f6 = |id: u16| CanFrame::standard(id, &[0x0F, 0, 0x12, 0x34, 0x56, 0x78]).expect("valid");
    let end = 2_000_000_000u64;
    let (tp, ap, sp, hp) = (
        1_000_000_000 / track_hz,
        1_000_000_000 / arm_hz,
        1_000_000,
        20_000_000,
    );
    let mut worst: f64 = 0.0;
    let mut t = 0;
    while t < end {
        bus.step_to(t);
        while bus.receive(rx).is_some() {}
        for n in nodes.iter().chain([&master]) {
            while bus.receive(*n).is_some() {}
        }
        let groups: [(u64, std::ops::RangeInclusive<u16>); 2] = [(tp, 1..=2), (ap, 3..=8)];
        for (period, ids) in groups {
            if t % period == 0 {
                for id in ids.clone() {
                    let _ = bus.transmit(master, f6(0x200 + id));
                }
                let _ = bus.transmit(master, CanFrame::standard(0x80, &[]).expect("valid"));
                for id in ids {
                    let n = nodes[usize::from(id) - 1];
                    let _ = bus.transmit(n, f6(0x180 + id));
                    let _ = bus.transmit(n, f6(0x280 + id));
                }
            }
        }
        if t % sp == 0 {
            let _ = bus.transmit(
                nodes[8],
                CanFrame::standard(SENSOR_ID, &[1, 0, 2, 0, 3, 0, 4, 0]).expect("valid"),
            );
        }
        if t % hp == 0 {
            for (k, n) in nodes.iter().enumerate() {
                let _ = bus.transmit(
                    *n,
                    CanFrame::standard(0x701 + k as u16, &[5]).expect("valid"),
                );
            }
        }
        t += 100_000;
        if t > 200_000_000 {
            worst = worst.max(bus.load());
        }
    }
    bus.step_to(end);
    let s = bus.stats();
    let us = |v: Option<u64>| v.map_or(f64::NAN, |n| n as f64 / 1e3);
    println!(
        "bus 1 Mbit/s, tracks {track_hz} Hz, arm {arm_hz} Hz, sensor 1 kHz: load mean {:.1} %, worst 100 ms {:.1} %; latency p50 {:.0} us, p99 {:.0} us, max {:.0} us ({} frames)",
        100.0 * s.mean_load(end),
        100.0 * worst,
        us(s.latency_percentile(0.5)),
        us(s.latency_percentile(0.99)),
        s.latency_max() as f64 / 1e3,
        s.counters.frames
    );
}

fn main() {
    bench_cycle();
    for (tr, arm) in [
        (100, 100),
        // The arm robot's rates (config/robots/arm.toml: the arm at 200 Hz) beside 100 Hz tracks.
        (100, 200),
        (250, 250),
        (500, 100),
        (500, 250),
        (1_000, 100),
        (1_000, 250),
        (1_000, 1_000),
    ] {
        bus_load(tr, arm);
    }
}
