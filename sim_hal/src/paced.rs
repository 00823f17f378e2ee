//! The in-process world paced in real time: the controller sleeps to absolute deadlines on a
//! real clock, and the world is stepped to each deadline *before* the sleep. Between the end of a
//! cycle and the next deadline no command reaches the world, so its state at the deadline is
//! known early; stepping it after the wake-up instead would add the physics' compute time (tens
//! of microseconds at 1 kHz) to every measured wake-up latency. Used for loop timing, where the
//! real sleeping and waking is what is measured. The real clock is handed in (the drivers'
//! monotonic clock), so the simulator does not depend on the real drivers.

use hal::{Clock, Nanos};

use crate::lockstep::LockstepWorld;

/// Real time for the controller, world time = real time since the start.
pub struct PacedClock<R: Clock> {
    world: LockstepWorld,
    real: R,
    t0: Nanos,
}

impl<R: Clock> PacedClock<R> {
    /// Starts the pacing now, on `real`.
    pub fn new(world: LockstepWorld, real: R) -> Self {
        Self {
            t0: real.now(),
            world,
            real,
        }
    }
}

impl<R: Clock> Clock for PacedClock<R> {
    fn now(&self) -> Nanos {
        self.real.now().saturating_sub(self.t0)
    }

    fn sleep_until(&mut self, deadline: Nanos) {
        // The stand-in for physics costs the real robot computer nothing: it runs before the
        // sleep, outside the next cycle's wake-up.
        self.world.with((), |w| w.advance_to(deadline));
        self.real.sleep_until(self.t0 + deadline);
    }
}
