//! Endpoints: what the loop reads at the start of a cycle and writes at its end (after
//! ros2_control's hardware interfaces). A device bound to its slots, the iceoryx2 subscriptions
//! and publications, a helper thread's feed, and in replay the record itself are endpoints.
//!
//! Endpoints are boxed trait objects: the set depends on the robot file and the backend (sim or
//! real), and a virtual call per endpoint per cycle costs nothing next to the devices' own work.
//! Tasks, the many small steps, are dispatched statically ([`crate::task::TaskSet`]).

use std::any::Any;

use hal::Nanos;

use crate::ports::Io;
use crate::task::Context;

/// Why an endpoint could not configure or activate: the loop does not start.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{endpoint}: {reason}")]
pub struct EndpointError {
    /// The endpoint's name.
    pub endpoint: String,
    /// Why.
    pub reason: String,
}

/// Something at the edge of the loop, with the lifecycle of a device.
pub trait Endpoint {
    /// The name its slots are prefixed with and logs use.
    fn name(&self) -> &str;

    /// Start-up: open and check (may allocate).
    fn configure(&mut self) -> Result<(), EndpointError> {
        Ok(())
    }

    /// Just before the first cycle.
    fn activate(&mut self, _now: Nanos) -> Result<(), EndpointError> {
        Ok(())
    }

    /// Start of a cycle: fill the endpoint's output slots. Never allocates, blocks or panics.
    fn read(&mut self, cx: &mut Context<'_>, io: &Io<'_>);

    /// End of a cycle: take the endpoint's input slots out. Never allocates, blocks or panics.
    fn write(&mut self, cx: &mut Context<'_>, io: &Io<'_>);

    /// Between cycles, outside the measured cycle: work that may allocate and cannot wait for
    /// start-up (an iceoryx2 subscriber connects to a publisher that appeared later, on its
    /// first receive). The default does nothing.
    fn between_cycles(&mut self) {}

    /// Puts what the endpoint drives in its safe state.
    fn safe_state(&mut self, now: Nanos);

    /// After the last cycle.
    fn deactivate(&mut self, _now: Nanos) {}

    /// The concrete endpoint, for a mission's fault injection and metrics (outside the cycle).
    fn as_any_mut(&mut self) -> &mut dyn Any;
}
