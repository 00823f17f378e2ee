//! The tracked base over CANopen bound to slots: the drive base's `odometry` and `fault` out and
//! `command` in (as every drive base, so the UGV graph is unchanged), and `frames` out: what it
//! received from the bus in the cycle, so a record keeps the CAN frames the driver read.

use std::any::Any;

use drivers::tracks::TrackedBase;
use hal::base::{DriveBase, Odometry, VelocityCommand};
use hal::can::{CanBus, CanController, CanRxLog};
use hal::{Device, ErrorKind, Nanos, Reading};
use runtime::ports::{Input, Io, Output};
use runtime::task::Context;
use runtime::{Endpoint, EndpointError, GraphError, PortBinder};

/// The endpoint of a [`TrackedBase`].
pub struct TrackedBaseEndpoint<B> {
    name: String,
    base: TrackedBase<B>,
    odometry: Output<Reading<Odometry>>,
    fault: Output<Option<ErrorKind>>,
    frames: Output<CanRxLog>,
    command: Input<VelocityCommand>,
    rejected: Option<ErrorKind>,
}

impl<B: CanBus + CanController + 'static> TrackedBaseEndpoint<B> {
    /// Binds `base` as device `ports.producer()`.
    pub fn bind(
        base: TrackedBase<B>,
        ports: &mut PortBinder<'_>,
    ) -> Result<Box<dyn Endpoint>, GraphError> {
        Ok(Box::new(Self {
            name: ports.producer().to_string(),
            odometry: ports.output("odometry"),
            fault: ports.output("fault"),
            frames: ports.output("frames"),
            command: ports.input("command")?,
            base,
            rejected: None,
        }))
    }

    /// The base (start-up's bring-up, a mission's figures, outside the cycle).
    pub fn device_mut(&mut self) -> &mut TrackedBase<B> {
        &mut self.base
    }
}

fn lifecycle(name: &str, what: &str, r: Result<(), ErrorKind>) -> Result<(), EndpointError> {
    r.map_err(|e| EndpointError {
        endpoint: name.to_string(),
        reason: format!("{what} failed: {e}"),
    })
}

impl<B: CanBus + CanController + 'static> Endpoint for TrackedBaseEndpoint<B> {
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
        let _ = io.write(self.frames, *self.base.rx_log());
    }

    fn write(&mut self, cx: &mut Context<'_>, io: &Io<'_>) {
        let cmd = io.read(self.command).map_or(VelocityCommand::STOP, |c| *c);
        if let Err(e) = self.base.command(cmd, cx.now_ns) {
            self.rejected = Some(e);
        }
    }

    fn safe_state(&mut self, now: Nanos) {
        if let Err(e) = self.base.safe_state(now) {
            log::error!("{}: could not enter its safe state: {e}", self.name);
        }
    }

    fn deactivate(&mut self, now: Nanos) {
        if let Err(e) = self.base.deactivate(now) {
            log::error!("{}: could not deactivate: {e}", self.name);
        }
    }

    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}
