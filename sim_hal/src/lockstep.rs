//! Lock-step backend: the world lives in the controller's process and advances exactly to each
//! deadline the controller sleeps until, so runs are deterministic and faster than real time.

use std::cell::RefCell;
use std::rc::Rc;

use hal::base::{DriveBase, Odometry, VelocityCommand};
use hal::wifi::{AdapterPlacement, WifiAdapters, WifiReadings};
use hal::{Clock, ErrorKind, Nanos, Reading};
use sim_radio::SimWifi;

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

    /// The WiFi adapters of this world: `wifi` (from `SimWifi::from_mission`) carried by the
    /// simulated robot, or none at all when the mission has no radio world.
    pub fn wifi(&self, wifi: Option<SimWifi>) -> LockstepWifi {
        LockstepWifi {
            world: self.clone(),
            wifi,
        }
    }
}

/// Simulated WiFi adapters in lock-step: before every read they take the robot's true pose
/// from the world, so each sample is taken where the robot really is. Without a radio world
/// the set has no adapters.
pub struct LockstepWifi {
    world: LockstepWorld,
    wifi: Option<SimWifi>,
}

impl LockstepWifi {
    /// The simulated adapters and their radio world (ground truth for metrics), if any.
    pub fn sim(&self) -> Option<&SimWifi> {
        self.wifi.as_ref()
    }

    /// The same, to inject faults between cycles.
    pub fn sim_mut(&mut self) -> Option<&mut SimWifi> {
        self.wifi.as_mut()
    }
}

impl hal::Device for LockstepWifi {
    type Error = ErrorKind;

    fn safe_state(&mut self, _now: Nanos) -> Result<(), ErrorKind> {
        Ok(())
    }
}

impl WifiAdapters for LockstepWifi {
    fn adapter_count(&self) -> usize {
        self.wifi.as_ref().map_or(0, |w| w.adapter_count())
    }

    fn placement(&self, index: usize) -> AdapterPlacement {
        self.wifi
            .as_ref()
            .map_or(AdapterPlacement::Centre, |w| w.placement(index))
    }

    fn read_all(&mut self, now: Nanos, out: &mut WifiReadings) {
        let Some(wifi) = self.wifi.as_mut() else {
            out.count = 0;
            return;
        };
        if let Some(t) = self.world.with(None, |w| Some(w.truth())) {
            wifi.set_pose(t.x_m, t.y_m, t.yaw_rad, now);
        }
        wifi.read_all(now, out);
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

impl hal::Device for SimBase {
    type Error = ErrorKind;

    /// Stopped: a zero command.
    fn safe_state(&mut self, now: Nanos) -> Result<(), ErrorKind> {
        self.command(VelocityCommand::STOP, now)
    }
}

impl DriveBase for SimBase {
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
