//! `teleop`: the operator's commands (§1.3.4, annex C §3.1) as base and camera motion, in tank
//! control or free look control, within the robot's limits; the base stops when commands stop.
//!
//! - Tank control: `forward` and `turn` are the base's speed and yaw rate; `pan` turns the camera
//!   relative to the base.
//! - Free look control (FLC, Ögren et al. 2014): `pan` turns the camera in the world frame and the
//!   base turns to follow it; `forward` drives along the camera's view (a tracked base moves
//!   along its heading, so its speed is the view's component, none while the view is more than
//!   90° off).
//!
//! The mode is the command's, so the operator can switch at any time (the reviewers' point 4:
//! FLC is unsuitable in very cluttered spaces). In a teleoperation graph the operator stands in
//! for the planner: this task's `status` says the operator is lost when commands are stale, so
//! the safety task stops the base (`operator lost`) when the operator's link is lost.

use hal::Nanos;
use hal::base::VelocityCommand;
use hal::clock::secs_to_nanos;
use ipc::{OperatorCommand, control_mode};
use runtime::task::read_section;
use runtime::{
    BuildContext, ConfigIssue, Context, Fault, GraphError, Input, Io, Output, PortBinder, Task,
};
use serde::{Deserialize, Serialize};

use super::{BaseLimits, EstimatedState, PlanStatus, WithLimits, ramp};

/// The teleop task's section; the base's limits come from the robot file's `[limits]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeleopSection {
    /// Commands older than this stop the base, s.
    pub command_timeout_s: f64,
    /// The camera's pan rate at full input, rad/s.
    pub pan_rate_radps: f64,
    /// The camera's pan range either side of ahead, rad.
    pub pan_limit_rad: f64,
    /// Yaw-rate gain of the base following the camera in FLC, 1/s.
    pub follow_gain: f64,
}

/// The teleop task's resolved configuration (recorded).
pub type TeleopConfig = WithLimits<TeleopSection>;

/// The operator's commands as motion.
pub struct Teleop {
    estimate: Input<EstimatedState>,
    command_in: Input<Option<OperatorCommand>>,
    command: Output<VelocityCommand>,
    status: Output<PlanStatus>,
    pan_out: Output<f64>,
    cfg: TeleopSection,
    limits: BaseLimits,
    timeout_ns: Nanos,
    /// The newest valid command and when it arrived.
    held: Option<(OperatorCommand, Nanos)>,
    last_seq: u64,
    /// Camera pan relative to the base, rad.
    pan_rad: f64,
    /// The camera's heading in the world when last moved, rad (FLC holds it while the base
    /// turns under the camera).
    view_rad: Option<f64>,
    last_cmd: VelocityCommand,
    last_ns: Option<Nanos>,
}

impl Task for Teleop {
    const KIND: &'static str = "teleop";
    type Config = TeleopConfig;

    fn configure(
        section: &toml::Table,
        ctx: &BuildContext<'_>,
    ) -> Result<TeleopConfig, ConfigIssue> {
        let c: TeleopSection = read_section(section)?;
        // Below a few cycles every late command would stop the base; above seconds a lost link
        // drives on blind for too long.
        crate::check::within("command_timeout_s", c.command_timeout_s, 0.05, 5.0)?;
        crate::check::within("pan_rate_radps", c.pan_rate_radps, 0.01, 10.0)?;
        crate::check::within("pan_limit_rad", c.pan_limit_rad, 0.0, core::f64::consts::PI)?;
        crate::check::within("follow_gain", c.follow_gain, 0.01, 50.0)?;
        Ok(WithLimits {
            section: c,
            limits: ctx.robot.limits,
        })
    }

    fn new(c: &TeleopConfig, p: &mut PortBinder<'_>) -> Result<Self, GraphError> {
        Ok(Self {
            estimate: p.input("estimate")?,
            command_in: p.input("command")?,
            command: p.output("command"),
            status: p.output("status"),
            pan_out: p.output("camera_pan"),
            cfg: c.section.clone(),
            limits: c.limits,
            timeout_ns: secs_to_nanos(c.section.command_timeout_s),
            held: None,
            last_seq: 0,
            pan_rad: 0.0,
            view_rad: None,
            last_cmd: VelocityCommand::STOP,
            last_ns: None,
        })
    }

    fn process(&mut self, cx: &mut Context<'_>, io: &Io<'_>) -> Result<(), Fault> {
        let now = cx.now_ns;
        let dt = self
            .last_ns
            .map(|t| now.saturating_sub(t) as f64 * 1e-9)
            .unwrap_or(0.0);
        self.last_ns = Some(now);
        // A station restarted counts from 1 again: any new number is taken, a repeat is not.
        if let Some(c) = *io.read(self.command_in)?
            && c.is_valid()
            && c.seq != self.last_seq
        {
            self.last_seq = c.seq;
            self.held = Some((c, now));
        }
        let est = *io.read(self.estimate)?;
        let fresh = self
            .held
            .filter(|&(_, at)| now.saturating_sub(at) <= self.timeout_ns)
            .map(|(c, _)| c);
        let desired = match fresh {
            Some(c) if est.valid => self.motion(&c, &est, dt),
            _ => VelocityCommand::STOP,
        };
        let cmd = ramp(&self.limits, self.last_cmd, desired, dt);
        self.last_cmd = cmd;
        io.write(self.command, cmd)?;
        io.write(
            self.status,
            PlanStatus {
                // No planner in this graph: only the operator can be lost.
                planner_alive: true,
                operator_lost: fresh.is_none(),
                ..PlanStatus::default()
            },
        )?;
        io.write(self.pan_out, self.pan_rad)
    }

    fn safe_output(&mut self, _: &mut Context<'_>, io: &Io<'_>) {
        self.last_cmd = VelocityCommand::STOP;
        let _ = io.write(self.command, VelocityCommand::STOP);
        let _ = io.write(
            self.status,
            PlanStatus {
                planner_alive: true,
                operator_lost: true,
                ..PlanStatus::default()
            },
        );
        let _ = io.write(self.pan_out, self.pan_rad);
    }
}

impl Teleop {
    /// The base's demand for command `c` at `est`; moves the camera by its pan input over `dt`.
    fn motion(&mut self, c: &OperatorCommand, est: &EstimatedState, dt: f64) -> VelocityCommand {
        let (max_v, max_w) = (self.limits.max_linear_mps, self.limits.max_angular_radps);
        let pan_step = c.pan * self.cfg.pan_rate_radps * dt;
        let lim = self.cfg.pan_limit_rad;
        if c.mode == control_mode::FREE_LOOK {
            // The camera holds its heading in the world while the base turns under it: the pan
            // is the view's heading less the base's estimated one.
            let view = self.view_rad.unwrap_or(est.yaw_rad + self.pan_rad) + pan_step;
            self.pan_rad = hal::angle::diff(view, est.yaw_rad).clamp(-lim, lim);
            self.view_rad = Some(est.yaw_rad + self.pan_rad);
            let along_view = self.pan_rad.cos().max(0.0);
            VelocityCommand {
                linear_mps: c.forward * max_v * along_view,
                angular_radps: (self.cfg.follow_gain * self.pan_rad).clamp(-max_w, max_w),
            }
        } else {
            self.pan_rad = (self.pan_rad + pan_step).clamp(-lim, lim);
            self.view_rad = Some(est.yaw_rad + self.pan_rad);
            VelocityCommand {
                linear_mps: c.forward * max_v,
                angular_radps: c.turn * max_w,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use hal::Reading;
    use hal::base::Odometry;
    use runtime::LoopHealth;
    use runtime::bench::TaskBench;

    use super::*;
    use crate::AnyTask;

    /// The teleoperation graph: estimator, teleop, safety (a 0.2 s command timeout).
    const GRAPH: &str = r#"
        [[tasks]]
        name = "state_estimator"
        kind = "state_estimator"
        budget_us = 0
        inputs = { odometry = "base.odometry" }
        config = { odometry_timeout_s = 0.05 }

        [[tasks]]
        name = "teleop"
        kind = "teleop"
        budget_us = 0
        inputs = { estimate = "state_estimator.estimate", command = "ipc.operator_command" }
        config = { command_timeout_s = 0.2, pan_rate_radps = 1.0, pan_limit_rad = 2.0, follow_gain = 2.0 }

        [[tasks]]
        name = "safety"
        kind = "ugv_safety"
        budget_us = 0
        inputs = { estimate = "state_estimator.estimate", plan = "teleop.status", command = "teleop.command", health = "loop.health", base_fault = "base.fault" }
        config = { overrun_limit = 3 }
    "#;

    struct Bench {
        b: TaskBench<AnyTask>,
        yaw: f64,
        seq: u64,
    }

    impl Bench {
        fn new() -> Self {
            Self::with_pan_rate(1.0)
        }

        fn with_pan_rate(rate: f64) -> Self {
            let graph = GRAPH.replace(
                "pan_rate_radps = 1.0",
                &format!("pan_rate_radps = {rate:?}"),
            );
            let robot = super::super::tests::robot();
            let ctx = BuildContext {
                robot: &robot,
                mission: None,
                goals: &[],
                period_ns: 10_000_000,
            };
            Self {
                b: TaskBench::new(&graph, &ctx).expect("builds"),
                yaw: 0.0,
                seq: 0,
            }
        }

        /// One 10 ms cycle; `cmd` (with a new number) arrives when given. Integrates the yaw of
        /// the base's command as odometry would.
        fn step(&mut self, cmd: Option<OperatorCommand>) -> (VelocityCommand, f64, bool) {
            let now = self.b.now();
            let odo = Odometry {
                yaw_rad: self.yaw,
                ..Odometry::default()
            };
            self.b.set("base.odometry", Reading::fresh(odo, now));
            self.b.set("loop.health", LoopHealth::default());
            self.b.set::<Option<hal::ErrorKind>>("base.fault", None);
            let cmd = cmd.map(|c| {
                self.seq += 1;
                OperatorCommand { seq: self.seq, ..c }
            });
            self.b.set("ipc.operator_command", cmd);
            self.b.step();
            let out: VelocityCommand = self.b.get("safety.command");
            self.yaw += out.angular_radps * 0.01;
            let status: PlanStatus = self.b.get("teleop.status");
            (out, self.b.get("teleop.camera_pan"), !status.operator_lost)
        }
    }

    fn tank(forward: f64, turn: f64, pan: f64) -> Option<OperatorCommand> {
        Some(OperatorCommand {
            seq: 1,
            mode: control_mode::TANK,
            forward,
            turn,
            pan,
            ..Default::default()
        })
    }

    fn flc(forward: f64, pan: f64) -> Option<OperatorCommand> {
        Some(OperatorCommand {
            mode: control_mode::FREE_LOOK,
            ..tank(forward, 0.0, pan)?
        })
    }

    #[test]
    fn tank_control_drives_and_turns_within_the_limits_and_pans_the_camera_alone() {
        let mut b = Bench::new();
        let mut last = (VelocityCommand::STOP, 0.0, false);
        for _ in 0..200 {
            last = b.step(tank(1.0, -0.5, 0.5));
        }
        let (cmd, pan, alive) = last;
        assert!(alive);
        // The test robot's limits: 1 m/s and 1 rad/s.
        assert!((cmd.linear_mps - 1.0).abs() < 1e-9, "{cmd:?}");
        assert!((cmd.angular_radps + 0.5).abs() < 1e-9, "{cmd:?}");
        // 2 s at 0.5 rad/s, less the first cycle's zero dt: about 1 rad, relative to the base.
        assert!((pan - 1.0).abs() < 0.02, "pan {pan}");
    }

    #[test]
    fn free_look_turns_the_base_to_the_camera_and_drives_along_the_view() {
        let mut b = Bench::new();
        // The operator looks 0.5 rad to the left (0.5 s at 1 rad/s) without driving.
        for _ in 0..50 {
            b.step(flc(0.0, 1.0));
        }
        // Then drives along the view: the base turns under the camera, which keeps its heading.
        let mut out = (VelocityCommand::STOP, 0.0, false);
        for _ in 0..300 {
            out = b.step(flc(1.0, 0.0));
        }
        let (cmd, pan, _) = out;
        assert!(
            pan.abs() < 0.01,
            "the base has caught up with the view: pan {pan}"
        );
        assert!(
            (b.yaw - 0.5).abs() < 0.03,
            "the base faces the view: yaw {}",
            b.yaw
        );
        assert!((cmd.linear_mps - 1.0).abs() < 0.01, "{cmd:?}");
    }

    #[test]
    fn free_look_does_not_drive_while_the_view_is_behind() {
        // A camera that pans (4 rad/s) faster than the base turns (1 rad/s): the operator
        // looks behind to the right before the base has followed.
        let mut b = Bench::with_pan_rate(4.0);
        let mut pan = 0.0;
        for _ in 0..80 {
            pan = b.step(flc(0.0, -1.0)).1;
        }
        assert!(pan < -1.8, "the view is behind to the right: pan {pan}");
        // Driving "forward" along a view behind the base: the base turns, but does not move.
        for _ in 0..20 {
            let (cmd, pan, _) = b.step(flc(1.0, -1.0));
            assert!(pan < -core::f64::consts::FRAC_PI_2, "pan {pan}");
            assert!(
                cmd.linear_mps.abs() < 1e-12,
                "drives while looking back: {cmd:?}"
            );
            assert!(cmd.angular_radps < -0.9, "turns towards the view: {cmd:?}");
        }
    }

    #[test]
    fn silence_stops_the_base_and_says_the_operator_is_lost_and_a_repeat_is_not_fresh() {
        let mut b = Bench::new();
        for _ in 0..100 {
            b.step(tank(1.0, 0.0, 0.0));
        }
        // The same command number again and again is one command, not a stream.
        let held = OperatorCommand {
            seq: b.seq,
            ..tank(1.0, 0.0, 0.0).expect("command")
        };
        let mut lost_at = None;
        for k in 0..40 {
            b.b.set("ipc.operator_command", Some(held));
            let (cmd, _, alive) = b.step(None);
            if !alive && lost_at.is_none() {
                lost_at = Some(k);
                assert_eq!(cmd, VelocityCommand::STOP, "the safety task stops the base");
                // Named for what was lost: the operator, not a planner this graph does not have.
                let reasons: ipc::SafeReasons = b.b.get("safety.reasons");
                assert_eq!(reasons.to_string(), "operator lost");
            }
        }
        let k = lost_at.expect("the operator's silence is seen");
        // 0.2 s timeout: 20 cycles after the last new command.
        assert!((19..=21).contains(&k), "lost after {k} cycles");
        // A new command, and the base moves again.
        let (cmd, _, alive) = b.step(tank(1.0, 0.0, 0.0));
        assert!(alive && cmd.linear_mps > 0.0, "{cmd:?}");
    }

    #[test]
    fn invalid_commands_are_ignored() {
        let mut b = Bench::new();
        for _ in 0..10 {
            let (cmd, _, alive) = b.step(tank(f64::NAN, 0.0, 0.0));
            assert!(!alive);
            assert_eq!(cmd, VelocityCommand::STOP);
        }
        let (_, _, alive) = b.step(tank(2.0, 0.0, 0.0));
        assert!(!alive, "out of range");
    }
}
