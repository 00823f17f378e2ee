//! A team peer heard over the team link, bound to slots (device kind [`PEER`]: `state` out).

use std::any::Any;

use hal::Nanos;
use hal::team::{PeerLink, PeerState};

use super::{lifecycle, log_safe};
use crate::endpoint::{Endpoint, EndpointError};
use crate::graph::GraphError;
use crate::ports::{Io, Output, PortBinder};
use crate::task::Context;

/// A peer robot: `state` out.
pub const PEER: &str = "peer";

/// The endpoint of a [`PeerLink`].
pub struct PeerEndpoint<L> {
    name: String,
    link: L,
    state: Output<hal::Reading<PeerState>>,
}

impl<L: PeerLink + 'static> PeerEndpoint<L> {
    /// Binds `link` as device `ports.producer()`.
    pub fn bind(link: L, ports: &mut PortBinder<'_>) -> Result<Box<dyn Endpoint>, GraphError> {
        Ok(Box::new(Self {
            name: ports.producer().to_string(),
            state: ports.output("state"),
            link,
        }))
    }
}

impl<L: PeerLink + 'static> Endpoint for PeerEndpoint<L> {
    fn name(&self) -> &str {
        &self.name
    }

    fn configure(&mut self) -> Result<(), EndpointError> {
        lifecycle(&self.name, "configure", self.link.configure())
    }

    fn activate(&mut self, now: Nanos) -> Result<(), EndpointError> {
        lifecycle(&self.name, "activate", self.link.activate(now))
    }

    fn read(&mut self, cx: &mut Context<'_>, io: &Io<'_>) {
        let r = self.link.read_peer(cx.now_ns);
        let _ = io.write(self.state, r);
    }

    fn write(&mut self, _cx: &mut Context<'_>, _io: &Io<'_>) {}

    fn safe_state(&mut self, now: Nanos) {
        log_safe(&self.name, self.link.safe_state(now));
    }

    fn deactivate(&mut self, now: Nanos) {
        log_safe(&self.name, self.link.deactivate(now));
    }

    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}
