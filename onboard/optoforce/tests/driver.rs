//! The driver against the simulated sensor on the simulated bus: counts become newtons with
//! the sheet's sensitivities, the tare removes the offset, a silence goes stale then lost and
//! recovers, lost frames show as counter gaps, a status fault fails the reading, and a read
//! allocates nothing.

use canopen::TxQueue;
use hal::force::ForceSensor;
use hal::force_frame::FrameLayout;
use hal::{ErrorKind, Status};
use optoforce::{Optoforce, OptoforceConfig};
use runtime::alloc_count::{CountingAllocator, thread_allocations};
use sim_hal::arm::{SimOptoforce, SimSensorConfig};
use sim_hal::can::{BusConfig, NodeHandle, SharedCanNetwork, SimCanNetwork, SimCanPort};

#[global_allocator]
static ALLOCATOR: CountingAllocator<std::alloc::System> = CountingAllocator(std::alloc::System);

const SHEET: [f64; 3] = [652.8, 658.1, 98.4];

fn rig(noise: f64, offset: [f64; 3]) -> (SharedCanNetwork, NodeHandle, Optoforce<SimCanPort>) {
    let mut net = SimCanNetwork::new(BusConfig::default());
    let h = net.add_device(Box::new(SimOptoforce::new(SimSensorConfig {
        layout: FrameLayout::OMD,
        counts_per_n: SHEET,
        period_ns: 1_000_000,
        noise_n: noise,
        drift_n: 0.0,
        offset_n: offset,
        seed: 5,
    })));
    let net = SharedCanNetwork::new(net);
    let drv = Optoforce::new(
        net.port(),
        OptoforceConfig {
            layout: FrameLayout::OMD,
            counts_per_n: SHEET,
            fault_mask: 0xFF,
            stale_ns: 5_000_000,
            lost_ns: 10_000_000,
        },
    );
    (net, h, drv)
}

fn sensor(net: &SharedCanNetwork, h: NodeHandle, f: impl FnOnce(&mut SimOptoforce)) {
    net.with((), |n| {
        if let Some(s) = n.device_mut::<SimOptoforce>(h) {
            f(s)
        }
    });
}

#[test]
fn converts_tares_and_detects_silence() {
    let (net, h, mut drv) = rig(0.0, [0.4, -0.3, 1.0]);
    let mut now = 0;
    let step = |drv: &mut Optoforce<SimCanPort>, now: &mut u64| {
        *now += 5_000_000;
        net.step_to(*now);
        drv.read_wrench(*now)
    };
    let r = step(&mut drv, &mut now);
    assert_eq!(r.status, Status::Fresh);
    // Counts round to 1/sensitivity: within half a count.
    for (k, want) in [0.4, -0.3, 1.0].iter().enumerate() {
        assert!(
            (r.value.force_n[k] - want).abs() <= 0.5 / SHEET[k] + 1e-12,
            "{k}"
        );
    }
    drv.tare().expect("tare");
    sensor(&net, h, |s| s.set_force([0.0, 0.0, -5.0]));
    let _ = step(&mut drv, &mut now);
    let r = step(&mut drv, &mut now);
    assert!((r.value.force_n[2] + 5.0).abs() < 0.02, "{:?}", r.value);
    assert!(r.value.force_n[0].abs() < 0.01);
    sensor(&net, h, |s| s.set_silent(true));
    let statuses: Vec<Status> = (0..4).map(|_| step(&mut drv, &mut now).status).collect();
    assert_eq!(
        statuses[0],
        Status::Fresh,
        "frames queued before the silence"
    );
    assert!(statuses.contains(&Status::Stale));
    assert_eq!(statuses[3], Status::Failed(ErrorKind::Timeout));
    assert!(drv.health().lost);
    sensor(&net, h, |s| s.set_silent(false));
    let _ = step(&mut drv, &mut now);
    assert_eq!(step(&mut drv, &mut now).status, Status::Fresh);
    let hl = drv.health();
    assert_eq!(hl.silences, 1);
    // The samples not sent during the silence are one counter jump.
    assert_eq!(hl.counter_gaps, 1);
    assert!(hl.frames_missed >= 15, "{hl:?}");
}

#[test]
fn counts_lost_frames_status_faults_and_bus_errors() {
    let (net, h, mut drv) = rig(0.05, [0.0; 3]);
    net.with((), |n| {
        n.bus.faults.drop_probability = 0.05;
        n.bus.faults.corrupt_probability = 0.01;
    });
    let mut now = 0;
    for _ in 0..200 {
        now += 5_000_000;
        net.step_to(now);
        let _ = drv.read_wrench(now);
    }
    let hl = drv.health();
    assert!(
        hl.counter_gaps > 10 && hl.frames_missed >= hl.counter_gaps,
        "{hl:?}"
    );
    assert!(hl.bus_errors > 0, "{hl:?}");
    sensor(&net, h, |s| s.set_status(0x04));
    now += 5_000_000;
    net.step_to(now);
    let r = drv.read_wrench(now);
    assert_eq!(r.status, Status::Failed(ErrorKind::DeviceFault));
    assert!(drv.tare().is_err());
    assert_eq!(drv.health().status_faults, 1);
}

#[test]
fn a_read_allocates_nothing() {
    let (net, h, mut drv) = rig(0.05, [0.0; 3]);
    let mut now = 5_000_000;
    net.step_to(now);
    let _ = drv.read_wrench(now);
    let mut worst = 0;
    for k in 0..500 {
        now += 5_000_000;
        if k == 200 {
            sensor(&net, h, |s| s.set_silent(true));
        }
        if k == 300 {
            sensor(&net, h, |s| s.set_silent(false));
        }
        net.step_to(now);
        let before = thread_allocations();
        let _ = drv.read_wrench(now);
        let _ = drv.tare();
        worst = worst.max(thread_allocations() - before);
    }
    assert_eq!(worst, 0);
    let _ = TxQueue::new();
}
