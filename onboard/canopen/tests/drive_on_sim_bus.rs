//! The CiA 402 drive driver against simulated drives on the simulated bus: bring-up to
//! operation enabled, CSV and CSP, quick stop, and faults (over-current EMCY, heartbeat loss,
//! bus-off, a drive that reboots) detected and recovered by a fault reset.

mod common;

use canopen::cia402::State;
use canopen::drive::{CyclicMode, DriveCommand, DriveFault, DrivePhase};
use canopen::emcy;
use common::{Rig, enable};

const MS: u64 = 1_000_000;

fn bring_up(rig: &mut Rig, cmds: &[DriveCommand]) -> usize {
    let n = rig.drives.len();
    rig.run_until(cmds, 3_000, |r| {
        r.status.iter().all(|s| s.phase == DrivePhase::Enabled)
    })
    .unwrap_or_else(|| {
        panic!(
            "not enabled: {:?}",
            (0..n).map(|k| rig.status[k].phase).collect::<Vec<_>>()
        )
    })
}

#[test]
fn brought_up_and_driven_in_csv_and_csp() {
    let mut rig = Rig::new(&[CyclicMode::Velocity, CyclicMode::Position], MS, 1);
    let hold = [enable(0.0), enable(0.0)];
    let cycles = bring_up(&mut rig, &hold);
    // Boot (50 ms) + 26 SDO round trips + NMT start + heartbeat + the enable sequence.
    assert!(cycles < 200, "{cycles} cycles");
    assert_eq!(rig.with_sim(0, |d| d.state()), State::OperationEnabled);
    assert_eq!(rig.status[0].counters.bring_ups, 1);

    // CSV: 2 rad/s at the output for 1 s.
    let start = rig.status[1].position_rad;
    let cmds = [enable(2.0), enable(start + 0.5)];
    for _ in 0..1000 {
        rig.cycle(&cmds);
    }
    let s = rig.status[0];
    assert!((s.velocity_radps - 2.0).abs() < 0.01, "{s:?}");
    assert!(s.fresh && s.fault.is_none());
    // CSP: a step of 0.5 rad is reached (the position loop settles within a second).
    let p = rig.status[1];
    assert!((p.position_rad - (start + 0.5)).abs() < 1e-3, "{p:?}");
    let truth = rig.with_sim(1, |d| d.output_rad());
    assert!((truth - p.position_rad).abs() < 1e-3);

    // A CSP ramp is followed with a small lag.
    for k in 0..500 {
        let target = start + 0.5 + 0.001 * k as f64;
        rig.cycle(&[enable(2.0), enable(target)]);
    }
    let err = (start + 0.5 + 0.499) - rig.status[1].position_rad;
    assert!(err.abs() < 0.01, "lag {err}");

    // Quick stop: the drive ramps down and ends switch on disabled; then it is enabled again.
    let qs = DriveCommand {
        quick_stop: true,
        ..enable(2.0)
    };
    rig.run_until(&[qs, enable(start)], 500, |r| {
        r.status[0].state == Some(State::SwitchOnDisabled)
    })
    .expect("quick stop ends");
    assert_eq!(rig.status[0].phase, DrivePhase::QuickStop);
    assert!(rig.status[0].velocity_radps.abs() < 1e-3);
    bring_up(&mut rig, &hold);
}

#[test]
fn over_current_emcy_is_detected_and_reset() {
    let mut rig = Rig::new(&[CyclicMode::Velocity], MS, 2);
    bring_up(&mut rig, &[enable(0.0)]);
    // A blocked track: the load exceeds the torque limit; after 300 ms at the limit the drive
    // trips with EMCY 0x2310.
    rig.with_sim(0, |d| d.set_load_nm(2.0));
    let cycles = rig
        .run_until(&[enable(1.0)], 1_000, |r| {
            r.status[0].phase == DrivePhase::Faulted
        })
        .expect("trips");
    assert!((290..400).contains(&cycles), "{cycles}");
    let s = rig.status[0];
    assert_eq!(s.fault, Some(DriveFault::Emcy(emcy::code::OVER_CURRENT)));
    assert_eq!(s.last_emcy.map(|e| e.code), Some(0x2310));
    rig.run_until(&[enable(1.0)], 50, |r| {
        r.status[0].state == Some(State::Fault)
    })
    .expect("drive faulted");

    // No reset without the rising edge; the load removed, a fault reset recovers.
    rig.with_sim(0, |d| d.set_load_nm(0.0));
    for _ in 0..20 {
        rig.cycle(&[enable(1.0)]);
    }
    assert_eq!(rig.status[0].phase, DrivePhase::Faulted);
    let reset = DriveCommand {
        fault_reset: true,
        ..enable(1.0)
    };
    bring_up(&mut rig, &[reset]);
    assert!(rig.status[0].fault.is_none());
    assert_eq!(
        rig.status[0].counters.bring_ups, 1,
        "a drive fault is reset, not brought up again"
    );
    for _ in 0..200 {
        rig.cycle(&[enable(1.0)]);
    }
    assert!((rig.status[0].velocity_radps - 1.0).abs() < 0.01);
}

#[test]
fn heartbeat_loss_and_reboot_are_detected_and_recovered() {
    let mut rig = Rig::new(&[CyclicMode::Velocity, CyclicMode::Velocity], MS, 3);
    bring_up(&mut rig, &[enable(0.0), enable(0.0)]);
    rig.with_sim(1, |d| d.set_frozen(true));
    let cmds = [enable(1.0), enable(1.0)];
    let cycles = rig
        .run_until(&cmds, 500, |r| r.status[1].phase == DrivePhase::Faulted)
        .expect("detected");
    let fault = rig.status[1].fault;
    // Missing TPDOs are seen first (50 ms), the heartbeat after its 100 ms.
    assert!(
        matches!(
            fault,
            Some(DriveFault::PdoTimeout | DriveFault::HeartbeatLost)
        ),
        "{fault:?}"
    );
    assert!(cycles <= 101, "{cycles}");
    assert_eq!(
        rig.status[0].phase,
        DrivePhase::Enabled,
        "the other drive goes on"
    );
    rig.with_sim(1, |d| d.set_frozen(false));
    let reset = [
        enable(1.0),
        DriveCommand {
            fault_reset: true,
            ..enable(1.0)
        },
    ];
    bring_up(&mut rig, &reset);
    assert_eq!(rig.status[1].counters.bring_ups, 2);

    // A drive that reboots on its own (power glitch) is a node reset.
    let now = rig.now;
    rig.with_sim(1, |d| d.power_cycle(now));
    rig.run_until(&cmds, 200, |r| r.status[1].phase == DrivePhase::Faulted)
        .expect("detected");
    assert_eq!(rig.status[1].fault, Some(DriveFault::NodeReset));
    let reset = [
        enable(1.0),
        DriveCommand {
            fault_reset: true,
            ..enable(1.0)
        },
    ];
    rig.cycle(&cmds);
    bring_up(&mut rig, &reset);
}

#[test]
fn bus_off_is_detected_and_recovered_after_a_restart() {
    let mut rig = Rig::new(&[CyclicMode::Velocity], MS, 4);
    bring_up(&mut rig, &[enable(0.0)]);
    let port = rig.port.node();
    rig.net.with((), |n| n.bus.force_bus_off(port));
    rig.cycle(&[enable(1.0)]);
    assert_eq!(rig.status[0].fault, Some(DriveFault::BusOff));
    // The drive loses its master's SYNC and RPDOs; the bus owner restarts the controller and
    // the safety task asks for a fault reset: a new bring-up.
    rig.restart_port();
    for _ in 0..5 {
        rig.cycle(&[enable(1.0)]);
    }
    let reset = DriveCommand {
        fault_reset: true,
        ..enable(1.0)
    };
    bring_up(&mut rig, &[reset]);
    assert_eq!(rig.status[0].counters.bring_ups, 2);
}

#[test]
fn corrupted_frames_are_counted_and_survived() {
    let mut rig = Rig::new(&[CyclicMode::Velocity], MS, 5);
    rig.net
        .with((), |n| n.bus.faults.corrupt_probability = 0.01);
    bring_up(&mut rig, &[enable(0.0)]);
    for _ in 0..1_000 {
        rig.cycle(&[enable(1.0)]);
    }
    let s = rig.status[0];
    assert_eq!(s.phase, DrivePhase::Enabled, "{s:?}");
    assert!(s.counters.bus_errors > 0);
    let c = rig.net.with(Default::default(), |n| n.bus.stats().counters);
    assert!(c.corrupted > 0 && c.error_frames >= c.corrupted);
}
