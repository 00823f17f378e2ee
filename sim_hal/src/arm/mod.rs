//! The simulated arm: six CiA 402 joint drives ([`crate::can::SimDrive`] in CSP, with their
//! motor, gear and current-limit dynamics) and the Optoforce ([`sensor`]) on one simulated CAN
//! bus, a rigid-body chain (its own DH forward kinematics, written apart from the controller's)
//! and a plane of configurable stiffness the tool tip presses into, or any other
//! [`ContactModel`] (the table-top scene of [`crate::tabletop`]: [`ArmWorld::with_contact`]).
//!
//! [`ArmWorld::advance_to`] steps the bus and devices in 1 ms slices: after each the joint
//! angles give the tip, the tip's depth below the plane (or the model's contact) gives the
//! contact force F = K · depth · n (frictionless, no damping), and the force in the sensor frame drives the
//! sensor's next samples. The contact force does not load the joints (their gears are stiff
//! beside it: 5 N at 0.6 m is 3 N·m at a joint, 0.06 N·m at a 50:1 motor) — our simplification.
//! The controller reaches the bus through [`SimCanPort`]s, as it would SocketCAN sockets.

pub mod contact;
pub mod sensor;

use std::cell::RefCell;
use std::rc::Rc;

use hal::Clock;
use hal::Nanos;
use nalgebra::{Matrix3, Matrix4, Vector3};

use crate::can::bus::BusConfig;
use crate::can::network::{SharedCanNetwork, SimCanNetwork, SimCanPort};
use crate::can::{NodeHandle, SimDrive, SimDriveConfig};
pub use contact::{Contact, ContactModel};
pub use sensor::{SimOptoforce, SimSensorConfig};

/// The coupling step between the chain and the sensor, ns (the sensor's 1 kHz).
const COUPLING_NS: Nanos = 1_000_000;

/// One joint's DH row (standard convention), as the simulator's chain knows it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DhRow {
    /// a, m.
    pub a: f64,
    /// α, rad.
    pub alpha: f64,
    /// d, m.
    pub d: f64,
    /// Joint angle offset, rad.
    pub theta_offset: f64,
}

/// The plane: points p with (p − point)·normal < 0 are inside the surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surface {
    /// A point of the plane, base frame, m.
    pub point: [f64; 3],
    /// Outward unit normal.
    pub normal: [f64; 3],
    /// Stiffness, N/m.
    pub stiffness_npm: f64,
}

/// Set-up of the simulated arm.
#[derive(Debug, Clone)]
pub struct ArmSpec {
    /// The chain.
    pub dh: [DhRow; 6],
    /// Flange to tool tip along the flange's z, m.
    pub tool_z_m: f64,
    /// The six drives.
    pub drives: [SimDriveConfig; 6],
    /// The sensor.
    pub sensor: SimSensorConfig,
    /// The surface.
    pub surface: Surface,
    /// The bus.
    pub bus: BusConfig,
}

/// Ground truth of the arm and the contact.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ArmTruth {
    /// Time, ns.
    pub now_ns: Nanos,
    /// Joint output angles, rad.
    pub q: [f64; 6],
    /// Tool tip, base frame, m.
    pub tip: [f64; 3],
    /// Contact force on the tool, base frame, N.
    pub force_n: [f64; 3],
    /// Depth of the tip below the surface, m (0 out of contact).
    pub depth_m: f64,
    /// The contact's point on the undeformed surface, base frame, m (a contact model's only;
    /// `None` with the plane of [`ArmWorld::new`] or out of contact).
    pub contact_point: Option<[f64; 3]>,
    /// The foam slab under the tip, if the contact model's contact is with a foam.
    pub foam: Option<usize>,
}

/// The simulated arm world.
pub struct ArmWorld {
    net: SharedCanNetwork,
    spec: ArmSpec,
    drives: [NodeHandle; 6],
    sensor: NodeHandle,
    now: Nanos,
    truth: ArmTruth,
    contact: Option<Rc<dyn ContactModel>>,
}

fn dh_matrix(r: &DhRow, q: f64) -> Matrix4<f64> {
    let (st, ct) = (q + r.theta_offset).sin_cos();
    let (sa, ca) = r.alpha.sin_cos();
    Matrix4::new(
        ct,
        -st * ca,
        st * sa,
        r.a * ct, //
        st,
        ct * ca,
        -ct * sa,
        r.a * st, //
        0.0,
        sa,
        ca,
        r.d, //
        0.0,
        0.0,
        0.0,
        1.0,
    )
}

impl ArmWorld {
    /// Builds the bus, the drives and the sensor (set-up); the tip touches `spec.surface`.
    pub fn new(spec: ArmSpec) -> Result<Self, String> {
        Self::build(spec, None)
    }

    /// As [`ArmWorld::new`], but the tip touches `model` (a scene) instead of `spec.surface`
    /// (which [`ArmWorld::surface`] still returns, unused by the contact).
    pub fn with_contact(spec: ArmSpec, model: Rc<dyn ContactModel>) -> Result<Self, String> {
        Self::build(spec, Some(model))
    }

    fn build(spec: ArmSpec, contact: Option<Rc<dyn ContactModel>>) -> Result<Self, String> {
        let mut net = SimCanNetwork::new(spec.bus);
        let mut drives = [NodeHandle(0); 6];
        for (h, d) in drives.iter_mut().zip(&spec.drives) {
            let drive = SimDrive::new(d.clone()).map_err(|e| format!("joint {}: {e:?}", d.node))?;
            *h = net.add_device(Box::new(drive));
        }
        let sensor = net.add_device(Box::new(SimOptoforce::new(spec.sensor)));
        let mut w = Self {
            net: SharedCanNetwork::new(net),
            spec,
            drives,
            sensor,
            now: 0,
            truth: ArmTruth::default(),
            contact,
        };
        w.couple();
        Ok(w)
    }

    /// A port on the bus for a controller-side driver (set-up).
    pub fn port(&self) -> SimCanPort {
        self.net.port()
    }

    /// The network (fault injection: `bus.faults`, a drive's freeze).
    pub fn network(&self) -> &SharedCanNetwork {
        &self.net
    }

    /// Ground truth at the last step.
    pub fn truth(&self) -> &ArmTruth {
        &self.truth
    }

    /// The current time.
    pub fn now(&self) -> Nanos {
        self.now
    }

    /// The true surface.
    pub fn surface(&self) -> &Surface {
        &self.spec.surface
    }

    /// Freezes joint `k`'s firmware (heartbeat loss) or thaws it.
    pub fn set_joint_frozen(&mut self, k: usize, frozen: bool) {
        let h = self.drives[k.min(5)];
        self.net.with((), |n| {
            if let Some(d) = n.device_mut::<SimDrive>(h) {
                d.set_frozen(frozen);
            }
        });
    }

    /// Silences the sensor or lets it speak.
    pub fn set_sensor_silent(&mut self, silent: bool) {
        let h = self.sensor;
        self.net.with((), |n| {
            if let Some(s) = n.device_mut::<SimOptoforce>(h) {
                s.set_silent(silent);
            }
        });
    }

    /// Probability that a frame on the bus is destroyed (error frame, retransmission).
    pub fn set_corrupt_probability(&mut self, p: f64) {
        self.net.with((), |n| n.bus.faults.corrupt_probability = p);
    }

    /// The bus's mean load so far and its frame latency p99, ns.
    pub fn bus_figures(&self) -> (f64, Option<Nanos>) {
        self.net.with((0.0, None), |n| {
            let now = n.bus.now();
            (
                n.bus.stats().mean_load(now),
                n.bus.stats().latency_percentile(0.99),
            )
        })
    }

    /// Forward kinematics of the simulator's chain: tool rotation and tip.
    pub fn tool_pose(&self, q: &[f64; 6]) -> (Matrix3<f64>, Vector3<f64>) {
        let mut t = Matrix4::identity();
        for (r, qk) in self.spec.dh.iter().zip(q) {
            t *= dh_matrix(r, *qk);
        }
        t *= Matrix4::new_translation(&Vector3::new(0.0, 0.0, self.spec.tool_z_m));
        (
            t.fixed_view::<3, 3>(0, 0).into_owned(),
            t.fixed_view::<3, 1>(0, 3).into_owned(),
        )
    }

    fn couple(&mut self) {
        let drives = self.drives;
        let q: [f64; 6] = self.net.with([0.0; 6], |n| {
            core::array::from_fn(|k| {
                n.device_mut::<SimDrive>(drives[k])
                    .map_or(0.0, |d| d.output_rad())
            })
        });
        let (r, tip) = self.tool_pose(&q);
        let (f_world, depth, contact_point, foam) = match &self.contact {
            None => {
                // The plane of `new`, computed as it always was.
                let s = &self.spec.surface;
                let nrm = Vector3::from(s.normal);
                let depth = (-(tip - Vector3::from(s.point)).dot(&nrm)).max(0.0);
                (nrm * (s.stiffness_npm * depth), depth, None, None)
            }
            Some(m) => match m.contact([tip.x, tip.y, tip.z]) {
                Some(c) => (Vector3::from(c.force_n()), c.depth_m, Some(c.point), c.foam),
                None => (Vector3::zeros(), 0.0, None, None),
            },
        };
        let f_tool = r.transpose() * f_world;
        let h = self.sensor;
        self.net.with((), |n| {
            if let Some(sensor) = n.device_mut::<SimOptoforce>(h) {
                sensor.set_force([f_tool.x, f_tool.y, f_tool.z]);
            }
        });
        self.truth = ArmTruth {
            now_ns: self.now,
            q,
            tip: [tip.x, tip.y, tip.z],
            force_n: [f_world.x, f_world.y, f_world.z],
            depth_m: depth,
            contact_point,
            foam,
        };
    }

    /// Advances everything to `t`.
    pub fn advance_to(&mut self, t: Nanos) {
        while self.now < t {
            let next = ((self.now / COUPLING_NS) + 1) * COUPLING_NS;
            let next = next.min(t);
            self.net.step_to(next);
            self.now = next;
            self.couple();
        }
    }
}

/// The arm world shared by the clock, the mission and (through its ports) the drivers.
#[derive(Clone)]
pub struct ArmLockstep(Rc<RefCell<ArmWorld>>);

impl ArmLockstep {
    /// Shares `w`.
    pub fn new(w: ArmWorld) -> Self {
        Self(Rc::new(RefCell::new(w)))
    }

    /// Runs `f` on the world; `fallback` if it is borrowed (never, on one thread).
    pub fn with<R>(&self, fallback: R, f: impl FnOnce(&mut ArmWorld) -> R) -> R {
        match self.0.try_borrow_mut() {
            Ok(mut w) => f(&mut w),
            Err(_) => fallback,
        }
    }

    /// The controller's clock.
    pub fn clock(&self) -> ArmClock {
        ArmClock(self.clone())
    }
}

/// Simulated time: `sleep_until` steps the arm world to the deadline.
pub struct ArmClock(ArmLockstep);

impl Clock for ArmClock {
    fn now(&self) -> Nanos {
        self.0.with(0, |w| w.now())
    }

    fn sleep_until(&mut self, deadline: Nanos) {
        self.0.with((), |w| w.advance_to(deadline));
    }
}
