//! One DLS IK step, and one arm cycle: the six joints' TPDOs and the sensor's frames decoded,
//! the hybrid controller's step (FK, Jacobian, IK), the six RPDOs and SYNC encoded and sent.
//!
//! `cargo bench -p arm --bench arm_cycle`. The arm cycle runs the real drivers on the
//! simulated bus (`sim_hal::arm`), so it includes the simulated controller ports' queue
//! operations; the world's own stepping between cycles is not timed.

use std::hint::black_box;
use std::time::Instant;

use arm::driver::{CanArm, CanArmConfig};
use arm::hybrid::{HybridConfig, HybridController};
use arm::ik::{JointLimits, dls_step};
use arm::{Chain, JOINTS};
use canopen::NodeId;
use canopen::drive::{CyclicMode, DriveConfig, DriveScaling};
use hal::arm::{Arm, JointCommand, JointCommandMode};
use hal::force::ForceSensor;
use hal::force_frame::FrameLayout;
use optoforce::{Optoforce, OptoforceConfig};
use sim_hal::arm::{ArmLockstep, ArmSpec, ArmWorld, DhRow, SimSensorConfig, Surface};
use sim_hal::can::{BusConfig, SimDriveConfig};

const HOME: [f64; JOINTS] = [
    -1.5512,
    1.6712,
    1.9713,
    core::f64::consts::PI,
    2.8415,
    -0.0196,
];

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn report(name: &str, mut ns: Vec<f64>) {
    ns.sort_by(f64::total_cmp);
    println!(
        "{name}: median {:.2} µs, p99 {:.2} µs ({} samples)",
        percentile(&ns, 0.5) * 1e-3,
        percentile(&ns, 0.99) * 1e-3,
        ns.len()
    );
}

fn limits() -> JointLimits {
    JointLimits {
        min_rad: [-10.0; JOINTS],
        max_rad: [10.0; JOINTS],
        max_velocity_radps: [0.8; JOINTS],
    }
}

fn ik_step() {
    let c = Chain::jaco2_like();
    let mut target = c.forward(&HOME);
    target.translation.vector.z -= 0.01;
    let mut out = Vec::with_capacity(100_000);
    for i in 0..110_000 {
        let t0 = Instant::now();
        let s = dls_step(
            &c,
            black_box(&HOME),
            black_box(&target),
            0.02,
            &limits(),
            0.005,
        );
        black_box(s);
        if i >= 10_000 {
            out.push(t0.elapsed().as_nanos() as f64);
        }
    }
    report("one DLS IK step (FK + Jacobian + 6x6 solve + limits)", out);
}

fn arm_cycle() {
    let c = Chain::jaco2_like();
    let dh: [DhRow; 6] = core::array::from_fn(|k| DhRow {
        a: c.dh[k].a,
        alpha: c.dh[k].alpha,
        d: c.dh[k].d,
        theta_offset: c.dh[k].theta_offset,
    });
    let tip = c.tip(&HOME);
    let world = ArmLockstep::new(
        ArmWorld::new(ArmSpec {
            dh,
            tool_z_m: 0.05,
            drives: core::array::from_fn(|k| {
                let mut d = SimDriveConfig::new(k as u8 + 1, "j");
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
                seed: 1,
            },
            surface: Surface {
                point: [tip.x, tip.y, tip.z - 0.05],
                normal: [0.0, 0.0, 1.0],
                stiffness_npm: 5000.0,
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
                NodeId::new(k as u8 + 1).expect("id"),
                CyclicMode::Position,
                scaling,
            )
        }),
        recover_after_ns: 1_000_000_000,
        bus_error_window_ns: 100_000_000,
    };
    let mut arm = CanArm::new(world.with(None, |w| Some(w.port())).expect("port"), cfg);
    let mut sensor = Optoforce::new(
        world.with(None, |w| Some(w.port())).expect("port"),
        OptoforceConfig {
            layout: FrameLayout::OMD,
            counts_per_n: [100.0; 3],
            fault_mask: 0xFF,
            stale_ns: 5_000_000,
            lost_ns: 10_000_000,
        },
    );
    let mut ctrl = HybridController::new(
        HybridConfig {
            approach: [0.0, 0.0, -1.0],
            target: [tip.x, tip.y, tip.z - 0.05],
            force_n: 5.0,
            contact_n: 0.5,
            approach_speed_mps: 0.02,
            time_constant_s: 0.05,
            stiffness_prior_npm: 3000.0,
            stiffness_min_npm: 100.0,
            stiffness_max_npm: 1e5,
            max_force_speed_mps: 0.05,
            retract_m: 0.005,
            damping: 0.02,
            overtravel_m: 0.03,
        },
        c,
        limits(),
    );
    let period = 5_000_000;
    let mut now = 0;
    let mut cmd = JointCommand {
        mode: JointCommandMode::Position,
        values: [0.0; 7],
    };
    cmd.values[..JOINTS].copy_from_slice(&HOME);
    // Bring-up (not timed).
    for _ in 0..400 {
        let _ = arm.read_joints(now);
        let _ = arm.command(&cmd, now);
        now += period;
        world.with((), |w| w.advance_to(now));
    }
    assert!(arm.health().all_enabled, "the joints did not come up");
    ctrl.start(&HOME);
    let mut out = Vec::new();
    for i in 0..6_000 {
        let t0 = Instant::now();
        let j = arm.read_joints(now);
        let w = sensor.read_wrench(now);
        let mut q = [0.0; JOINTS];
        q.copy_from_slice(&j.value.position[..JOINTS]);
        let o = ctrl.step(&q, Some(&w.value.force_n), 0.005);
        cmd.values[..JOINTS].copy_from_slice(&o.q_cmd);
        let _ = arm.command(&cmd, now);
        let dt = t0.elapsed().as_nanos() as f64;
        if i >= 1_000 {
            out.push(dt);
        }
        now += period;
        world.with((), |w| w.advance_to(now));
    }
    report(
        "one arm cycle (6 joints' TPDOs + sensor frames decoded, controller, 6 RPDOs + SYNC sent)",
        out,
    );
}

fn main() {
    ik_step();
    arm_cycle();
}
