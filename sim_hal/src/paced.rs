//! The in-process world paced in real time: the controller sleeps to absolute deadlines on a
//! real clock and the world catches up when it wakes. Used for loop timing, where the real
//! sleeping and waking is what is measured. The real clock is handed in (the drivers' monotonic
//! clock), so the simulator does not depend on the real drivers.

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
        self.real.sleep_until(self.t0 + deadline);
        // The world steps after the wake-up, outside the next cycle's measured window: it is
        // the stand-in for physics, which costs the real robot computer nothing.
        let now = self.now();
        self.world.with((), |w| w.advance_to(now));
    }
}
