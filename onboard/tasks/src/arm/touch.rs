//! `arm_touch`: the free motion to the standoff, a tare, then the hybrid force/position
//! controller of `arm::hybrid` until the mission ends; the safe state (stop pushing, hold)
//! whenever the guard holds a reason, and a new approach once no reason has held for
//! `resume_after_s`. Outputs the joint command, the sensor's tare and the task's status.

use arm::hybrid::{HybridConfig, HybridController, Phase};
use arm::ik::{JointLimits, solve};
use arm::{Chain, Dh, JOINTS};
use hal::arm::{JointCommand, JointCommandMode, JointState, MAX_JOINTS};
use hal::force::Wrench;
use hal::{Reading, Status};
use ipc::SafeReasons;
use runtime::task::read_section;
use runtime::{
    BuildContext, ConfigIssue, Context, Fault, GraphError, Input, Io, Output, PortBinder, Task,
};
use serde::{Deserialize, Serialize};

use super::motion::{MotionLimits, joint_motion};
use super::{TouchPhase, TouchStatus};

/// The touch task's configuration: its own keys, and what it takes from the robot's `[arm]`
/// and the mission's `[arm_touch]` (resolved, so a record rebuilds the same task).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TouchConfig {
    /// Still at the standoff for this long before the tare, s.
    #[serde(default = "default_settle")]
    pub settle_s: f64,
    /// No guard reason for this long: a new approach, s.
    #[serde(default = "default_resume")]
    pub resume_after_s: f64,
    /// The arm must start within this of its home pose, rad.
    #[serde(default = "default_home_tol")]
    pub home_tolerance_rad: f64,
    /// Resolved: the chain.
    #[serde(default)]
    pub dh: Vec<Dh>,
    /// Resolved: flange to tip, m.
    #[serde(default)]
    pub tool_z_m: f64,
    /// Resolved: joint limits.
    #[serde(default)]
    pub limits: Option<JointLimits>,
    /// Resolved: DLS damping.
    #[serde(default)]
    pub damping: f64,
    /// Resolved: home pose, rad.
    #[serde(default)]
    pub home_rad: Vec<f64>,
    /// Resolved: free-motion limits (velocity, acceleration, jerk).
    #[serde(default)]
    pub motion: [f64; 3],
    /// Resolved: the controller.
    #[serde(default)]
    pub hybrid: Option<HybridConfig>,
    /// Resolved: standoff, m.
    #[serde(default)]
    pub standoff_m: f64,
    /// Resolved: control period, s.
    #[serde(default)]
    pub period_s: f64,
}

fn default_settle() -> f64 {
    // Our choice: a few time constants of the joints' position loops (20 ms).
    0.2
}
fn default_resume() -> f64 {
    // Our choice: half a second of health before the arm pushes again.
    0.5
}
fn default_home_tol() -> f64 {
    0.02
}

/// The task.
pub struct ArmTouch {
    joints: Input<Reading<JointState>>,
    wrench: Input<Reading<Wrench>>,
    guard: Input<SafeReasons>,
    command_out: Output<JointCommand>,
    tare_out: Output<bool>,
    status_out: Output<TouchStatus>,
    ctrl: HybridController,
    home: [f64; JOINTS],
    home_tol: f64,
    samples: Vec<[f64; JOINTS]>,
    index: usize,
    q_cmd: [f64; JOINTS],
    status: TouchStatus,
    since_ns: u64,
    healthy_since_ns: Option<u64>,
    settle_ns: u64,
    resume_ns: u64,
    dt: f64,
    tare: bool,
}

fn arr6(v: &[f64]) -> [f64; JOINTS] {
    core::array::from_fn(|k| v.get(k).copied().unwrap_or(0.0))
}

impl Task for ArmTouch {
    const KIND: &'static str = "arm_touch";
    type Config = TouchConfig;

    fn configure(
        section: &toml::Table,
        ctx: &BuildContext<'_>,
    ) -> Result<TouchConfig, ConfigIssue> {
        let mut c: TouchConfig = read_section(section)?;
        let arm = ctx
            .robot
            .arm
            .as_ref()
            .ok_or_else(|| ConfigIssue::new("", "arm tasks need the robot file's [arm]"))?;
        let m = ctx
            .mission
            .and_then(|m| m.arm_touch.as_ref())
            .ok_or_else(|| ConfigIssue::new("", "arm_touch needs a mission with [arm_touch]"))?;
        c.dh = arm
            .joints
            .iter()
            .map(|j| Dh {
                a: j.a_m,
                alpha: j.alpha_rad,
                d: j.d_m,
                theta_offset: j.theta_offset_rad,
            })
            .collect();
        c.tool_z_m = arm.tool_z_m;
        c.limits = Some(JointLimits {
            min_rad: arr6(&arm.joints.iter().map(|j| j.min_rad).collect::<Vec<_>>()),
            max_rad: arr6(&arm.joints.iter().map(|j| j.max_rad).collect::<Vec<_>>()),
            max_velocity_radps: arr6(
                &arm.joints
                    .iter()
                    .map(|j| j.max_velocity_radps)
                    .collect::<Vec<_>>(),
            ),
        });
        c.damping = arm.ik_damping;
        c.home_rad = arm.home_rad.clone();
        c.motion = [
            arm.motion.max_velocity_radps,
            arm.motion.max_acceleration_radps2,
            arm.motion.max_jerk_radps3,
        ];
        let k = &m.control;
        c.hybrid = Some(HybridConfig {
            approach: m.approach,
            target: m.target,
            force_n: m.force_n,
            contact_n: m.contact_n,
            approach_speed_mps: m.approach_speed_mps,
            time_constant_s: k.time_constant_s,
            stiffness_prior_npm: k.stiffness_prior_npm,
            stiffness_min_npm: k.stiffness_min_npm,
            stiffness_max_npm: k.stiffness_max_npm,
            max_force_speed_mps: k.max_force_speed_mps,
            retract_m: k.retract_m,
            damping: arm.ik_damping,
            // By default (our choice) as far past the target as the standoff before it.
            overtravel_m: m.overtravel_m.unwrap_or(m.standoff_m),
        });
        c.standoff_m = m.standoff_m;
        c.period_s = ctx.period_ns as f64 * 1e-9;
        Ok(c)
    }

    fn new(c: &TouchConfig, p: &mut PortBinder<'_>) -> Result<Self, GraphError> {
        let err = |reason: String| GraphError {
            key: format!("{}.config", p.key()),
            reason,
        };
        let (Some(limits), Some(hybrid)) = (c.limits, c.hybrid) else {
            return Err(err("the arm and the mission were not resolved".into()));
        };
        let chain = Chain::new(
            core::array::from_fn(|k| c.dh.get(k).copied().unwrap_or_default()),
            c.tool_z_m,
        );
        let ctrl = HybridController::new(hybrid, chain, limits);
        let home = arr6(&c.home_rad);
        let hover = ctrl.pose_at(ctrl.target_s() - c.standoff_m);
        let q_hover = solve(&chain, &home, &hover, &limits, 1e-6, 1e-5).ok_or_else(|| {
            err("the standoff pose above the target is out of the arm's reach".into())
        })?;
        let ml = MotionLimits {
            velocity: c.motion[0],
            acceleration: c.motion[1],
            jerk: c.motion[2],
        };
        let samples = joint_motion(&home, &q_hover, &ml, c.period_s).map_err(err)?;
        Ok(Self {
            joints: p.input("joints")?,
            wrench: p.input("wrench")?,
            guard: p.input("guard")?,
            command_out: p.output("command"),
            tare_out: p.output("tare"),
            status_out: p.output("status"),
            ctrl,
            home,
            home_tol: c.home_tolerance_rad,
            samples,
            index: 0,
            q_cmd: home,
            status: TouchStatus::default(),
            since_ns: 0,
            healthy_since_ns: None,
            settle_ns: (c.settle_s * 1e9) as u64,
            resume_ns: (c.resume_after_s * 1e9) as u64,
            dt: c.period_s,
            tare: false,
        })
    }

    fn process(&mut self, cx: &mut Context<'_>, io: &Io<'_>) -> Result<(), Fault> {
        let j = *io.read(self.joints)?;
        let w = *io.read(self.wrench)?;
        let reasons = *io.read(self.guard)?;
        let q = arr6(&j.value.position);
        let force = (w.status == Status::Fresh).then_some(w.value.force_n);
        let now = cx.now_ns;
        self.tare = false;
        if reasons.is_empty() {
            self.healthy_since_ns.get_or_insert(now);
        } else {
            self.healthy_since_ns = None;
        }
        let healthy_for = self.healthy_since_ns.map_or(0, |t| now.saturating_sub(t));
        let s = &mut self.status;
        match s.phase {
            TouchPhase::Waiting => {
                self.q_cmd = q;
                if j.status == Status::Fresh && force.is_some() && reasons.is_empty() {
                    if q.iter()
                        .zip(&self.home)
                        .any(|(a, b)| (a - b).abs() > self.home_tol)
                    {
                        return Err(Fault::Task("the arm is not at its home pose"));
                    }
                    s.phase = TouchPhase::Moving;
                    self.index = 0;
                }
            }
            TouchPhase::Moving => {
                if reasons.is_empty() {
                    self.index = (self.index + 1).min(self.samples.len().saturating_sub(1));
                }
                if let Some(sample) = self.samples.get(self.index) {
                    self.q_cmd = *sample;
                }
                if self.index + 1 >= self.samples.len() {
                    s.phase = TouchPhase::Settling;
                    self.since_ns = now;
                }
            }
            TouchPhase::Settling => {
                if reasons.is_empty() && now.saturating_sub(self.since_ns) >= self.settle_ns {
                    self.tare = true;
                    s.phase = TouchPhase::Approach;
                    s.approaches += 1;
                    s.contact_ns = 0;
                    self.ctrl.start(&self.q_cmd);
                }
            }
            TouchPhase::Approach | TouchPhase::Force => {
                let out = if reasons.is_empty() {
                    self.ctrl.step(&q, force.as_ref(), self.dt)
                } else {
                    self.ctrl.hold(&q, self.dt)
                };
                self.apply(&out, now);
            }
            TouchPhase::Hold => {
                let out = self.ctrl.step(&q, force.as_ref(), self.dt);
                self.apply(&out, now);
                if healthy_for >= self.resume_ns && force.is_some() && j.status == Status::Fresh {
                    self.ctrl.resume();
                    let s = &mut self.status;
                    s.phase = TouchPhase::Approach;
                    s.approaches += 1;
                    s.contact_ns = 0;
                }
            }
        }
        if matches!(
            self.status.phase,
            TouchPhase::Waiting | TouchPhase::Moving | TouchPhase::Settling
        ) && let Some(f) = force
        {
            self.status.normal_force_n = self.ctrl.normal_force(&q, &f);
        }
        self.write(io)
    }

    fn safe_output(&mut self, _: &mut Context<'_>, io: &Io<'_>) {
        // Hold where the arm was last commanded.
        self.tare = false;
        let _ = self.write(io);
    }
}

impl ArmTouch {
    fn apply(&mut self, out: &arm::hybrid::HybridOutput, now: u64) {
        self.q_cmd = out.q_cmd;
        let s = &mut self.status;
        s.phase = match out.phase {
            Phase::Idle | Phase::Approach => TouchPhase::Approach,
            Phase::Force => TouchPhase::Force,
            Phase::Hold => TouchPhase::Hold,
        };
        if s.phase == TouchPhase::Force && s.contact_ns == 0 {
            s.contact_ns = now.max(1);
        }
        s.normal_force_n = out.normal_force_n;
        s.s_m = out.s_m;
        s.s_cmd_m = out.s_cmd_m;
        s.orthogonal_error_m = out.orthogonal_error_m;
        s.stiffness_npm = out.stiffness_npm;
    }

    fn write(&mut self, io: &Io<'_>) -> Result<(), Fault> {
        let mut values = [0.0; MAX_JOINTS];
        values[..JOINTS].copy_from_slice(&self.q_cmd);
        io.write(
            self.command_out,
            JointCommand {
                mode: JointCommandMode::Position,
                values,
            },
        )?;
        io.write(self.tare_out, self.tare)?;
        io.write(self.status_out, self.status)
    }
}
