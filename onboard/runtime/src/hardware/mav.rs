//! The MAV through its autopilot and the EPM gripper's pulse driver bound to slots. Device kinds
//! in robot files: [`MAV`] (`state`, `fault` out; `setpoint`, `request` in) and [`EPM`]
//! (`status`, `fault` out; `command` in).
//!
//! Requests ([`MavRequest`], [`EpmRequest`]) carry a sequence number: the endpoint carries one
//! out when the number changes, so the task can write its request every cycle and a pulse or a
//! mode change is never repeated by accident. A request the device refuses reaches the tasks in
//! the next cycle's `fault` slot.

use std::any::Any;

use hal::epm::{EpmDriver, EpmRequest, EpmStatus};
use hal::mav::{Mav, MavAction, MavRequest, MavSetpoint, MavState};
use hal::{Error, ErrorKind, Nanos, Reading};

use super::{lifecycle, log_safe};
use crate::endpoint::{Endpoint, EndpointError};
use crate::graph::GraphError;
use crate::ports::{Input, Io, Output, PortBinder};
use crate::task::Context;

/// A MAV: `state`, `fault` out; `setpoint`, `request` in.
pub const MAV: &str = "mav";
/// An EPM pulse driver: `status`, `fault` out; `command` in.
pub const EPM: &str = "epm";

/// The endpoint of a [`Mav`].
pub struct MavEndpoint<M> {
    name: String,
    mav: M,
    state: Output<Reading<MavState>>,
    fault: Output<Option<ErrorKind>>,
    setpoint: Input<MavSetpoint>,
    request: Input<MavRequest>,
    last_request: u32,
    streaming: bool,
    rejected: Option<ErrorKind>,
}

impl<M: Mav + 'static> MavEndpoint<M> {
    /// Binds `mav` as device `ports.producer()`.
    pub fn bind(mav: M, ports: &mut PortBinder<'_>) -> Result<Box<dyn Endpoint>, GraphError> {
        Ok(Box::new(Self {
            name: ports.producer().to_string(),
            state: ports.output("state"),
            fault: ports.output("fault"),
            setpoint: ports.input("setpoint")?,
            request: ports.input("request")?,
            mav,
            last_request: 0,
            streaming: false,
            rejected: None,
        }))
    }

    /// The device (ground truth and fault injection outside the cycle).
    pub fn device_mut(&mut self) -> &mut M {
        &mut self.mav
    }
}

impl<M: Mav + 'static> Endpoint for MavEndpoint<M> {
    fn name(&self) -> &str {
        &self.name
    }

    fn configure(&mut self) -> Result<(), EndpointError> {
        lifecycle(&self.name, "configure", self.mav.configure())
    }

    fn activate(&mut self, now: Nanos) -> Result<(), EndpointError> {
        lifecycle(&self.name, "activate", self.mav.activate(now))
    }

    fn read(&mut self, cx: &mut Context<'_>, io: &Io<'_>) {
        let r = self.mav.read_state(cx.now_ns);
        let _ = io.write(self.state, r);
        let _ = io.write(self.fault, self.rejected.take());
    }

    fn write(&mut self, cx: &mut Context<'_>, io: &Io<'_>) {
        let now = cx.now_ns;
        let req = io.read(self.request).map_or(MavRequest::default(), |r| *r);
        if req.seq != self.last_request {
            self.last_request = req.seq;
            let r = match req.action {
                MavAction::None => Ok(()),
                MavAction::Engage => {
                    self.streaming = true;
                    self.mav.engage(now)
                }
                MavAction::Land => {
                    self.streaming = false;
                    self.mav.land(now)
                }
            };
            if let Err(e) = r {
                self.rejected = Some(e.kind());
            }
        }
        // Setpoints stream only after an engage: before it the driver would refuse each one.
        if self.streaming
            && let Ok(sp) = io.read(self.setpoint)
            && let Err(e) = self.mav.send_setpoint(&sp, now)
        {
            self.rejected = Some(e.kind());
        }
    }

    fn safe_state(&mut self, now: Nanos) {
        self.streaming = false;
        log_safe(&self.name, self.mav.safe_state(now));
    }

    fn deactivate(&mut self, now: Nanos) {
        log_safe(&self.name, self.mav.deactivate(now));
    }

    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}

/// The endpoint of an [`EpmDriver`].
pub struct EpmEndpoint<D> {
    name: String,
    epm: D,
    status: Output<Reading<EpmStatus>>,
    fault: Output<Option<ErrorKind>>,
    command: Input<EpmRequest>,
    last_request: u32,
    rejected: Option<ErrorKind>,
}

impl<D: EpmDriver + 'static> EpmEndpoint<D> {
    /// Binds `epm` as device `ports.producer()`.
    pub fn bind(epm: D, ports: &mut PortBinder<'_>) -> Result<Box<dyn Endpoint>, GraphError> {
        Ok(Box::new(Self {
            name: ports.producer().to_string(),
            status: ports.output("status"),
            fault: ports.output("fault"),
            command: ports.input("command")?,
            epm,
            last_request: 0,
            rejected: None,
        }))
    }

    /// The device (ground truth and fault injection outside the cycle).
    pub fn device_mut(&mut self) -> &mut D {
        &mut self.epm
    }
}

impl<D: EpmDriver + 'static> Endpoint for EpmEndpoint<D> {
    fn name(&self) -> &str {
        &self.name
    }

    fn configure(&mut self) -> Result<(), EndpointError> {
        lifecycle(&self.name, "configure", self.epm.configure())
    }

    fn activate(&mut self, now: Nanos) -> Result<(), EndpointError> {
        lifecycle(&self.name, "activate", self.epm.activate(now))
    }

    fn read(&mut self, cx: &mut Context<'_>, io: &Io<'_>) {
        let r = self.epm.read_status(cx.now_ns);
        let _ = io.write(self.status, r);
        let _ = io.write(self.fault, self.rejected.take());
    }

    fn write(&mut self, cx: &mut Context<'_>, io: &Io<'_>) {
        let req = io.read(self.command).map_or(EpmRequest::default(), |r| *r);
        if req.seq == self.last_request {
            return;
        }
        self.last_request = req.seq;
        if let Some(cmd) = req.command
            && let Err(e) = self.epm.request(cmd, cx.now_ns)
        {
            self.rejected = Some(e.kind());
        }
    }

    fn safe_state(&mut self, now: Nanos) {
        log_safe(&self.name, self.epm.safe_state(now));
    }

    fn deactivate(&mut self, now: Nanos) {
        log_safe(&self.name, self.epm.deactivate(now));
    }

    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}
