//! Proves that the CANopen cyclic path allocates nothing after set-up: two CSV track drives and
//! six CSP joints on the simulated bus at 200 Hz (eight drives at 1 kHz would need 2.6 ms of a
//! 1 Mbit/s bus per millisecond: see the bus-load bench), brought up, driven, and through faults
//! (corrupted frames, an over-current trip and its fault reset, a frozen drive and its new
//! bring-up). Counted per thread with the runtime's counting allocator, as the loop counts;
//! the simulated world's step is counted too.

mod common;

use canopen::drive::{CyclicMode, DrivePhase};
use common::{Rig, enable};
use runtime::alloc_count::{CountingAllocator, thread_allocations};

#[global_allocator]
static ALLOCATOR: CountingAllocator<std::alloc::System> = CountingAllocator(std::alloc::System);

#[test]
fn the_cyclic_path_never_allocates() {
    let modes = [
        CyclicMode::Velocity,
        CyclicMode::Velocity,
        CyclicMode::Position,
        CyclicMode::Position,
        CyclicMode::Position,
        CyclicMode::Position,
        CyclicMode::Position,
        CyclicMode::Position,
    ];
    let mut rig = Rig::new(&modes, 5_000_000, 11);
    rig.net
        .with((), |n| n.bus.faults.corrupt_probability = 0.005);
    let mut cmds = [enable(0.0); 8];
    // Set-up ends with the first cycle (Vec capacities settle); every later cycle is counted.
    rig.cycle(&cmds);
    let mut worst = 0;
    let mut total = 0;
    for k in 1..2_000u64 {
        let t = k as f64 * 5e-3;
        for (j, c) in cmds.iter_mut().enumerate() {
            c.target = if j < 2 { 1.0 } else { 0.2 * t.sin() };
            c.fault_reset = rig.status[j].phase == DrivePhase::Faulted && k % 10 == 0;
        }
        match k {
            300 => rig.with_sim(0, |d| d.set_load_nm(2.0)),
            500 => rig.with_sim(0, |d| d.set_load_nm(0.0)),
            700 => rig.with_sim(4, |d| d.set_frozen(true)),
            740 => rig.with_sim(4, |d| d.set_frozen(false)),
            _ => {}
        }
        let before = thread_allocations();
        rig.cycle(&cmds);
        let n = thread_allocations() - before;
        worst = worst.max(n);
        total += n;
    }
    assert_eq!((worst, total), (0, 0), "allocations in cycles");
    let faults: u32 = rig.status.iter().map(|s| s.counters.faults).sum();
    assert!(
        faults >= 2,
        "the faults happened: {:?}",
        rig.status.iter().map(|s| s.fault).collect::<Vec<_>>()
    );
    assert!(
        rig.status.iter().all(|s| s.phase == DrivePhase::Enabled),
        "{:?}",
        rig.status.iter().map(|s| s.phase).collect::<Vec<_>>()
    );
}
