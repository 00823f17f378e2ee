//! `arm_guard`: the arm's and the sensor's faults as safe-state reasons, each by name
//! (`ipc::safe`): a joint's heartbeat lost, a joint faulted, the sensor silent or faulty, too
//! many destroyed frames on the bus, a joint torque beyond its limit. Stateless: a reason holds
//! while its cause does, so the touch task sees it in the cycle the driver reported it.

use hal::Reading;
use hal::Status;
use hal::arm::{ArmHealth, JointState};
use hal::force::{SensorHealth, Wrench};
use ipc::{SafeReason, SafeReasons};
use runtime::task::read_section;
use runtime::{
    BuildContext, ConfigIssue, Context, Fault, GraphError, Input, Io, Output, PortBinder, Task,
};
use serde::{Deserialize, Serialize};

/// The guard's configuration (from the robot file's `[arm]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GuardConfig {
    /// Torque limit per joint, N·m.
    #[serde(default)]
    pub max_torque_nm: Vec<f64>,
    /// Bus errors within the driver's window beyond which the arm stops pushing.
    #[serde(default)]
    pub bus_error_limit: u32,
}

/// The guard.
pub struct ArmGuard {
    joints: Input<Reading<JointState>>,
    arm_health: Input<ArmHealth>,
    wrench: Input<Reading<Wrench>>,
    sensor_health: Input<SensorHealth>,
    reasons: Output<SafeReasons>,
    max_torque: [f64; 6],
    bus_error_limit: u32,
}

impl Task for ArmGuard {
    const KIND: &'static str = "arm_guard";
    type Config = GuardConfig;

    fn configure(
        section: &toml::Table,
        ctx: &BuildContext<'_>,
    ) -> Result<GuardConfig, ConfigIssue> {
        let mut c: GuardConfig = read_section(section)?;
        let arm = ctx
            .robot
            .arm
            .as_ref()
            .ok_or_else(|| ConfigIssue::new("", "arm tasks need the robot file's [arm]"))?;
        c.max_torque_nm = arm.joints.iter().map(|j| j.max_torque_nm).collect();
        c.bus_error_limit = arm.canopen.bus_error_limit;
        Ok(c)
    }

    fn new(c: &GuardConfig, p: &mut PortBinder<'_>) -> Result<Self, GraphError> {
        let mut max_torque = [f64::INFINITY; 6];
        for (m, t) in max_torque.iter_mut().zip(&c.max_torque_nm) {
            *m = *t;
        }
        Ok(Self {
            joints: p.input("joints")?,
            arm_health: p.input("arm_health")?,
            wrench: p.input("wrench")?,
            sensor_health: p.input("sensor_health")?,
            reasons: p.output("reasons"),
            max_torque,
            bus_error_limit: c.bus_error_limit,
        })
    }

    fn process(&mut self, _: &mut Context<'_>, io: &Io<'_>) -> Result<(), Fault> {
        let h = *io.read(self.arm_health)?;
        let j = *io.read(self.joints)?;
        let w = *io.read(self.wrench)?;
        let sh = *io.read(self.sensor_health)?;
        let mut r = SafeReasons::NONE;
        if h.heartbeat_lost != 0 {
            r.insert(SafeReason::ArmJointLost);
        }
        if h.faulted & !h.heartbeat_lost != 0 {
            r.insert(SafeReason::ArmJointFault);
        }
        // Before the first sample the sensor is not lost, only not there yet: the touch task
        // waits for it.
        if sh.frames > 0 && (sh.lost || sh.status_fault || matches!(w.status, Status::Failed(_))) {
            r.insert(SafeReason::ForceSensorLost);
        }
        if h.recent_bus_errors > self.bus_error_limit {
            r.insert(SafeReason::ArmBusErrors);
        }
        if h.all_enabled
            && j.value
                .effort
                .iter()
                .zip(&self.max_torque)
                .any(|(e, m)| e.abs() > *m)
        {
            r.insert(SafeReason::ArmTorqueLimit);
        }
        io.write(self.reasons, r)
    }

    fn safe_output(&mut self, _: &mut Context<'_>, io: &Io<'_>) {
        let _ = io.write(self.reasons, SafeReason::TaskFault.into());
    }
}
