//! One touch at a planner's target: the arm graph of the robot file (guard, touch) in the one
//! control loop, in lock-step against the simulated arm on its CAN bus, with the real drivers.
//! The free motion to the standoff, the approach, and either a contact held at the set force
//! for `hold_s` or, with no contact within the overtravel, the controller's hold (a hole).
//!
//! What comes back is what the robot itself measured, never the simulator's truth: every
//! cycle's tool tip from the measured joints through the controller's own chain, and the
//! tared force of the sensor turned into the base frame. The planners turn these into tactile
//! training points.

use arm::hybrid::{HybridConfig, HybridController};
use arm::ik::{JointLimits, solve};
use arm::{Chain, Dh, JOINTS};
use hal::arm::JointState;
use hal::force::Wrench;
use hal::{Reading, Status};
use ipc::{TouchReportMsg, TouchSampleMsg};
use nalgebra::Vector3;
use runtime::SlotRef;
use runtime::stats::StatsSummary;
use settings::arm_touch::{ArmTouchMission, TouchEvaluation, TouchFaults, TouchSim, TouchTargets};
use settings::robot::arm::ArmSettings;
use settings::robot::force_sensor::ForceSensorSettings;
use settings::tactile::Probe;
use sim_hal::arm::{ArmClock, ArmLockstep, ArmWorld, ContactModel, Surface};
use sim_hal::tabletop::SceneContact;
use std::rc::Rc;
use tasks::arm::{TouchPhase, TouchStatus};

use crate::driver::{Flow, Hooks, Loop, Waiter};
use crate::error::MissionError;
use crate::kinds::arm_touch::setup::{ArmDevices, arm_config, arm_spec, sensor_config};
use crate::kinds::ugv::{MissionFiles, need_slot};
use crate::lockstep_run;
use crate::recording::Recording;

/// A target of a planner: the point to touch and the approach into the surface (unit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TouchTarget {
    /// Base frame, m.
    pub point: [f64; 3],
    /// Unit, base frame, into the surface.
    pub approach: [f64; 3],
}

/// One cycle's measurement: the tip and the force on it, base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TouchSample {
    /// Controller time, ns.
    pub t_ns: u64,
    /// Tool tip from the measured joints, m.
    pub tip: [f64; 3],
    /// Force of the surface on the tool, tared, N.
    pub force_n: [f64; 3],
    /// The controller's phase.
    pub phase: TouchPhase,
}

/// How a touch ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TouchEnd {
    /// Contact, held at the set force for `hold_s`.
    Held,
    /// No contact within the overtravel: the controller holds.
    NoContact,
    /// Still going at `max_touch_s` (unreachable, or a fault that did not clear).
    TimedOut,
    /// Stopped by a signal.
    Interrupted,
    /// The standoff pose above the target is out of the arm's reach: no touch.
    Unreachable,
}

/// One touch's result.
pub struct Touch {
    /// How it ended.
    pub end: TouchEnd,
    /// The samples from the start of the approach on.
    pub samples: Vec<TouchSample>,
    /// Loop statistics (none when the arm never moved).
    pub stats: Option<StatsSummary>,
    /// Mission time of the touch, s.
    pub duration_s: f64,
}

/// The `[arm_touch]` section the touch task is built from for `target`: the probe's settings.
/// The plane of `sim` and the evaluation are unused (the world is the caller's scene).
pub fn touch_mission(p: &Probe, target: &TouchTarget) -> ArmTouchMission {
    ArmTouchMission {
        target: target.point,
        approach: target.approach,
        force_n: p.force_n,
        contact_n: p.contact_n,
        standoff_m: p.standoff_m,
        approach_speed_mps: p.approach_speed_mps,
        overtravel_m: Some(p.overtravel_m),
        hold_s: p.hold_s,
        control: p.control,
        sim: TouchSim {
            stiffness_npm: p.control.stiffness_prior_npm,
            tilt_rad: 0.0,
            tilt_azimuth_rad: 0.0,
            offset_m: 0.0,
            sensor_noise_n: p.sensor.noise_n,
            sensor_drift_n: p.sensor.drift_n,
            sensitivity_error: p.sensor.sensitivity_error,
            dh_length_error_m: p.sensor.dh_length_error_m,
            dh_angle_error_rad: p.sensor.dh_angle_error_rad,
        },
        evaluation: None::<TouchEvaluation>,
        faults: TouchFaults::default(),
        targets: TouchTargets {
            force_error_n: f64::INFINITY,
            settle_s: f64::INFINITY,
            position_error_m: f64::INFINITY,
        },
    }
}

/// The robot file's arm and force sensor, which a tactile mission cannot do without.
pub fn arm_parts(
    files: &MissionFiles,
) -> Result<(&ArmSettings, &ForceSensorSettings), MissionError> {
    let bad = |key: &str| {
        MissionError::Usage(format!(
            "{}: key `{key}`: a tactile mission needs it in the robot file",
            files.robot_path.display()
        ))
    };
    let robot = &files.robot;
    let arm = robot.arm.as_ref().ok_or_else(|| bad("arm"))?;
    let fs = robot
        .force_sensor
        .as_ref()
        .ok_or_else(|| bad("force_sensor"))?;
    Ok((arm, fs))
}

/// Whether the arm reaches the standoff pose above `target` from its home pose, as the touch
/// task will check when it is built (the same IK, the robot file's chain and limits).
pub fn reachable(arm: &ArmSettings, probe: &Probe, target: &TouchTarget) -> bool {
    let chain = robot_chain(arm);
    let limits = JointLimits {
        min_rad: core::array::from_fn(|k| arm.joints.get(k).map_or(0.0, |j| j.min_rad)),
        max_rad: core::array::from_fn(|k| arm.joints.get(k).map_or(0.0, |j| j.max_rad)),
        max_velocity_radps: core::array::from_fn(|k| {
            arm.joints.get(k).map_or(0.0, |j| j.max_velocity_radps)
        }),
    };
    let m = touch_mission(probe, target);
    let cfg = HybridConfig {
        approach: m.approach,
        target: m.target,
        force_n: m.force_n,
        contact_n: m.contact_n,
        approach_speed_mps: m.approach_speed_mps,
        time_constant_s: m.control.time_constant_s,
        stiffness_prior_npm: m.control.stiffness_prior_npm,
        stiffness_min_npm: m.control.stiffness_min_npm,
        stiffness_max_npm: m.control.stiffness_max_npm,
        max_force_speed_mps: m.control.max_force_speed_mps,
        retract_m: m.control.retract_m,
        damping: arm.ik_damping,
        overtravel_m: probe.overtravel_m,
    };
    let ctrl = HybridController::new(cfg, chain, limits);
    let hover = ctrl.pose_at(ctrl.target_s() - probe.standoff_m);
    let home: [f64; JOINTS] = core::array::from_fn(|k| arm.home_rad.get(k).copied().unwrap_or(0.0));
    solve(&chain, &home, &hover, &limits, 1e-6, 1e-5).is_some()
}

/// A fresh arm at its home pose, touching `contact` (the scene), with `probe`'s sensor and
/// calibration errors drawn from `seed`.
pub fn scene_world(
    arm: &ArmSettings,
    fs: &ForceSensorSettings,
    probe: &Probe,
    target: &TouchTarget,
    contact: &Rc<SceneContact>,
    seed: u64,
) -> Result<ArmLockstep, MissionError> {
    let tm = touch_mission(probe, target);
    // The spec's plane is never touched: the scene is the contact.
    let unused = Surface {
        point: [0.0, 0.0, -10.0],
        normal: [0.0, 0.0, 1.0],
        stiffness_npm: 1.0,
    };
    let spec = arm_spec(arm, fs, &tm.sim, unused, seed);
    let model: Rc<dyn ContactModel> = contact.clone();
    Ok(ArmLockstep::new(
        ArmWorld::with_contact(spec, model).map_err(MissionError::Runtime)?,
    ))
}

/// The message of touch `index`'s measurements (`end` one of `ipc::touch_end`).
pub fn touch_report(
    seq: u64,
    index: usize,
    end: u32,
    target: &TouchTarget,
    samples: &[TouchSample],
) -> Box<TouchReportMsg> {
    let mut report = Box::<TouchReportMsg>::default();
    report.seq = seq;
    report.target = index as u32;
    report.end = end;
    report.target_point = target.point;
    report.approach = target.approach;
    let samples: Vec<TouchSampleMsg> = samples
        .iter()
        .map(|s| TouchSampleMsg {
            t_ns: s.t_ns,
            tip: s.tip,
            force_n: s.force_n,
        })
        .collect();
    report.fill(&samples);
    report
}

/// `ipc::touch_end` of `end`.
pub fn end_code(end: TouchEnd) -> u32 {
    match end {
        TouchEnd::Held => ipc::touch_end::HELD,
        TouchEnd::NoContact => ipc::touch_end::NO_CONTACT,
        _ => ipc::touch_end::ABORTED,
    }
}

/// The controller's chain, from the robot file.
pub fn robot_chain(arm: &ArmSettings) -> Chain {
    Chain::new(
        core::array::from_fn(|k| {
            arm.joints.get(k).map_or_else(Dh::default, |j| Dh {
                a: j.a_m,
                alpha: j.alpha_rad,
                d: j.d_m,
                theta_offset: j.theta_offset_rad,
            })
        }),
        arm.tool_z_m,
    )
}

struct ProbeHooks {
    world: ArmLockstep,
    chain: Chain,
    joints: SlotRef<Reading<JointState>>,
    wrench: SlotRef<Reading<Wrench>>,
    status: SlotRef<TouchStatus>,
    hold_ns: u64,
    samples: Vec<TouchSample>,
    end: Option<TouchEnd>,
    phase: TouchPhase,
    approached: bool,
}

impl Hooks<ArmClock> for ProbeHooks {
    fn after_cycle(&mut self, lp: &mut Loop<ArmClock>, _: &mut Waiter) -> Flow {
        let Some(status) = lp.read(self.status).map(|s| *s) else {
            return Flow::Continue;
        };
        self.phase = status.phase;
        // The cycle that starts the approach reads the force before the tare it asks for: the
        // samples start with the next one.
        let measuring = self.approached;
        self.approached |= matches!(status.phase, TouchPhase::Approach | TouchPhase::Force);
        let joints = lp.read(self.joints).map(|j| *j);
        let wrench = lp.read(self.wrench).map(|w| *w);
        if let (Some(j), Some(w), true) = (joints, wrench, measuring)
            && j.status == Status::Fresh
            && w.status == Status::Fresh
        {
            let q: [f64; JOINTS] = core::array::from_fn(|k| j.value.position[k]);
            let pose = self.chain.forward(&q);
            let f = pose.rotation * Vector3::from(w.value.force_n);
            let tip = pose.translation.vector;
            self.samples.push(TouchSample {
                t_ns: j.stamp_ns,
                tip: [tip.x, tip.y, tip.z],
                force_n: [f.x, f.y, f.z],
                phase: status.phase,
            });
        }
        let now = self.world.with(0, |w| w.now());
        if status.phase == TouchPhase::Force
            && status.contact_ns > 0
            && now.saturating_sub(status.contact_ns) >= self.hold_ns
        {
            self.end = Some(TouchEnd::Held);
            return Flow::Stop;
        }
        if self.approached && status.phase == TouchPhase::Hold {
            self.end = Some(TouchEnd::NoContact);
            return Flow::Stop;
        }
        Flow::Continue
    }

    fn progress(&self, _: &Loop<ArmClock>) -> Option<String> {
        Some(format!("touch: phase {:?}", self.phase))
    }
}

/// Runs one touch of `target` on `world` (the arm at its home pose); `files.mission` is the
/// tactile mission, whose `[arm_touch]` is replaced by this touch's.
pub fn touch(
    files: &MissionFiles,
    probe: &Probe,
    target: &TouchTarget,
    world: &ArmLockstep,
    record: Option<&mut Recording>,
    run_name: &str,
) -> Result<Touch, MissionError> {
    let robot = &files.robot;
    let (arm, fs) = arm_parts(files)?;
    if !reachable(arm, probe, target) {
        return Ok(Touch {
            end: TouchEnd::Unreachable,
            samples: Vec::new(),
            stats: None,
            duration_s: 0.0,
        });
    }
    let mut touch_files = files.clone();
    touch_files.mission.arm_touch = Some(touch_mission(probe, target));
    let mut devices = ArmDevices {
        world: world.clone(),
        arm: arm_config(arm).map_err(|k| {
            MissionError::Usage(format!(
                "{}: key `{k}`: a tactile mission needs it in the robot file",
                files.robot_path.display()
            ))
        })?,
        sensor: sensor_config(fs),
    };
    let mut record = record;
    let mut lp = lockstep_run::start(
        &touch_files,
        robot,
        &mut devices,
        world.clock(),
        record.as_deref_mut(),
        run_name,
    )?;
    let what = "an arm graph with devices `arm` and `wrist` and a task `touch`";
    let mut hooks = ProbeHooks {
        world: world.clone(),
        chain: robot_chain(arm),
        joints: need_slot(&lp, &touch_files, "arm.joints", what)?,
        wrench: need_slot(&lp, &touch_files, "wrist.wrench", what)?,
        status: need_slot(&lp, &touch_files, "touch.status", what)?,
        hold_ns: hal::clock::secs_to_nanos(probe.hold_s),
        samples: Vec::new(),
        end: None,
        phase: TouchPhase::Waiting,
        approached: false,
    };
    let t0 = world.with(0, |w| w.now());
    // Each touch is its own loop run: the mission's time limit bounds each, as max_touch_s does.
    let limit_s = probe.max_touch_s.min(files.mission.duration_s);
    let outcome = lockstep_run::run(&touch_files, &mut lp, &mut hooks, limit_s)?;
    let stats = lp.summary();
    let sink = lp.shut_down();
    if let Some(r) = record {
        r.detach(sink);
    }
    let end = if outcome.interrupted {
        TouchEnd::Interrupted
    } else {
        hooks.end.unwrap_or(TouchEnd::TimedOut)
    };
    let t1 = world.with(0, |w| w.now());
    Ok(Touch {
        end,
        samples: hooks.samples,
        stats: Some(stats),
        duration_s: hal::clock::nanos_to_secs(t1.saturating_sub(t0)),
    })
}
