//! `hal` devices bound to slots: one endpoint kind per device role. Each reads its device into
//! its output slots at the start of a cycle and writes its input slots to the device at the end,
//! and forwards the device's lifecycle. Device kinds in robot files: [`DRIVE_BASE`], [`WIFI`],
//! [`POINT_ROBOT`], [`ARM`], [`FORCE_SENSOR`] (in [`arm`]), [`MAV`], [`EPM`] (in [`mav`]), [`PEER`] (a team peer over the team link).
//!
//! A device that rejects a command is not an error of the loop: the rejection reaches the tasks
//! in the next cycle through the device's `fault` slot (a safety task stops the robot on it).

mod arm;
mod mav;
mod peer;

use std::any::Any;

use hal::base::{DriveBase, Odometry, VelocityCommand};
use hal::point::{PointRobot, PointState};
use hal::wifi::{WifiAdapters, WifiReadings};
use hal::{Error, ErrorKind, Nanos, Reading};

use crate::endpoint::{Endpoint, EndpointError};
use crate::graph::GraphError;
use crate::ports::{Input, Io, Output, PortBinder};
use crate::task::Context;

pub use arm::{ARM, ArmEndpoint, FORCE_SENSOR, ForceSensorEndpoint};
pub use mav::{EPM, EpmEndpoint, MAV, MavEndpoint};
pub use peer::{PEER, PeerEndpoint};

/// A drive base: `odometry`, `fault` out; `command` in.
pub const DRIVE_BASE: &str = "drive_base";
/// A set of WiFi adapters: `readings` out.
pub const WIFI: &str = "wifi";
/// A point robot of a team: `state`, `fault` out; `accel` in.
pub const POINT_ROBOT: &str = "point_robot";

/// What a bound device makes of its device's lifecycle errors (for endpoints defined elsewhere
/// too, such as the down camera's in `tasks`).
pub fn lifecycle<E: Error>(name: &str, what: &str, r: Result<(), E>) -> Result<(), EndpointError> {
    r.map_err(|e| EndpointError {
        endpoint: name.to_string(),
        reason: format!("{what} failed: {}", e.kind()),
    })
}

/// Logs a device that could not enter its safe state (outside the cycle's measured work).
pub fn log_safe<E: Error>(name: &str, r: Result<(), E>) {
    if let Err(e) = r {
        log::error!("{name}: could not enter its safe state: {}", e.kind());
    }
}

/// The endpoint of a [`DriveBase`].
pub struct DriveBaseEndpoint<B> {
    name: String,
    base: B,
    odometry: Output<Reading<Odometry>>,
    fault: Output<Option<ErrorKind>>,
    command: Input<VelocityCommand>,
    rejected: Option<ErrorKind>,
}

impl<B: DriveBase + 'static> DriveBaseEndpoint<B> {
    /// Binds `base` as device `ports.producer()`.
    pub fn bind(base: B, ports: &mut PortBinder<'_>) -> Result<Box<dyn Endpoint>, GraphError> {
        Ok(Box::new(Self {
            name: ports.producer().to_string(),
            odometry: ports.output("odometry"),
            fault: ports.output("fault"),
            command: ports.input("command")?,
            base,
            rejected: None,
        }))
    }

    /// The device (a mission's fault injection, outside the cycle).
    pub fn device_mut(&mut self) -> &mut B {
        &mut self.base
    }
}

impl<B: DriveBase + 'static> Endpoint for DriveBaseEndpoint<B> {
    fn name(&self) -> &str {
        &self.name
    }

    fn configure(&mut self) -> Result<(), EndpointError> {
        lifecycle(&self.name, "configure", self.base.configure())
    }

    fn activate(&mut self, now: Nanos) -> Result<(), EndpointError> {
        lifecycle(&self.name, "activate", self.base.activate(now))
    }

    fn read(&mut self, cx: &mut Context<'_>, io: &Io<'_>) {
        let r = self.base.read_odometry(cx.now_ns);
        // A port that cannot be written is a wiring bug the graph check refuses; nothing to do.
        let _ = io.write(self.odometry, r);
        let _ = io.write(self.fault, self.rejected.take());
    }

    fn write(&mut self, cx: &mut Context<'_>, io: &Io<'_>) {
        let cmd = io.read(self.command).map_or(VelocityCommand::STOP, |c| *c);
        if let Err(e) = self.base.command(cmd, cx.now_ns) {
            self.rejected = Some(e.kind());
        }
    }

    fn safe_state(&mut self, now: Nanos) {
        log_safe(&self.name, self.base.safe_state(now));
    }

    fn deactivate(&mut self, now: Nanos) {
        log_safe(&self.name, self.base.deactivate(now));
    }

    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}

/// The endpoint of a set of [`WifiAdapters`].
pub struct WifiEndpoint<W> {
    name: String,
    wifi: W,
    readings: Output<WifiReadings>,
}

impl<W: WifiAdapters + 'static> WifiEndpoint<W> {
    /// Binds `wifi` as device `ports.producer()`.
    pub fn bind(wifi: W, ports: &mut PortBinder<'_>) -> Result<Box<dyn Endpoint>, GraphError> {
        Ok(Box::new(Self {
            name: ports.producer().to_string(),
            readings: ports.output("readings"),
            wifi,
        }))
    }

    /// The adapters (a mission's fault injection and ground truth, outside the cycle).
    pub fn device_mut(&mut self) -> &mut W {
        &mut self.wifi
    }
}

impl<W: WifiAdapters + 'static> Endpoint for WifiEndpoint<W> {
    fn name(&self) -> &str {
        &self.name
    }

    fn configure(&mut self) -> Result<(), EndpointError> {
        lifecycle(&self.name, "configure", self.wifi.configure())
    }

    fn activate(&mut self, now: Nanos) -> Result<(), EndpointError> {
        lifecycle(&self.name, "activate", self.wifi.activate(now))
    }

    fn read(&mut self, cx: &mut Context<'_>, io: &Io<'_>) {
        if let Ok(mut r) = io.modify(self.readings) {
            self.wifi.read_all(cx.now_ns, &mut r);
        }
    }

    fn write(&mut self, _cx: &mut Context<'_>, _io: &Io<'_>) {}

    fn safe_state(&mut self, now: Nanos) {
        log_safe(&self.name, self.wifi.safe_state(now));
    }

    fn deactivate(&mut self, now: Nanos) {
        log_safe(&self.name, self.wifi.deactivate(now));
    }

    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}

/// The endpoint of one [`PointRobot`].
pub struct PointRobotEndpoint<P> {
    name: String,
    robot: P,
    state: Output<Reading<PointState>>,
    fault: Output<Option<ErrorKind>>,
    accel: Input<[f64; 2]>,
    rejected: Option<ErrorKind>,
    command_faults: u64,
}

impl<P: PointRobot + 'static> PointRobotEndpoint<P> {
    /// Binds `robot` as device `ports.producer()`.
    pub fn bind(robot: P, ports: &mut PortBinder<'_>) -> Result<Box<dyn Endpoint>, GraphError> {
        Ok(Box::new(Self {
            name: ports.producer().to_string(),
            state: ports.output("state"),
            fault: ports.output("fault"),
            accel: ports.input("accel")?,
            robot,
            rejected: None,
            command_faults: 0,
        }))
    }

    /// Commands the robot refused so far.
    pub fn command_faults(&self) -> u64 {
        self.command_faults
    }
}

impl<P: PointRobot + 'static> Endpoint for PointRobotEndpoint<P> {
    fn name(&self) -> &str {
        &self.name
    }

    fn configure(&mut self) -> Result<(), EndpointError> {
        lifecycle(&self.name, "configure", self.robot.configure())
    }

    fn activate(&mut self, now: Nanos) -> Result<(), EndpointError> {
        lifecycle(&self.name, "activate", self.robot.activate(now))
    }

    fn read(&mut self, cx: &mut Context<'_>, io: &Io<'_>) {
        let _ = io.write(self.state, self.robot.read_state(cx.now_ns));
        let _ = io.write(self.fault, self.rejected.take());
    }

    fn write(&mut self, cx: &mut Context<'_>, io: &Io<'_>) {
        let a = io.read(self.accel).map_or([0.0; 2], |a| *a);
        if let Err(e) = self.robot.command(a, cx.now_ns) {
            self.rejected = Some(e.kind());
            self.command_faults += 1;
        }
    }

    fn safe_state(&mut self, now: Nanos) {
        log_safe(&self.name, self.robot.safe_state(now));
    }

    fn deactivate(&mut self, now: Nanos) {
        log_safe(&self.name, self.robot.deactivate(now));
    }

    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}
