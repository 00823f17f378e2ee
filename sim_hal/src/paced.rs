//! The in-process world paced in real time: the controller sleeps to absolute deadlines on a
//! real clock, and the world is stepped to each deadline *before* the sleep. Between the end of a
//! cycle and the next deadline no command reaches the world, so its state at the deadline is
//! known early; stepping it after the wake-up instead would add the physics' compute time (tens
//! of microseconds at 1 kHz) to every measured wake-up latency. Used for loop timing, where the
//! real sleeping and waking is what is measured, and for the robots of a distributed team, each
//! in its own process on one mission clock. The real clock is handed in (the drivers'
//! monotonic clock), so the simulator does not depend on the real drivers.

use hal::{Clock, Nanos};

use crate::lockstep::LockstepWorld;
use crate::points::PointsLockstep;

/// A world that a paced clock steps to each deadline.
pub trait Stepped {
    /// Steps the world to world time `t`.
    fn step_to(&self, t: Nanos);
}

impl Stepped for LockstepWorld {
    fn step_to(&self, t: Nanos) {
        self.with((), |w| w.advance_to(t));
    }
}

impl Stepped for PointsLockstep {
    fn step_to(&self, t: Nanos) {
        self.with((), |w| w.advance_to(t));
    }
}

/// Real time for the controller, world time = real time since the origin.
pub struct PacedClock<R: Clock, W: Stepped = LockstepWorld> {
    world: W,
    real: R,
    t0: Nanos,
}

impl<R: Clock, W: Stepped> PacedClock<R, W> {
    /// Starts the pacing now, on `real`.
    pub fn new(world: W, real: R) -> Self {
        let t0 = real.now();
        Self::since(world, real, t0)
    }

    /// World time 0 is `t0` on `real` (a team's common mission clock; `t0` may be in the past,
    /// never in the future: the clock saturates at 0 before it).
    pub fn since(world: W, real: R, t0: Nanos) -> Self {
        Self { world, real, t0 }
    }
}

impl<R: Clock, W: Stepped> Clock for PacedClock<R, W> {
    fn now(&self) -> Nanos {
        self.real.now().saturating_sub(self.t0)
    }

    fn sleep_until(&mut self, deadline: Nanos) {
        // The stand-in for physics costs the real robot computer nothing: it runs before the
        // sleep, outside the next cycle's wake-up.
        self.world.step_to(deadline);
        self.real.sleep_until(self.t0 + deadline);
    }
}
