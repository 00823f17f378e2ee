//! The aerial-picking world in lock-step: the stepped autopilot ([`SteppedAutopilot`]), the EPM
//! pulse-driver board ([`SimEpmBoard`]) under the vehicle, the objects on the ground or on a
//! moving platform, and the drop zone. The real drivers reach it as they reach hardware: MAVLink 2
//! over UDP on loopback, the board's protocol over its simulated serial line.
//!
//! What joins them is the gripper's contact: when the board's magnet turns on (its true state,
//! [`SimEpmBoard::truth`]) with the gripper's legs on an object, the autopilot's gripper holds it
//! at that offset ([`gripper`](super::gripper), table III's limits); when the magnet turns off
//! the object drops, into the drop zone or beside it. An object lost in flight falls to the
//! ground under the vehicle, where it can be picked again. The controller never sees any of
//! this: it has its camera, its autopilot's force estimate and the board's status.

use hal::Nanos;
use hal::clock::Clock;
use std::cell::RefCell;
use std::rc::Rc;

use epm_firmware::MagnetState;

use super::gripper::GripObject;
use super::{SimAutopilotConfig, SteppedAutopilot};
use crate::down_camera::{DownCamera, DownCameraConfig, Platform, Scene, SceneObject};
use crate::epm::{SimBoardConfig, SimEpmBoard, SimEpmLink};
use hal::camera::{Camera, FrameInfo};
use hal::team::{PeerLink, PeerState};
use hal::{ErrorKind, Reading};

/// One object of the world.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldObject {
    /// Its grip physics (mass, border, table III's offset limit).
    pub grip: GripObject,
    /// What the camera sees: colour, shape, yaw, and where it starts (x, y; z is replaced by
    /// the surface it lies on).
    pub look: SceneObject,
    /// It starts on the platform.
    pub on_platform: bool,
}

impl WorldObject {
    /// Height of its top above what it lies on, m.
    pub fn height_m(&self) -> f64 {
        self.look.top_height_m() - self.look.centre_m[2]
    }
}

/// The down camera of the world: what it renders and how often.
#[derive(Debug, Clone)]
pub struct WorldCamera {
    /// The renderer's settings (intrinsics, mount, noise).
    pub config: DownCameraConfig,
    /// Frame rate, Hz (§V-D: 20 Hz).
    pub rate_hz: f64,
    /// The renderer's noise seed.
    pub seed: u64,
}

/// A platform moving at a constant velocity (a cart, or a UGV's top).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MovingPlatform {
    /// Centre of its top at time 0, m ENU.
    pub centre_m: [f64; 3],
    /// Size of its top, m.
    pub size_m: [f64; 2],
    /// Velocity, m/s ENU (horizontal).
    pub velocity_mps: [f64; 2],
}

impl MovingPlatform {
    /// The centre of its top at `t_s`.
    pub fn centre_at(&self, t_s: f64) -> [f64; 3] {
        [
            self.centre_m[0] + self.velocity_mps[0] * t_s,
            self.centre_m[1] + self.velocity_mps[1] * t_s,
            self.centre_m[2],
        ]
    }
}

/// The carrier's messages over the team link (a UGV telling where it is): sent at `rate_hz`,
/// received `latency_s` later, its position off by its own localisation error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeerLinkModel {
    /// Messages per second.
    pub rate_hz: f64,
    /// From measurement to reception, s.
    pub latency_s: f64,
    /// The carrier's localisation error, m (1 σ per axis, horizontal).
    pub position_sigma_m: f64,
    /// The carrier's velocity error, m/s (1 σ per axis).
    pub velocity_sigma_mps: f64,
    /// Noise seed.
    pub seed: u64,
}

/// Where deliveries count.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DropZone {
    /// Centre, m ENU (ground).
    pub centre_m: [f64; 2],
    /// Radius of the container, m.
    pub radius_m: f64,
}

/// The world's settings.
#[derive(Debug, Clone)]
pub struct MavWorldConfig {
    /// The autopilot and vehicle.
    pub autopilot: SimAutopilotConfig,
    /// The EPM board.
    pub epm: SimBoardConfig,
    /// The objects.
    pub objects: Vec<WorldObject>,
    /// The moving platform, if any.
    pub platform: Option<MovingPlatform>,
    /// The drop zone.
    pub drop_zone: DropZone,
    /// From the vehicle's base down to the gripper's legs, m (ours: 0.15 m, the gripper
    /// extended below the feet, §III-B).
    pub gripper_reach_m: f64,
    /// How far above an object's top the legs may be and still touch it when the magnet turns
    /// on, m (ours: 2 cm, the passive compliance of the legs).
    pub contact_above_m: f64,
    /// How far below (the vehicle pressing down), m (ours: 8 cm).
    pub contact_below_m: f64,
    /// The down camera.
    pub camera: WorldCamera,
    /// The carrier's team link, if the world has a carrier (the platform) that talks.
    pub peer_link: Option<PeerLinkModel>,
}

/// Where an object is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Place {
    /// On the ground, top at this position.
    Ground([f64; 3]),
    /// On the platform, at this offset from its top's centre.
    Platform([f64; 2]),
    /// Held by the gripper, this far from its centre of gravity (m, horizontal, in the world).
    Held([f64; 2]),
    /// Dropped into the drop zone.
    Delivered,
}

/// One object's truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectTruth {
    /// Where it is.
    pub place: Place,
    /// Its top's centre of gravity now, m ENU.
    pub position_m: [f64; 3],
}

/// What happened, for the figures (the controller never sees it).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PickEvents {
    /// Magnet switched on: (time s, the object gripped and the grip's offset, if any).
    pub grips: Vec<(f64, Option<(usize, f64)>)>,
    /// Objects released: (time s, object, into the drop zone).
    pub releases: Vec<(f64, usize, bool)>,
    /// Objects lost in flight: (time s, object).
    pub losses: Vec<(f64, usize)>,
}

/// The picking world.
pub struct MavWorld {
    config: MavWorldConfig,
    ap: SteppedAutopilot,
    board: SimEpmBoard,
    link: Option<SimEpmLink>,
    objects: Vec<ObjectTruth>,
    magnet: MagnetState,
    held: Option<usize>,
    losses_seen: usize,
    events: PickEvents,
    camera: DownCamera,
    scene: Scene,
    frame_period_ns: Nanos,
    next_frame_ns: Nanos,
    sequence: u32,
    last_frame: Option<(FrameInfo, Nanos)>,
    /// The newest team-link message: (its index, the reading).
    peer_last: Option<(u64, Reading<PeerState>)>,
}

impl std::fmt::Debug for MavWorld {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MavWorld")
            .field("t_s", &self.t_s())
            .field("objects", &self.objects)
            .finish()
    }
}

fn hypot2(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

impl MavWorld {
    /// The world at time 0: the vehicle on the ground, the board just powered up.
    pub fn new(config: MavWorldConfig) -> std::io::Result<Self> {
        let ap = SteppedAutopilot::bind(config.autopilot.clone())?;
        let (board, link) = SimEpmBoard::new(config.epm);
        let objects = config
            .objects
            .iter()
            .map(|o| {
                let (x, y, h) = (o.look.centre_m[0], o.look.centre_m[1], o.height_m());
                match (o.on_platform, config.platform) {
                    (true, Some(p)) => ObjectTruth {
                        place: Place::Platform([x - p.centre_m[0], y - p.centre_m[1]]),
                        position_m: [x, y, p.centre_m[2] + h],
                    },
                    _ => ObjectTruth {
                        place: Place::Ground([x, y, h]),
                        position_m: [x, y, h],
                    },
                }
            })
            .collect();
        let magnet = board.truth().magnet;
        let camera = DownCamera::new(config.camera.config, config.camera.seed);
        let scene = Scene {
            objects: config.objects.iter().map(|o| o.look).collect(),
            platform: None,
        };
        let frame_period_ns = (1e9 / config.camera.rate_hz.max(1.0)).round() as Nanos;
        Ok(Self {
            config,
            ap,
            board,
            link: Some(link),
            objects,
            magnet,
            held: None,
            losses_seen: 0,
            events: PickEvents::default(),
            camera,
            scene,
            frame_period_ns,
            next_frame_ns: 0,
            sequence: 0,
            last_frame: None,
            peer_last: None,
        })
    }

    /// The carrier's newest message heard at `now`: fresh when it arrived since the last call,
    /// stale otherwise; failed without a carrier or a link.
    pub fn peer_reading(&mut self, now: Nanos) -> Reading<PeerState> {
        let (Some(link), Some(p)) = (self.config.peer_link, self.config.platform) else {
            return Reading::failed(PeerState::default(), ErrorKind::Disconnected, now);
        };
        let t = now as f64 * 1e-9 - link.latency_s;
        if t < 0.0 {
            return Reading::failed(PeerState::default(), ErrorKind::Timeout, now);
        }
        let k = (t * link.rate_hz).floor() as u64;
        if let Some((last, r)) = self.peer_last
            && last == k
        {
            return Reading {
                status: hal::Status::Stale,
                ..r
            };
        }
        let sent_s = k as f64 / link.rate_hz;
        let mut g = crate::noise::Gaussian::new(link.seed ^ k.wrapping_mul(0x9e37_79b9_7f4a_7c15));
        let c = p.centre_at(sent_s);
        let state = PeerState {
            position_m: [
                c[0] + link.position_sigma_m * g.sample(),
                c[1] + link.position_sigma_m * g.sample(),
                c[2],
            ],
            velocity_mps: [
                p.velocity_mps[0] + link.velocity_sigma_mps * g.sample(),
                p.velocity_mps[1] + link.velocity_sigma_mps * g.sample(),
                0.0,
            ],
        };
        let r = Reading::fresh(state, (sent_s * 1e9) as Nanos);
        self.peer_last = Some((k, r));
        r
    }

    /// The camera's frame size, bytes.
    pub fn frame_len(&self) -> usize {
        self.camera.frame_len()
    }

    /// The newest frame at `now` into `buf`: rendered from the vehicle's true pose when one is
    /// due (every 1/rate), otherwise the last one's info as stale.
    pub fn capture_into(&mut self, now: Nanos, buf: &mut [u8]) -> Reading<FrameInfo> {
        if buf.len() < self.camera.frame_len() {
            return Reading::failed(FrameInfo::default(), ErrorKind::InvalidData, now);
        }
        if now < self.next_frame_ns {
            return match self.last_frame {
                Some((info, at)) => Reading {
                    value: info,
                    status: hal::Status::Stale,
                    stamp_ns: at,
                },
                None => Reading::failed(FrameInfo::default(), ErrorKind::Timeout, now),
            };
        }
        self.next_frame_ns = now + self.frame_period_ns;
        self.update_scene();
        let q = self.ap.quad();
        let (p, att) = (q.p, q.attitude());
        let mut info = self.camera.render(p, att, &self.scene, buf);
        self.sequence += 1;
        info.sequence = self.sequence;
        self.last_frame = Some((info, now));
        Reading::fresh(info, now)
    }

    /// The scene the camera renders: every object where it is now (a held one under the legs,
    /// a delivered one gone), the platform where it is.
    fn update_scene(&mut self) {
        let t = self.t_s();
        self.scene.platform = self.config.platform.map(|p| {
            let c = p.centre_at(t);
            Platform {
                centre_m: [c[0], c[1], 0.0],
                size_m: p.size_m,
                height_m: c[2],
            }
        });
        for (i, (look, truth)) in self.scene.objects.iter_mut().zip(&self.objects).enumerate() {
            let h = self
                .config
                .objects
                .get(i)
                .map_or(0.0, WorldObject::height_m);
            look.centre_m = match truth.place {
                // Far below the ground: out of every view.
                Place::Delivered => [truth.position_m[0], truth.position_m[1], -100.0],
                _ => [
                    truth.position_m[0],
                    truth.position_m[1],
                    truth.position_m[2] - h,
                ],
            };
        }
    }

    /// The EPM board's serial line, for the driver (once).
    pub fn take_epm_link(&mut self) -> Option<SimEpmLink> {
        self.link.take()
    }

    /// Where the autopilot listens.
    pub fn autopilot_addr(&self) -> std::net::SocketAddr {
        self.ap.addr()
    }

    /// Simulated time, ns.
    pub fn now(&self) -> Nanos {
        self.ap.now()
    }

    /// Simulated time, s.
    pub fn t_s(&self) -> f64 {
        self.ap.now() as f64 * 1e-9
    }

    /// The autopilot (its report, controls and vehicle).
    pub fn autopilot(&self) -> &SteppedAutopilot {
        &self.ap
    }

    /// The autopilot, to change its controls (gusts, silence) between steps.
    pub fn autopilot_mut(&mut self) -> &mut SteppedAutopilot {
        &mut self.ap
    }

    /// The EPM board (its truth, fault injection).
    pub fn board(&self) -> &SimEpmBoard {
        &self.board
    }

    /// The objects' truth.
    pub fn objects(&self) -> &[ObjectTruth] {
        &self.objects
    }

    /// The objects as configured.
    pub fn object_specs(&self) -> &[WorldObject] {
        &self.config.objects
    }

    /// The platform's top centre now, if there is one.
    pub fn platform_centre(&self) -> Option<[f64; 3]> {
        self.config.platform.map(|p| p.centre_at(self.t_s()))
    }

    /// The world's settings.
    pub fn config(&self) -> &MavWorldConfig {
        &self.config
    }

    /// What happened so far.
    pub fn events(&self) -> &PickEvents {
        &self.events
    }

    /// The gripper's legs, m ENU.
    pub fn gripper_tip(&self) -> [f64; 3] {
        let p = self.ap.quad().p;
        [p[0], p[1], p[2] - self.config.gripper_reach_m]
    }

    /// Runs the world up to `t` (ns), one physics step at a time.
    pub fn advance_to(&mut self, t: Nanos) {
        let step = self.ap.step_ns();
        while self.ap.now() + step / 2 <= t {
            let next = self.ap.now() + step;
            self.board.advance_to(next);
            self.on_magnet();
            self.move_objects(next as f64 * 1e-9);
            let supported = self.held.is_some_and(|i| {
                let rest = self.rest_height(i);
                self.gripper_tip()[2] <= rest + 0.01
            });
            self.ap.controls_mut().supported = supported;
            self.ap.tick();
            self.on_losses();
        }
    }

    /// The height of the top of object `i` where it lies (or lay, when held).
    fn rest_height(&self, i: usize) -> f64 {
        let h = self
            .config
            .objects
            .get(i)
            .map_or(0.0, WorldObject::height_m);
        let base = match (self.config.objects.get(i), self.config.platform) {
            (Some(o), Some(p)) if o.on_platform => p.centre_m[2],
            _ => 0.0,
        };
        base + h
    }

    fn on_magnet(&mut self) {
        let m = self.board.truth().magnet;
        if m == self.magnet {
            return;
        }
        self.magnet = m;
        let t = self.t_s();
        match m {
            MagnetState::On => {
                let tip = self.gripper_tip();
                let hit = self.touching(tip);
                log::debug!(
                    "magnet on at {t:.2} s: legs at {tip:?}, objects {:?}, hit {hit:?}",
                    self.objects
                        .iter()
                        .map(|o| o.position_m)
                        .collect::<Vec<_>>()
                );
                if let Some((i, offset)) = hit
                    && let Some(o) = self.config.objects.get(i)
                {
                    let r = offset[0].hypot(offset[1]);
                    self.ap.controls_mut().grip = Some((o.grip, r));
                    self.held = Some(i);
                    if let Some(obj) = self.objects.get_mut(i) {
                        obj.place = Place::Held(offset);
                    }
                }
                self.events
                    .grips
                    .push((t, hit.map(|(i, o)| (i, o[0].hypot(o[1])))));
            }
            MagnetState::Off | MagnetState::Unknown => {
                if let Some(i) = self.held.take() {
                    self.ap.controls_mut().release = true;
                    let tip = self.gripper_tip();
                    let z = &self.config.drop_zone;
                    let into = hypot2([tip[0], tip[1]], z.centre_m) <= z.radius_m;
                    self.drop(i, into);
                    self.events.releases.push((t, i, into));
                }
            }
        }
    }

    /// The object whose top the legs touch, and the grip's offset from its centre (object minus
    /// tip, m). The nearest when several do.
    fn touching(&self, tip: [f64; 3]) -> Option<(usize, [f64; 2])> {
        let (above, below) = (self.config.contact_above_m, self.config.contact_below_m);
        let mut best: Option<(usize, [f64; 2], f64)> = None;
        for (i, o) in self.objects.iter().enumerate() {
            if matches!(o.place, Place::Held(_) | Place::Delivered) {
                continue;
            }
            let Some(spec) = self.config.objects.get(i) else {
                continue;
            };
            let gap = tip[2] - o.position_m[2];
            if gap > above || gap < -below {
                continue;
            }
            let off = [o.position_m[0] - tip[0], o.position_m[1] - tip[1]];
            let r = off[0].hypot(off[1]);
            if r <= spec.grip.border_m && best.is_none_or(|b| r < b.2) {
                best = Some((i, off, r));
            }
        }
        best.map(|(i, off, _)| (i, off))
    }

    fn drop(&mut self, i: usize, into_zone: bool) {
        let tip = self.gripper_tip();
        let h = self
            .config
            .objects
            .get(i)
            .map_or(0.0, WorldObject::height_m);
        if let Some(o) = self.objects.get_mut(i) {
            if into_zone {
                o.place = Place::Delivered;
                o.position_m = [tip[0], tip[1], 0.0];
            } else {
                let Place::Held(off) = o.place else { return };
                let p = [tip[0] + off[0], tip[1] + off[1], h];
                o.place = Place::Ground(p);
                o.position_m = p;
            }
        }
    }

    fn on_losses(&mut self) {
        let n = self.ap.report().losses.len();
        if n == self.losses_seen {
            return;
        }
        self.losses_seen = n;
        if let Some(i) = self.held.take() {
            self.drop(i, false);
            self.events.losses.push((self.t_s(), i));
        }
    }

    fn move_objects(&mut self, t_s: f64) {
        let tip = self.gripper_tip();
        let platform = self.config.platform.map(|p| p.centre_at(t_s));
        for (i, o) in self.objects.iter_mut().enumerate() {
            let h = self
                .config
                .objects
                .get(i)
                .map_or(0.0, WorldObject::height_m);
            match o.place {
                Place::Platform(off) => {
                    if let Some(c) = platform {
                        o.position_m = [c[0] + off[0], c[1] + off[1], c[2] + h];
                    }
                }
                Place::Held(off) => {
                    o.position_m = [tip[0] + off[0], tip[1] + off[1], tip[2]];
                }
                Place::Ground(_) | Place::Delivered => {}
            }
        }
    }
}

/// The world shared by the clock and the devices of one lock-step run (one thread).
#[derive(Clone, Debug)]
pub struct MavLockstep(Rc<RefCell<MavWorld>>);

impl MavLockstep {
    /// Shares `w`.
    pub fn new(w: MavWorld) -> Self {
        Self(Rc::new(RefCell::new(w)))
    }

    /// Runs `f` on the world; `fallback` if it is borrowed (never, on one thread).
    pub fn with<R>(&self, fallback: R, f: impl FnOnce(&mut MavWorld) -> R) -> R {
        match self.0.try_borrow_mut() {
            Ok(mut w) => f(&mut w),
            Err(_) => fallback,
        }
    }

    /// The controller's clock.
    pub fn clock(&self) -> MavClock {
        MavClock(self.clone())
    }
}

/// Simulated time: `sleep_until` steps the world to the deadline.
pub struct MavClock(MavLockstep);

impl Clock for MavClock {
    fn now(&self) -> Nanos {
        self.0.with(0, |w| w.now())
    }

    fn sleep_until(&mut self, deadline: Nanos) {
        self.0.with((), |w| w.advance_to(deadline));
    }
}

/// The carrier's team link in the world, as a `hal` peer link.
#[derive(Debug, Clone)]
pub struct SimPeerLink(pub MavLockstep);

impl hal::Device for SimPeerLink {
    type Error = ErrorKind;

    fn safe_state(&mut self, _now: Nanos) -> Result<(), ErrorKind> {
        Ok(())
    }
}

impl PeerLink for SimPeerLink {
    fn read_peer(&mut self, now: Nanos) -> Reading<PeerState> {
        self.0.with(
            Reading::failed(PeerState::default(), ErrorKind::Busy, now),
            |w| w.peer_reading(now),
        )
    }
}

/// The world's down camera as a `hal` camera.
#[derive(Debug, Clone)]
pub struct SimDownCamera(pub MavLockstep);

impl hal::Device for SimDownCamera {
    type Error = ErrorKind;

    fn safe_state(&mut self, _now: Nanos) -> Result<(), ErrorKind> {
        Ok(())
    }
}

impl Camera for SimDownCamera {
    fn capture_into(&mut self, now: Nanos, buf: &mut [u8]) -> Reading<FrameInfo> {
        self.0.with(
            Reading::failed(FrameInfo::default(), ErrorKind::Busy, now),
            |w| w.capture_into(now, buf),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::down_camera::Shape;
    use crate::mav::gripper::FLAT_PLATE;
    use hal::camera::ObjectColour;

    fn world(on_platform: bool) -> MavWorld {
        let look = SceneObject {
            colour: ObjectColour::Red,
            shape: Shape::FlatPlate {
                side_m: 0.15,
                thickness_m: 0.004,
            },
            centre_m: [1.0, 2.0, 0.0],
            yaw_rad: 0.3,
        };
        let platform = on_platform.then_some(MovingPlatform {
            centre_m: [1.0, 2.0, 0.3],
            size_m: [0.8, 0.6],
            velocity_mps: [0.1, 0.0],
        });
        MavWorld::new(MavWorldConfig {
            autopilot: SimAutopilotConfig::default(),
            epm: SimBoardConfig::default(),
            objects: vec![WorldObject {
                grip: FLAT_PLATE,
                look,
                on_platform,
            }],
            platform,
            drop_zone: DropZone {
                centre_m: [4.0, 0.0],
                radius_m: 0.25,
            },
            gripper_reach_m: 0.15,
            contact_above_m: 0.02,
            contact_below_m: 0.08,
            camera: WorldCamera {
                config: DownCameraConfig::default(),
                rate_hz: 20.0,
                seed: 1,
            },
            peer_link: Some(PeerLinkModel {
                rate_hz: 5.0,
                latency_s: 0.2,
                position_sigma_m: 0.1,
                velocity_sigma_mps: 0.05,
                seed: 3,
            }),
        })
        .expect("loopback socket")
    }

    #[test]
    fn the_carrier_is_heard_late_noisy_and_at_its_rate() {
        let mut w = world(true);
        let s = 1_000_000_000;
        // Before the first message has arrived.
        assert!(!w.peer_reading(s / 10).is_fresh());
        let r = w.peer_reading(s);
        assert!(r.is_fresh());
        // Received at 1 s, sent 0.2 s earlier on the 5 Hz grid: at 0.8 s.
        assert_eq!(r.stamp_ns, 800_000_000);
        // The platform was at 1.0 + 0.1 · 0.8 in x.
        let (x, y) = (r.value.position_m[0], r.value.position_m[1]);
        assert!((x - 1.08).abs() < 0.5 && (y - 2.0).abs() < 0.5, "{x} {y}");
        // The same message again: stale.
        assert_eq!(w.peer_reading(s + 50_000_000).status, hal::Status::Stale);
        assert!(w.peer_reading(s + 200_000_000).is_fresh());
        // Without a carrier, nothing is heard.
        let mut w = world(false);
        assert!(matches!(
            w.peer_reading(s).status,
            hal::Status::Failed(ErrorKind::Disconnected)
        ));
    }

    #[test]
    fn the_legs_touch_an_object_within_its_border_and_the_contact_window() {
        let w = world(false);
        let top = w.objects()[0].position_m[2];
        assert!((top - 0.004).abs() < 1e-9, "{top}");
        let hit = w.touching([1.01, 2.0, top + 0.01]).expect("on it");
        assert_eq!(hit.0, 0);
        assert!((hit.1[0] + 0.01).abs() < 1e-9 && hit.1[1].abs() < 1e-9);
        assert!(
            w.touching([1.0, 2.0, top - 0.05]).is_some(),
            "pressing down"
        );
        assert!(w.touching([1.0, 2.0, top + 0.05]).is_none(), "above it");
        assert!(
            w.touching([1.0, 2.0, top - 0.1]).is_none(),
            "far below: not on it"
        );
        assert!(
            w.touching([1.0 + FLAT_PLATE.border_m + 0.005, 2.0, top])
                .is_none(),
            "beyond the border"
        );
    }

    #[test]
    fn a_release_over_the_zone_delivers_and_elsewhere_drops_it_under_the_legs() {
        let mut w = world(false);
        w.objects[0].place = Place::Held([0.02, 0.0]);
        w.drop(0, false);
        let tip = w.gripper_tip();
        let o = w.objects()[0];
        assert_eq!(o.place, Place::Ground(o.position_m));
        assert!((o.position_m[0] - (tip[0] + 0.02)).abs() < 1e-9);
        assert!((o.position_m[2] - 0.004).abs() < 1e-9, "back on the ground");
        w.objects[0].place = Place::Held([0.0, 0.0]);
        w.drop(0, true);
        assert_eq!(w.objects()[0].place, Place::Delivered);
        let d = w.objects()[0].position_m;
        // Legs right on it, in the contact window: still not picked again.
        assert!(w.touching([d[0], d[1], d[2] + 0.01]).is_none());
    }

    #[test]
    fn an_object_on_the_platform_rides_with_it() {
        let mut w = world(true);
        let p0 = w.objects()[0].position_m;
        assert!(
            (p0[2] - 0.304).abs() < 1e-9,
            "on the platform's top: {p0:?}"
        );
        w.move_objects(10.0);
        let p1 = w.objects()[0].position_m;
        assert!((p1[0] - p0[0] - 1.0).abs() < 1e-9 && (p1[1] - p0[1]).abs() < 1e-9);
        let c = w.config().platform.expect("platform").centre_at(10.0);
        assert!((c[0] - 2.0).abs() < 1e-9);
        assert!((w.rest_height(0) - 0.304).abs() < 1e-9);
    }
}
