//! The MAVLink 2 driver against the simulated autopilot over real UDP on loopback: the
//! handshake with a lost ACK, the setpoint stream's rate, reaching a setpoint, the heartbeat
//! failsafe (hold, then land), leaving offboard, garbage on the socket, and signing.
//!
//! Real time (the autopilot is its own thread), so the tests take one lock and run one at a time
//! on a shared machine; each flies for a few seconds.

use std::alloc::System;
use std::net::UdpSocket;
use std::sync::Mutex;
use std::time::Duration;

use drivers::clock::monotonic_now;
use drivers::mav::{MavEvent, MavLink, MavLinkConfig};
use hal::mav::{Mav, MavMode, MavSetpoint, MavState};
use hal::{Device, ErrorKind, Nanos, Reading, Status};
use mavlink::MavHeader;
use mavlink::dialects::common::{HEARTBEAT_DATA, MavMessage};
use runtime::alloc_count::{CountingAllocator, thread_allocations};
use settings::mavlink::MavlinkSettings;
use sim_hal::mav::{SimAutopilot, SimAutopilotConfig};

#[global_allocator]
static GLOBAL: CountingAllocator<System> = CountingAllocator(System);

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

const PERIOD: Nanos = 20_000_000; // the loop at 50 Hz

struct Rig {
    sim: SimAutopilot,
    mav: MavLink,
    next: Nanos,
    /// Allocations inside the driver's per-cycle calls (the autopilot's thread is not counted).
    allocs: u64,
}

fn rig(sim: SimAutopilotConfig, tweak: impl FnOnce(&mut MavlinkSettings)) -> Rig {
    let sim = SimAutopilot::spawn(sim).expect("sim autopilot");
    let mut s = MavlinkSettings::with_connection(&format!("udpout:{}", sim.addr()));
    tweak(&mut s);
    let mut mav = MavLink::open(MavLinkConfig::from_settings(&s).expect("config")).expect("open");
    let now = monotonic_now();
    mav.activate(now).expect("activate");
    Rig {
        sim,
        mav,
        next: now,
        allocs: 0,
    }
}

impl Rig {
    /// One 50 Hz cycle: read, then the setpoint (when given), then sleep to the next deadline.
    fn cycle(&mut self, sp: Option<&MavSetpoint>) -> (Nanos, Reading<MavState>) {
        let now = monotonic_now();
        let before = thread_allocations();
        let r = self.mav.read_state(now);
        if let Some(sp) = sp {
            let _ = self.mav.send_setpoint(sp, now);
        }
        self.allocs += thread_allocations() - before;
        self.next += PERIOD;
        let after = monotonic_now();
        if self.next > after {
            std::thread::sleep(Duration::from_nanos(self.next - after));
        } else {
            self.next = after;
        }
        (now, r)
    }

    /// Cycles until `done` or `secs` pass; the cycles' results.
    fn run_until(
        &mut self,
        secs: f64,
        sp: Option<&MavSetpoint>,
        mut done: impl FnMut(&MavLink, &Reading<MavState>) -> bool,
    ) -> bool {
        let cycles = (secs * 50.0) as usize;
        for _ in 0..cycles {
            let (_, r) = self.cycle(sp);
            if done(&self.mav, &r) {
                return true;
            }
        }
        false
    }

    fn wait_for_autopilot(&mut self) {
        let ok = self.run_until(3.0, None, |m, _| m.autopilot_alive(monotonic_now()));
        assert!(
            ok,
            "no heartbeat from the simulated autopilot: {:?}",
            self.mav.stats()
        );
    }

    fn engage_and_climb(&mut self, sp: &MavSetpoint) {
        self.wait_for_autopilot();
        self.mav.engage(monotonic_now()).expect("engage");
        let ok = self.run_until(5.0, Some(sp), |m, _| m.event() == MavEvent::Engaged);
        assert!(
            ok,
            "not engaged: {:?} {:?}",
            self.mav.event(),
            self.sim.report().commands
        );
        let ok = self.run_until(15.0, Some(sp), |_, r| {
            dist(r.value.position_m, sp.position_m) < 0.1
        });
        assert!(
            ok,
            "setpoint not reached: at {:?}",
            self.sim.report().position_m
        );
    }
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

fn hover(p: [f64; 3], yaw: f64) -> MavSetpoint {
    MavSetpoint {
        position_m: p,
        velocity_mps: [0.0; 3],
        yaw_rad: yaw,
    }
}

#[test]
fn handshake_survives_a_lost_ack_streams_above_20_hz_and_reaches_the_setpoint() {
    let _one = ONE_AT_A_TIME.lock();
    let mut rig = rig(SimAutopilotConfig::default(), |_| {});
    // The first ACK (offboard's) is lost on its way: the command must be sent again.
    rig.sim.control(|c| c.drop_acks = 1);
    // 1 m east, 2 m north, 2 m up, facing north-west.
    let sp = hover([1.0, 2.0, 2.0], 2.0);
    let t_engage = rig.sim.report().t_s;
    rig.engage_and_climb(&sp);

    let report = rig.sim.report();
    let modes: Vec<_> = report
        .commands
        .iter()
        .map(|c| (c.command, c.confirmation, c.ack_dropped))
        .collect();
    use mavlink::dialects::common::MavCmd::*;
    assert_eq!(
        &modes[..3],
        &[
            (MAV_CMD_DO_SET_MODE, 0, true),
            (MAV_CMD_DO_SET_MODE, 1, false),
            (MAV_CMD_COMPONENT_ARM_DISARM, 0, false),
        ],
        "{modes:?}"
    );
    let stats = rig.mav.stats();
    assert_eq!(stats.command_retries, 1, "{stats:?}");
    assert!(report.armed && report.mode == MavMode::Offboard);

    // Hold there for two seconds and measure the stream where the autopilot receives it.
    let t0 = rig.sim.report().t_s;
    rig.run_until(2.0, Some(&sp), |_, _| false);
    let report = rig.sim.report();
    let rate = report.setpoint_rate_hz(t0);
    println!(
        "setpoint rate {rate:.1} Hz; engaged and at the setpoint {:.2} s after engage",
        t0 - t_engage
    );
    assert!(rate >= 20.0, "setpoint stream {rate} Hz");
    // The driver's ENU state is the truth's (NED on the wire both ways).
    let (_, r) = rig.cycle(Some(&sp));
    assert_eq!(r.status, Status::Fresh);
    let truth = rig.sim.report();
    assert!(
        dist(r.value.position_m, truth.position_m) < 0.05,
        "{r:?} vs {truth:?}"
    );
    assert!(dist(truth.position_m, sp.position_m) < 0.1);
    let yaw = drivers::mav::ned::quat_to_euler(r.value.attitude)[2];
    assert!((yaw - 2.0).abs() < 0.05, "yaw {yaw}");
    assert!(r.value.armed && r.value.mode == MavMode::Offboard);
    println!("{:?}", rig.mav.stats());
    assert_eq!(rig.allocs, 0, "the driver allocated in its cycle");
}

#[test]
fn heartbeat_loss_holds_after_one_second_then_lands() {
    let _one = ONE_AT_A_TIME.lock();
    let mut rig = rig(SimAutopilotConfig::default(), |s| s.land_after_s = 2.5);
    let sp = hover([0.0, 0.0, 1.5], 0.0);
    rig.engage_and_climb(&sp);
    // The link from the autopilot goes down; ours to it still works.
    rig.sim.control(|c| c.silent = true);
    let t0 = rig.sim.report().t_s;
    let mut saw_timeout = false;
    for _ in 0..500 {
        let (_, r) = rig.cycle(Some(&sp));
        saw_timeout |= r.status == Status::Failed(ErrorKind::Timeout);
        let rep = rig.sim.report();
        if !rep.armed && rep.position_m[2] < 0.05 {
            break;
        }
    }
    let report = rig.sim.report();
    let hold = report.mode_at(MavMode::Hold, t0).expect("hold commanded");
    let land = report.mode_at(MavMode::Land, t0).expect("land commanded");
    println!(
        "heartbeat lost at {t0:.2} s: hold after {:.2} s, land after {:.2} s; on the ground {:.2} m, armed {}",
        hold - t0,
        land - t0,
        report.position_m[2],
        report.armed
    );
    assert!(
        (1.0..1.4).contains(&(hold - t0)),
        "hold {:.2} s after",
        hold - t0
    );
    assert!(
        (2.5..2.9).contains(&(land - t0)),
        "land {:.2} s after",
        land - t0
    );
    assert!(saw_timeout, "the reading never said timeout");
    assert_eq!(rig.mav.event(), MavEvent::HeartbeatLostLand);
    // The stream stopped with the hold (the last setpoint within one period of it).
    let last_sp = report.setpoint_times_s.last().copied().unwrap_or(0.0);
    assert!(
        last_sp < hold + 0.05,
        "setpoints until {last_sp:.2}, hold at {hold:.2}"
    );
    assert!(report.position_m[2] < 0.05 && !report.armed, "{report:?}");
    assert_eq!(rig.mav.stats().heartbeat_losses, 1);
    assert_eq!(rig.allocs, 0, "the driver allocated in its cycle");
}

#[test]
fn leaving_offboard_is_reported_and_stops_the_stream() {
    let _one = ONE_AT_A_TIME.lock();
    let mut rig = rig(SimAutopilotConfig::default(), |_| {});
    let sp = hover([0.5, 0.0, 1.0], 0.0);
    rig.engage_and_climb(&sp);
    rig.sim.control(|c| c.pilot_mode = Some(MavMode::Manual));
    let t0 = rig.sim.report().t_s;
    let ok = rig.run_until(3.0, Some(&sp), |m, _| {
        matches!(m.event(), MavEvent::LeftOffboard(_))
    });
    assert!(ok, "not reported: {:?}", rig.mav.event());
    let t_report = rig.sim.report().t_s;
    assert_eq!(rig.mav.event(), MavEvent::LeftOffboard(MavMode::Manual));
    assert_eq!(
        rig.mav.send_setpoint(&sp, monotonic_now()),
        Err(ErrorKind::NotSupported)
    );
    rig.run_until(1.0, Some(&sp), |_, _| false);
    let report = rig.sim.report();
    let last_sp = report.setpoint_times_s.last().copied().unwrap_or(0.0);
    println!(
        "left offboard at {t0:.2} s, reported {:.2} s later; last setpoint {:.2} s after",
        t_report - t0,
        last_sp - t0
    );
    assert!(last_sp <= t_report + 0.05, "the stream went on");
    assert_eq!(rig.mav.stats().left_offboard, 1);
    assert_eq!(rig.allocs, 0, "the driver allocated in its cycle");
}

#[test]
fn garbage_on_the_socket_is_counted_and_not_fatal() {
    let _one = ONE_AT_A_TIME.lock();
    let mut rig = rig(SimAutopilotConfig::default(), |_| {});
    let sp = hover([0.0, 0.0, 1.0], 0.0);
    rig.engage_and_climb(&sp);
    let before = rig.mav.stats();
    let port = rig.mav.local_addr().expect("udp").port();
    let noise = UdpSocket::bind("127.0.0.1:0").expect("bind");
    let to = ("127.0.0.1", port);
    let frame = |msg: &MavMessage| {
        let mut raw = mavlink::MAVLinkV2MessageRaw::new();
        raw.serialize_message(
            MavHeader {
                system_id: 1,
                component_id: 1,
                sequence: 0,
            },
            msg,
        );
        raw.raw_bytes().to_vec()
    };
    let hb = frame(&MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()));
    let mut bad_crc = hb.clone();
    *bad_crc.last_mut().expect("crc") ^= 0x5A;
    let mut unknown = hb.clone();
    unknown[7] = 0x34;
    unknown[8] = 0x12; // message id 0x001234: not in common
    let truncated = hb[..hb.len() - 3].to_vec();
    // Seeded noise (xorshift), 100 datagrams of 1 to 300 bytes, none starting a frame.
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut noise_bytes = 0usize;
    for _ in 0..100 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        let len = 1 + (x % 300) as usize;
        let d: Vec<u8> = (0..len)
            .map(|i| {
                ((x >> (i % 56)) as u8)
                    .wrapping_mul(31)
                    .wrapping_add(i as u8)
                    & 0x7F
            })
            .collect();
        noise_bytes += d.len();
        noise.send_to(&d, to).expect("send");
        rig.cycle(Some(&sp));
    }
    for d in [&bad_crc, &unknown, &truncated] {
        noise.send_to(d, to).expect("send");
    }
    let ok = rig.run_until(1.0, Some(&sp), |_, r| r.is_fresh());
    let after = rig.mav.stats();
    let d_garbage = after.rx.garbage_bytes - before.rx.garbage_bytes;
    println!(
        "garbage: {d_garbage} bytes counted (sent {} outside frames), bad CRC {}, unknown {}",
        noise_bytes + truncated.len(),
        after.rx.bad_crc - before.rx.bad_crc,
        after.rx.unknown - before.rx.unknown
    );
    assert!(ok && rig.mav.is_engaged(), "{:?}", rig.mav.event());
    assert_eq!(after.rx.bad_crc - before.rx.bad_crc, 1);
    assert_eq!(after.rx.unknown - before.rx.unknown, 1);
    assert_eq!(d_garbage as usize, noise_bytes + truncated.len());
    // Still flying where it was told.
    rig.run_until(1.0, Some(&sp), |_, _| false);
    assert!(dist(rig.sim.report().position_m, sp.position_m) < 0.1);
    assert_eq!(rig.allocs, 0, "the driver allocated in its cycle");
}

#[test]
fn signed_links_work_and_a_wrong_key_is_refused() {
    let _one = ONE_AT_A_TIME.lock();
    let key = [0x5Cu8; 32];
    let hex: String = key.iter().map(|b| format!("{b:02x}")).collect();
    let signed = SimAutopilotConfig {
        signing_key: Some(key),
        ..SimAutopilotConfig::default()
    };
    let mut good = rig(signed.clone(), |s| s.signing_key = Some(hex.clone()));
    good.wait_for_autopilot();
    good.mav.engage(monotonic_now()).expect("engage");
    let sp = hover([0.0, 0.0, 0.5], 0.0);
    assert!(
        good.run_until(3.0, Some(&sp), |m, _| m.is_engaged()),
        "{:?}",
        good.mav.event()
    );
    assert_eq!(good.mav.stats().rx.bad_signature, 0);
    drop(good);

    let mut wrong = rig(signed, |s| s.signing_key = Some("ab".repeat(32)));
    wrong.run_until(1.5, None, |_, _| false);
    let s = wrong.mav.stats();
    assert!(!wrong.mav.autopilot_alive(monotonic_now()));
    assert!(s.rx.bad_signature > 0 && s.rx.frames == 0, "{s:?}");
    assert!(
        wrong.sim.report().bad_datagrams > 0,
        "the autopilot took our frames"
    );
}

#[test]
fn without_retries_a_lost_ack_fails_the_engage() {
    let _one = ONE_AT_A_TIME.lock();
    let mut rig = rig(SimAutopilotConfig::default(), |s| s.retries = 0);
    rig.sim.control(|c| c.drop_acks = 1);
    rig.wait_for_autopilot();
    rig.mav.engage(monotonic_now()).expect("engage");
    let sp = hover([0.0, 0.0, 1.0], 0.0);
    let failed = rig.run_until(2.0, Some(&sp), |m, _| {
        matches!(m.event(), MavEvent::EngageFailed(_))
    });
    assert!(failed, "{:?}", rig.mav.event());
    assert!(!rig.mav.is_engaged());
    assert_eq!(rig.mav.stats().commands_failed, 1);
    // The stream stopped with the failure.
    assert_eq!(
        rig.mav.send_setpoint(&sp, monotonic_now()),
        Err(ErrorKind::NotSupported)
    );
}

#[test]
fn the_wind_force_estimate_arrives_in_enu() {
    let _one = ONE_AT_A_TIME.lock();
    let windy = SimAutopilotConfig {
        wind: sim_hal::mav::WindParams {
            // 6 m/s from the west, blowing east.
            mean_mps: [6.0, 0.0, 0.0],
            ..sim_hal::mav::WindParams::default()
        },
        ..SimAutopilotConfig::default()
    };
    let mut rig = rig(windy, |_| {});
    let sp = hover([0.0, 0.0, 1.5], 0.0);
    rig.engage_and_climb(&sp);
    rig.run_until(3.0, Some(&sp), |_, _| false);
    let (_, r) = rig.cycle(Some(&sp));
    let truth = rig.sim.report();
    let f = r.value.external_force_n;
    // Drag ½ ρ CdA v² = 0.5 · 1.225 · 0.05 · 36 = 1.10 N, eastward (ENU +x).
    println!(
        "external force: driver {f:?} N, truth {:?} N",
        truth.external_force_n
    );
    assert!(
        (f[0] - 1.10).abs() < 0.15 && f[1].abs() < 0.1 && f[2].abs() < 0.15,
        "{f:?}"
    );
    assert!((f[0] - truth.external_force_n[0]).abs() < 0.15);
    assert!(
        dist(truth.position_m, sp.position_m) < 0.1,
        "{:?}",
        truth.position_m
    );

    // A gripped object (table III's bent plate, 520 g) pulls down by its weight: eq. 5's F_z.
    use sim_hal::mav::gripper::BENT_PLATE;
    rig.sim.control(|c| c.grip = Some((BENT_PLATE, 0.02)));
    // The weight makes it sag until the vertical integral has caught up.
    rig.run_until(1.0, Some(&sp), |_, _| false);
    let back = rig.run_until(10.0, Some(&sp), |_, r| {
        dist(r.value.position_m, sp.position_m) < 0.1
    });
    assert!(back, "not back at the setpoint with the load");
    let (_, r) = rig.cycle(Some(&sp));
    let truth = rig.sim.report();
    let fz = r.value.external_force_n[2];
    println!(
        "holding the bent plate: F_z {fz:.2} N (weight {:.2} N)",
        -BENT_PLATE.mass_kg * 9.81
    );
    assert!(truth.holding && truth.losses.is_empty());
    assert!((fz + BENT_PLATE.mass_kg * 9.81).abs() < 0.3, "F_z {fz}");
    assert!(
        dist(truth.position_m, sp.position_m) < 0.15,
        "{:?}",
        truth.position_m
    );
    rig.sim.control(|c| c.release = true);
    rig.run_until(2.0, Some(&sp), |_, _| false);
    let (_, r) = rig.cycle(Some(&sp));
    assert!(
        r.value.external_force_n[2].abs() < 0.3,
        "{:?}",
        r.value.external_force_n
    );
}
