//! The simulator as a backend: the devices of a robot file's graph made of `sim_hal`'s world.
//!
//! - A UGV world (`drive_base`, `wifi`): the lock-step world of `sim_hal::lockstep`, with the
//!   mission's simulated WiFi adapters (none without a `[radio]` section). The adapters are
//!   shared with the mission, which reads their ground truth between cycles and keeps them
//!   across the graphs of a run's phases.
//!   A robot with a CANopen drive base (`devices.canopen`) gets the real tracked-base driver on
//!   the world's simulated bus, brought up to operation enabled at start-up.
//! - A team of point robots (`point_robot`, `setpoint_feed`): `sim_hal::points`, and the
//!   trajectory thread fed by the formation planner over iceoryx2.

use std::cell::{RefCell, RefMut};
use std::rc::Rc;

use drivers::tracks::{TrackedBase, TrackedBaseConfig};
use hal::base::Odometry;
use hal::wifi::{AdapterPlacement, WifiAdapters, WifiReadings};
use hal::{Device, ErrorKind, Nanos};
use runtime::assemble::{DeviceFactory, unknown_device};
use runtime::hardware::{
    DRIVE_BASE, DriveBaseEndpoint, POINT_ROBOT, PointRobotEndpoint, WIFI, WifiEndpoint,
};
use runtime::ipc_ports::IpcSetup;
use runtime::{Endpoint, GraphError, PortBinder};
use settings::graph::{DeviceSpec, GraphSpec};
use sim_hal::can::SimCanPort;
use sim_hal::points::PointsLockstep;
use sim_hal::{LockstepWifi, LockstepWorld};
use tasks::formation::{FeedConfig, SetpointFeed};

use crate::tracks_endpoint::TrackedBaseEndpoint;

/// The device kind of the formation's setpoint feed.
pub const SETPOINT_FEED: &str = "setpoint_feed";

/// Simulated WiFi adapters shared between the loop and the mission.
#[derive(Clone)]
pub struct SharedWifi(Rc<RefCell<LockstepWifi>>);

impl SharedWifi {
    /// Shares `wifi`.
    pub fn new(wifi: LockstepWifi) -> Self {
        Self(Rc::new(RefCell::new(wifi)))
    }

    /// The adapters, between cycles (ground truth, fault injection). `None` only while a cycle
    /// reads them, which code between cycles never sees.
    pub fn get(&self) -> Option<RefMut<'_, LockstepWifi>> {
        self.0.try_borrow_mut().ok()
    }
}

impl Device for SharedWifi {
    type Error = ErrorKind;

    fn safe_state(&mut self, _now: Nanos) -> Result<(), ErrorKind> {
        Ok(())
    }
}

impl WifiAdapters for SharedWifi {
    fn adapter_count(&self) -> usize {
        self.0.try_borrow().map_or(0, |w| w.adapter_count())
    }

    fn placement(&self, index: usize) -> AdapterPlacement {
        self.0
            .try_borrow()
            .map_or(AdapterPlacement::Centre, |w| w.placement(index))
    }

    fn read_all(&mut self, now: Nanos, out: &mut WifiReadings) {
        match self.0.try_borrow_mut() {
            Ok(mut w) => w.read_all(now, out),
            Err(_) => out.count = 0,
        }
    }
}

/// The devices of a simulated UGV.
pub struct UgvDevices {
    /// The world.
    pub world: LockstepWorld,
    /// Its WiFi adapters.
    pub wifi: SharedWifi,
    /// The CANopen tracked base's set-up and its odometry's start, for a robot with one: the
    /// drive base is then the real driver on the world's simulated bus.
    pub tracks: Option<(TrackedBaseConfig, Odometry)>,
}

/// The tracked base over the world's simulated bus, as the graph's drive base.
pub type SimTrackedBase = TrackedBase<SimCanPort>;

/// How long the simulated drives may take to reach operation enabled (start-up), ns: ten
/// times what a bring-up takes (~0.2 s: boot, 26 SDO round trips, the enable sequence).
const BRING_UP_TIMEOUT_NS: Nanos = 2_000_000_000;

impl UgvDevices {
    fn tracked_base(
        &mut self,
        spec: &DeviceSpec,
        cfg: TrackedBaseConfig,
        start: Odometry,
    ) -> Result<SimTrackedBase, GraphError> {
        let err = |reason: String| GraphError {
            key: format!("{}.kind", GraphSpec::device_key(&spec.name)),
            reason,
        };
        let port = self
            .world
            .with(None, |w| w.tracks_mut().map(|t| t.port()))
            .ok_or_else(|| err("the world has no simulated tracks".into()))?;
        let mut base = TrackedBase::new(cfg, port, start);
        base.bring_up(&mut self.world.clock(), BRING_UP_TIMEOUT_NS)
            .map_err(|e| err(format!("devices.canopen: {e}")))?;
        Ok(base)
    }
}

impl DeviceFactory for UgvDevices {
    fn device(
        &mut self,
        spec: &DeviceSpec,
        ports: &mut PortBinder<'_>,
    ) -> Result<Box<dyn Endpoint>, GraphError> {
        match spec.kind.as_str() {
            DRIVE_BASE => match self.tracks {
                Some((cfg, start)) => {
                    let base = self.tracked_base(spec, cfg, start)?;
                    TrackedBaseEndpoint::bind(base, ports)
                }
                None => DriveBaseEndpoint::bind(self.world.base(), ports),
            },
            WIFI => WifiEndpoint::bind(self.wifi.clone(), ports),
            _ => Err(unknown_device(spec, "simulated UGV", &[DRIVE_BASE, WIFI])),
        }
    }
}

/// The devices of a simulated team of point robots and its trajectory thread.
pub struct TeamDevices {
    /// The world.
    pub world: PointsLockstep,
    /// The trajectory thread's configuration.
    pub feed: FeedConfig,
    /// Where its plans come from.
    pub ipc: IpcSetup,
}

impl DeviceFactory for TeamDevices {
    fn device(
        &mut self,
        spec: &DeviceSpec,
        ports: &mut PortBinder<'_>,
    ) -> Result<Box<dyn Endpoint>, GraphError> {
        match spec.kind.as_str() {
            POINT_ROBOT => {
                let key = format!("{}.config.index", GraphSpec::device_key(&spec.name));
                let robots = self.world.with(0, |w| w.robots());
                let index = spec
                    .config
                    .get("index")
                    .and_then(toml::Value::as_integer)
                    .filter(|i| (0..robots as i64).contains(i))
                    .ok_or_else(|| GraphError {
                        key,
                        reason: format!(
                            "must be a robot index from 0 to {}",
                            robots.saturating_sub(1)
                        ),
                    })?;
                PointRobotEndpoint::bind(self.world.robot(index as usize), ports)
            }
            SETPOINT_FEED => Ok(Box::new(SetpointFeed::bind(
                self.feed.clone(),
                tasks::formation::feed::ipc_plans(self.ipc.clone()),
                ports,
            )?)),
            _ => Err(unknown_device(
                spec,
                "simulated team",
                &[POINT_ROBOT, SETPOINT_FEED],
            )),
        }
    }
}
