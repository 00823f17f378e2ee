//! The arm and its wrist force sensor bound to slots. Device kinds in robot files: [`ARM`]
//! (`joints`, `health`, `fault` out; `command` in) and [`FORCE_SENSOR`] (`wrench`, `health`
//! out; `tare` in: a rising edge zeroes the sensor at the next read).

use std::any::Any;

use hal::arm::{Arm, ArmHealth, JointCommand, JointState};
use hal::force::{ForceSensor, SensorHealth, Wrench};
use hal::{Error, ErrorKind, Nanos, Reading};

use super::{lifecycle, log_safe};
use crate::endpoint::{Endpoint, EndpointError};
use crate::graph::GraphError;
use crate::ports::{Input, Io, Output, PortBinder};
use crate::task::Context;

/// An arm: `joints`, `health`, `fault` out; `command` in.
pub const ARM: &str = "arm";
/// A force sensor: `wrench`, `health` out; `tare` in.
pub const FORCE_SENSOR: &str = "force_sensor";

/// The endpoint of an [`Arm`].
pub struct ArmEndpoint<A> {
    name: String,
    arm: A,
    joints: Output<Reading<JointState>>,
    health: Output<ArmHealth>,
    fault: Output<Option<ErrorKind>>,
    command: Input<JointCommand>,
    rejected: Option<ErrorKind>,
    commanded: bool,
}

impl<A: Arm + 'static> ArmEndpoint<A> {
    /// Binds `arm` as device `ports.producer()`.
    pub fn bind(arm: A, ports: &mut PortBinder<'_>) -> Result<Box<dyn Endpoint>, GraphError> {
        Ok(Box::new(Self {
            name: ports.producer().to_string(),
            joints: ports.output("joints"),
            health: ports.output("health"),
            fault: ports.output("fault"),
            command: ports.input("command")?,
            arm,
            rejected: None,
            commanded: false,
        }))
    }

    /// The device (ground truth and fault injection outside the cycle).
    pub fn device_mut(&mut self) -> &mut A {
        &mut self.arm
    }
}

impl<A: Arm + 'static> Endpoint for ArmEndpoint<A> {
    fn name(&self) -> &str {
        &self.name
    }

    fn configure(&mut self) -> Result<(), EndpointError> {
        lifecycle(&self.name, "configure", self.arm.configure())
    }

    fn activate(&mut self, now: Nanos) -> Result<(), EndpointError> {
        lifecycle(&self.name, "activate", self.arm.activate(now))
    }

    fn read(&mut self, cx: &mut Context<'_>, io: &Io<'_>) {
        let r = self.arm.read_joints(cx.now_ns);
        let _ = io.write(self.joints, r);
        let _ = io.write(self.health, self.arm.health());
        let _ = io.write(self.fault, self.rejected.take());
    }

    fn write(&mut self, cx: &mut Context<'_>, io: &Io<'_>) {
        // Before a task has written a command (the default is all zeros) the arm holds.
        let cmd = io.read(self.command).map(|c| *c);
        let r = match cmd {
            Ok(c) if c != JointCommand::default() || self.commanded => {
                self.commanded = true;
                self.arm.command(&c, cx.now_ns)
            }
            _ => self.arm.safe_state(cx.now_ns),
        };
        if let Err(e) = r {
            self.rejected = Some(e.kind());
        }
    }

    fn safe_state(&mut self, now: Nanos) {
        log_safe(&self.name, self.arm.safe_state(now));
    }

    fn deactivate(&mut self, now: Nanos) {
        log_safe(&self.name, self.arm.deactivate(now));
    }

    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}

/// The endpoint of a [`ForceSensor`].
pub struct ForceSensorEndpoint<S> {
    name: String,
    sensor: S,
    wrench: Output<Reading<Wrench>>,
    health: Output<SensorHealth>,
    tare: Input<bool>,
    last_tare: bool,
}

impl<S: ForceSensor + 'static> ForceSensorEndpoint<S> {
    /// Binds `sensor` as device `ports.producer()`.
    pub fn bind(sensor: S, ports: &mut PortBinder<'_>) -> Result<Box<dyn Endpoint>, GraphError> {
        Ok(Box::new(Self {
            name: ports.producer().to_string(),
            wrench: ports.output("wrench"),
            health: ports.output("health"),
            tare: ports.input("tare")?,
            sensor,
            last_tare: false,
        }))
    }
}

impl<S: ForceSensor + 'static> Endpoint for ForceSensorEndpoint<S> {
    fn name(&self) -> &str {
        &self.name
    }

    fn configure(&mut self) -> Result<(), EndpointError> {
        lifecycle(&self.name, "configure", self.sensor.configure())
    }

    fn activate(&mut self, now: Nanos) -> Result<(), EndpointError> {
        lifecycle(&self.name, "activate", self.sensor.activate(now))
    }

    fn read(&mut self, cx: &mut Context<'_>, io: &Io<'_>) {
        let r = self.sensor.read_wrench(cx.now_ns);
        let _ = io.write(self.wrench, r);
        let _ = io.write(self.health, self.sensor.health());
    }

    fn write(&mut self, _cx: &mut Context<'_>, io: &Io<'_>) {
        let t = io.read(self.tare).is_ok_and(|t| *t);
        if t && !self.last_tare && self.sensor.tare().is_err() {
            log::warn!(
                "{}: tare refused (no sample yet, or a faulty status)",
                self.name
            );
        }
        self.last_tare = t;
    }

    fn safe_state(&mut self, now: Nanos) {
        log_safe(&self.name, self.sensor.safe_state(now));
    }

    fn deactivate(&mut self, now: Nanos) {
        log_safe(&self.name, self.sensor.deactivate(now));
    }

    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}
