//! The arm driver on the simulated arm: six joints brought up and following CSP targets; a
//! joint that falls silent is found (its TPDOs or heartbeat stop), reset, brought up again and
//! followed again; destroyed frames are counted; and the cycle (driver, sensor, hybrid
//! controller) allocates nothing, faults included. Counted with the runtime's per-thread
//! counting allocator, as the loop counts.

use arm::driver::{CanArm, CanArmConfig};
use arm::hybrid::{HybridConfig, HybridController, Phase};
use arm::ik::JointLimits;
use arm::{Chain, JOINTS};
use canopen::NodeId;
use canopen::drive::{CyclicMode, DriveConfig, DriveScaling};
use hal::arm::{Arm, JointCommand, JointCommandMode};
use hal::force::ForceSensor;
use hal::force_frame::FrameLayout;
use optoforce::{Optoforce, OptoforceConfig};
use runtime::alloc_count::{CountingAllocator, thread_allocations};
use sim_hal::arm::{ArmLockstep, ArmSpec, ArmWorld, DhRow, SimSensorConfig, Surface};
use sim_hal::can::{BusConfig, SimCanPort, SimDriveConfig};

#[global_allocator]
static ALLOCATOR: CountingAllocator<std::alloc::System> = CountingAllocator(std::alloc::System);

const HOME: [f64; JOINTS] = [
    -1.5512,
    1.6712,
    1.9713,
    core::f64::consts::PI,
    2.8415,
    -0.0196,
];
const PERIOD: u64 = 5_000_000;

struct Rig {
    world: ArmLockstep,
    arm: CanArm<SimCanPort>,
    sensor: Optoforce<SimCanPort>,
    now: u64,
}

fn rig(stiffness: f64) -> (Rig, [f64; 3]) {
    let c = Chain::jaco2_like();
    let tip = c.tip(&HOME);
    let dh: [DhRow; 6] = core::array::from_fn(|k| DhRow {
        a: c.dh[k].a,
        alpha: c.dh[k].alpha,
        d: c.dh[k].d,
        theta_offset: c.dh[k].theta_offset,
    });
    let surface_z = tip.z - 0.02;
    let world = ArmLockstep::new(
        ArmWorld::new(ArmSpec {
            dh,
            tool_z_m: 0.05,
            drives: core::array::from_fn(|k| {
                let mut d = SimDriveConfig::new(k as u8 + 11, "j");
                d.start_rad = HOME[k];
                d
            }),
            sensor: SimSensorConfig {
                layout: FrameLayout::OMD,
                counts_per_n: [100.0; 3],
                period_ns: 1_000_000,
                noise_n: 0.02,
                drift_n: 0.0,
                offset_n: [0.0; 3],
                seed: 3,
            },
            surface: Surface {
                point: [tip.x, tip.y, surface_z],
                normal: [0.0, 0.0, 1.0],
                stiffness_npm: stiffness,
            },
            bus: BusConfig::default(),
        })
        .expect("world"),
    );
    let scaling = DriveScaling {
        counts_per_motor_rev: 16_384.0,
        gear_ratio: 50.0,
        rated_torque_nm: 0.32,
    };
    let cfg = CanArmConfig {
        joints: core::array::from_fn(|k| {
            DriveConfig::new(
                NodeId::new(k as u8 + 11).expect("id"),
                CyclicMode::Position,
                scaling,
            )
        }),
        recover_after_ns: 300_000_000,
        bus_error_window_ns: 100_000_000,
    };
    let port = || world.with(None, |w| Some(w.port())).expect("port");
    let arm = CanArm::new(port(), cfg);
    let sensor = Optoforce::new(
        port(),
        OptoforceConfig {
            layout: FrameLayout::OMD,
            counts_per_n: [100.0; 3],
            fault_mask: 0xFF,
            stale_ns: 5_000_000,
            lost_ns: 10_000_000,
        },
    );
    (
        Rig {
            world,
            arm,
            sensor,
            now: 0,
        },
        [tip.x, tip.y, surface_z],
    )
}

fn command(q: &[f64; JOINTS]) -> JointCommand {
    let mut c = JointCommand {
        mode: JointCommandMode::Position,
        values: [0.0; 7],
    };
    c.values[..JOINTS].copy_from_slice(q);
    c
}

impl Rig {
    fn cycle(&mut self, q: &[f64; JOINTS]) -> [f64; JOINTS] {
        let j = self.arm.read_joints(self.now);
        let _ = self.arm.command(&command(q), self.now);
        self.now += PERIOD;
        let now = self.now;
        self.world.with((), |w| w.advance_to(now));
        core::array::from_fn(|k| j.value.position[k])
    }
}

#[test]
fn brings_up_follows_and_recovers_a_silent_joint() {
    let (mut r, _) = rig(3000.0);
    for _ in 0..100 {
        r.cycle(&HOME);
    }
    assert!(r.arm.health().all_enabled, "{:?}", r.arm.health());
    let mut target = HOME;
    target[0] += 0.05;
    for _ in 0..100 {
        r.cycle(&target);
    }
    let q = r.world.with([0.0; 6], |w| w.truth().q);
    assert!((q[0] - target[0]).abs() < 1e-3, "{q:?}");
    r.world.with((), |w| w.set_joint_frozen(2, true));
    let mut found = None;
    for k in 0..40 {
        r.cycle(&target);
        if found.is_none() && r.arm.health().heartbeat_lost & 0b100 != 0 {
            found = Some(k);
        }
    }
    // The 50 ms PDO timeout: 10 cycles, plus the TPDOs already on their way.
    assert!(found.is_some_and(|k| k <= 12), "{found:?}");
    let h = r.arm.health();
    assert_eq!(h.heartbeat_losses, 1);
    assert_eq!(
        h.enabled & 0b111011,
        0b111011,
        "the other joints keep holding: {h:?}"
    );
    r.world.with((), |w| w.set_joint_frozen(2, false));
    for _ in 0..200 {
        r.cycle(&target);
    }
    let h = r.arm.health();
    assert!(
        h.all_enabled && h.recoveries >= 1 && h.bring_ups >= 7,
        "{h:?}"
    );
    let q = r.world.with([0.0; 6], |w| w.truth().q);
    assert!((q[0] - target[0]).abs() < 1e-3);
}

#[test]
fn the_arm_cycle_never_allocates() {
    let (mut r, surface) = rig(8000.0);
    for _ in 0..100 {
        r.cycle(&HOME);
    }
    let c = Chain::jaco2_like();
    let mut ctrl = HybridController::new(
        HybridConfig {
            approach: [0.0, 0.0, -1.0],
            target: surface,
            force_n: 5.0,
            contact_n: 0.5,
            approach_speed_mps: 0.02,
            time_constant_s: 0.04,
            stiffness_prior_npm: 3000.0,
            stiffness_min_npm: 100.0,
            stiffness_max_npm: 1e5,
            max_force_speed_mps: 0.05,
            retract_m: 0.005,
            damping: 0.02,
            overtravel_m: 0.03,
        },
        c,
        JointLimits {
            min_rad: [-7.0; JOINTS],
            max_rad: [7.0; JOINTS],
            max_velocity_radps: [0.6; JOINTS],
        },
    );
    ctrl.start(&HOME);
    let _ = r.sensor.read_wrench(r.now);
    let _ = r.sensor.tare();
    r.world.with((), |w| w.set_corrupt_probability(0.01));
    let mut worst = 0;
    let mut phases = Vec::with_capacity(4000);
    let mut q_cmd = HOME;
    for k in 0..1500 {
        match k {
            600 => r.world.with((), |w| w.set_joint_frozen(4, true)),
            640 => r.world.with((), |w| w.set_joint_frozen(4, false)),
            900 => r.world.with((), |w| w.set_sensor_silent(true)),
            920 => r.world.with((), |w| w.set_sensor_silent(false)),
            _ => {}
        }
        let before = thread_allocations();
        let j = r.arm.read_joints(r.now);
        let w = r.sensor.read_wrench(r.now);
        let q: [f64; JOINTS] = core::array::from_fn(|i| j.value.position[i]);
        let force = w.is_fresh().then_some(w.value.force_n);
        let o = if r.arm.health().faulted == 0 {
            ctrl.step(&q, force.as_ref(), 0.005)
        } else {
            ctrl.hold(&q, 0.005)
        };
        q_cmd = o.q_cmd;
        let _ = r.arm.command(&command(&q_cmd), r.now);
        worst = worst.max(thread_allocations() - before);
        phases.push(o.phase);
        r.now += PERIOD;
        let now = r.now;
        r.world.with((), |w| w.advance_to(now));
    }
    assert_eq!(worst, 0, "a cycle allocated");
    assert!(phases.contains(&Phase::Force), "the arm touched");
    assert!(
        phases.contains(&Phase::Hold),
        "the faults brought the safe state"
    );
    assert!(r.arm.health().bus_errors > 0);
    let _ = q_cmd;
}
