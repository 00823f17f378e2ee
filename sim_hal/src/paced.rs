//! The in-process world paced in real time: the controller sleeps to absolute deadlines on the
//! real monotonic clock and the world catches up when it wakes. Used for loop timing, where the
//! real sleeping and waking is what is measured.

use drivers::MonotonicClock;
use hal::{Clock, Nanos};

use crate::lockstep::LockstepWorld;

/// Real time for the controller, world time = real time since the start.
pub struct PacedClock {
    world: LockstepWorld,
    real: MonotonicClock,
    t0: Nanos,
}

impl PacedClock {
    /// Starts the pacing now.
    pub fn new(world: LockstepWorld) -> Self {
        let real = MonotonicClock;
        Self {
            t0: real.now(),
            world,
            real,
        }
    }
}

impl Clock for PacedClock {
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
