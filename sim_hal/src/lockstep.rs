//! Lock-step backend: the world lives in the controller's process and advances exactly to each
//! deadline the controller sleeps until, so runs are deterministic and faster than real time.

use std::cell::RefCell;
use std::rc::Rc;

use hal::base::{DriveBase, Odometry, VelocityCommand};
use hal::{Clock, ErrorKind, Nanos, Reading};

use crate::ugv::UgvWorld;

/// The shared world of a lock-step run (one thread: the controller's).
#[derive(Clone)]
pub struct LockstepWorld(Rc<RefCell<UgvWorld>>);

impl LockstepWorld {
    /// Wraps a world.
    pub fn new(world: UgvWorld) -> Self {
        Self(Rc::new(RefCell::new(world)))
    }

    /// Runs `f` on the world. Borrows never overlap (one thread, no re-entry), so the fallback
    /// is never taken; it exists so that a bug cannot panic the loop.
    pub fn with<R>(&self, fallback: R, f: impl FnOnce(&mut UgvWorld) -> R) -> R {
        match self.0.try_borrow_mut() {
            Ok(mut w) => f(&mut w),
            Err(_) => fallback,
        }
    }

    /// The clock of this world.
    pub fn clock(&self) -> LockstepClock {
        LockstepClock(self.clone())
    }

    /// The drive base of this world.
    pub fn base(&self) -> SimBase {
        SimBase(self.clone())
    }
}

/// Simulated time: `sleep_until` steps the world to the deadline.
pub struct LockstepClock(LockstepWorld);

impl Clock for LockstepClock {
    fn now(&self) -> Nanos {
        self.0.with(0, |w| w.now())
    }

    fn sleep_until(&mut self, deadline: Nanos) {
        self.0.with((), |w| w.advance_to(deadline));
    }
}

/// The simulated drive base.
pub struct SimBase(LockstepWorld);

impl DriveBase for SimBase {
    type Error = ErrorKind;

    fn read_odometry(&mut self, now: Nanos) -> Reading<Odometry> {
        self.0.with(
            Reading::failed(Odometry::default(), ErrorKind::Busy, now),
            |w| w.read_odometry(),
        )
    }

    fn command(&mut self, cmd: VelocityCommand, _now: Nanos) -> Result<(), ErrorKind> {
        self.0.with(Err(ErrorKind::Busy), |w| {
            w.command(cmd);
            Ok(())
        })
    }
}
