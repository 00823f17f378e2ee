//! `mav_pick`: fig. 4's state machine for picking an object and delivering it (§IV-B, §IV-C).
//!
//! Inputs: `mav` (the autopilot's state), `epm` (the gripper's status), `sightings` (the down
//! camera's detections). Outputs: `setpoint` and `request` for the MAV, `epm` (pulse requests),
//! `status` ([`PickStatus`]).
//!
//! Heights are of the gripper's legs above the plane the objects lie on (`surface_height_m`,
//! known from the set-up, as the reference's ground): h to servo, h_hover to check, contact to
//! grip. An object's position comes from each sighting by eqs. 1-3 (`vision::localise`) with the
//! MAV's height above the object's top. Without tracking, as the reference: the target is the
//! closest object confirmed over three frames, the final descent uses the velocity of the last
//! two sightings. With tracking (beyond the reference): a constant-velocity Kalman filter of the
//! target, its prediction between frames and its velocity fed forward to the setpoint.

use hal::Reading;
use hal::camera::CameraMount;
use hal::epm::grip::{Grip, GripConfig, GripDetector};
use hal::epm::{EpmCommand, EpmRequest, EpmState, EpmStatus};
use hal::mav::{MavAction, MavMode, MavRequest, MavSetpoint, MavState};
use hal::team::PeerState;
use runtime::task::read_section;
use runtime::{
    BuildContext, ConfigIssue, Context, Fault, GraphError, Input, Io, Output, PortBinder, Task,
};
use serde::{Deserialize, Serialize};
use vision::localise::relative_position;
use vision::track::{ObjectTracker, TrackerConfig};

use super::pid::{Pid, PidConfig};
use super::{PickPhase, PickStatus, Sightings};

/// The task's settings (the robot file's `graph.tasks.<pick>.config`; the drop zone is the
/// mission's first goal).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PickConfig {
    /// h: the legs' height above the object to servo at, m (ours: 1.0 m, where the 640 × 480
    /// camera sees a 15 cm plate over the area filter's floor, see `vision::detect`).
    pub height_m: f64,
    /// h_hover, m (ours: 0.5 m).
    pub hover_height_m: f64,
    /// ε: radius in x, y (and the sphere at h_hover), m (ours: 4 cm, inside table III's 30 mm
    /// cut-off for the heavy plate plus the legs' compliance).
    pub epsilon_m: f64,
    /// t_thresh: how long within ε before descending, s (ours: 1 s).
    pub t_thresh_s: f64,
    /// Frames in a row an object must be seen before it is a target (§IV-B: 3).
    pub confirm_frames: u32,
    /// Final descent's speed, m/s (ours).
    pub descent_speed_mps: f64,
    /// Ascent's speed with the object, m/s (ours: slow enough that the lift's acceleration
    /// stays far below table III's 0.8 g).
    pub ascent_speed_mps: f64,
    /// How far below the object's top the descent aims, m (ours: the legs' compliance).
    pub press_m: f64,
    /// Height of the objects' top above the plane they lie on, m (ours: a thin plate).
    pub object_height_m: f64,
    /// Height of the plane the objects lie on, m ENU (the ground, or a platform's known top).
    pub surface_height_m: f64,
    /// From the MAV's base down to the gripper's legs, m.
    pub gripper_reach_m: f64,
    /// Legs' height above the ground while carrying, m.
    pub transport_height_m: f64,
    /// Hover over the drop zone before releasing, s (§IV-C: "a short hover").
    pub drop_hover_s: f64,
    /// Within this of the drop zone's centre to release, m.
    pub drop_tolerance_m: f64,
    /// Sight lost after this long without a sighting of the target, s.
    pub lost_sight_s: f64,
    /// Search this long at one height before climbing for a wider view, s.
    pub search_s: f64,
    /// Climb this much for each wider view, m; up to `search_max_height_m`.
    pub search_climb_m: f64,
    /// Highest search height of the legs above the plane, m.
    pub search_max_height_m: f64,
    /// Pick-ups tried before giving up.
    pub max_attempts: u32,
    /// A carrier's message older than this is not used, s (ours: five messages at 5 Hz).
    pub carrier_max_age_s: f64,
    /// The MAV's state may be stale this long before the pick gives up, s (ours: 1 s, the
    /// driver's heartbeat timeout; a telemetry gap of a few hundred ms on a serial link or a
    /// busy computer is not a lost MAV). Meanwhile the last setpoint stands.
    pub mav_stale_s: f64,
    /// A sighting farther than this from the target is another object, m.
    pub association_m: f64,
    /// The detections' standard deviation for the tracker, m per metre of height.
    pub measurement_sigma_per_m: f64,
    /// Track the object (Kalman filter, velocity feed-forward); false: the reference's
    /// frame-to-frame detection.
    pub tracking: bool,
    /// The tracker.
    pub tracker: TrackerConfig,
    /// The x, y controller.
    pub pid: PidConfig,
    /// The grip check (eq. 5).
    pub grip: GripConfig,
    /// The camera's mount (eq. 1's ᴹR_c, eq. 3's ᴹt_m,c), calibrated.
    pub mount: CameraMount,
    /// Drop zone, m ENU (the mission's first goal).
    pub drop_zone_m: [f64; 2],
}

impl Default for PickConfig {
    fn default() -> Self {
        Self {
            height_m: 1.0,
            hover_height_m: 0.5,
            epsilon_m: 0.04,
            t_thresh_s: 1.0,
            confirm_frames: 3,
            descent_speed_mps: 0.4,
            ascent_speed_mps: 0.5,
            press_m: 0.03,
            object_height_m: 0.01,
            surface_height_m: 0.0,
            gripper_reach_m: 0.15,
            transport_height_m: 1.5,
            drop_hover_s: 1.0,
            drop_tolerance_m: 0.15,
            lost_sight_s: 1.0,
            search_s: 3.0,
            search_climb_m: 0.5,
            search_max_height_m: 2.0,
            max_attempts: 6,
            mav_stale_s: 1.0,
            carrier_max_age_s: 1.0,
            association_m: 0.3,
            measurement_sigma_per_m: 0.01,
            tracking: true,
            tracker: TrackerConfig::default(),
            pid: PidConfig::default(),
            grip: GripConfig::default(),
            mount: CameraMount::default(),
            drop_zone_m: [0.0; 2],
        }
    }
}

/// The pick task.
pub struct MavPick {
    c: PickConfig,
    mav: Input<Reading<MavState>>,
    epm: Input<Reading<EpmStatus>>,
    sightings: Input<Sightings>,
    /// The carrier's state over the team link (optional input `carrier`).
    carrier: Option<Input<Reading<PeerState>>>,
    /// Where the carrier is now, predicted from its last message, while it is recent.
    carrier_xy: Option<[f64; 2]>,
    setpoint_out: Output<MavSetpoint>,
    request_out: Output<MavRequest>,
    epm_out: Output<EpmRequest>,
    status_out: Output<PickStatus>,
    status: PickStatus,
    setpoint: MavSetpoint,
    request: MavRequest,
    epm_request: EpmRequest,
    phase_since_ns: u64,
    engaged_at_ns: Option<u64>,
    /// Since when the MAV's state has not been fresh.
    mav_stale_since_ns: Option<u64>,
    pid: Pid,
    tracker: ObjectTracker,
    grip: GripDetector,
    last_frame: u32,
    /// The target's last measured position and when, (x, y, ns).
    last_fix: Option<([f64; 2], u64)>,
    /// The one before (the velocity without tracking).
    prev_fix: Option<([f64; 2], u64)>,
    confirmed: u32,
    within_since_ns: Option<u64>,
    search_height_m: f64,
    descent_z: f64,
    descent_velocity: [f64; 2],
    descent_xy: [f64; 2],
    loss_xy: [f64; 2],
    last_tick_ns: Option<u64>,
    /// The servo's error, low-passed, m.
    error_lp_m: f64,
    /// News of this step, logged as events after it (a log call would allocate).
    notes: heapless::Vec<(&'static str, f64), 4>,
}

const S: f64 = 1e-9;

impl Task for MavPick {
    const KIND: &'static str = "mav_pick";
    type Config = PickConfig;

    fn configure(section: &toml::Table, ctx: &BuildContext<'_>) -> Result<PickConfig, ConfigIssue> {
        let mut c: PickConfig = read_section(section)?;
        let goal = ctx.goals.first().ok_or_else(|| {
            ConfigIssue::new("", "mav_pick needs the mission's first goal: the drop zone")
        })?;
        c.drop_zone_m = [goal.x, goal.y];
        if let Some(cam) = &ctx.robot.camera {
            c.mount = cam.mount;
        }
        if let Some(p) = ctx
            .mission
            .and_then(|m| m.mav_pick.as_ref())
            .and_then(|m| m.platform)
        {
            // The platform's top is the plane the object lies on (known, as the ground is).
            c.surface_height_m = p.height_m;
        }
        c.drop_tolerance_m = c.drop_tolerance_m.min(goal.tolerance_m);
        let positive = [
            ("height_m", c.height_m),
            ("hover_height_m", c.hover_height_m),
            ("epsilon_m", c.epsilon_m),
            ("descent_speed_mps", c.descent_speed_mps),
            ("ascent_speed_mps", c.ascent_speed_mps),
            ("gripper_reach_m", c.gripper_reach_m),
            ("lost_sight_s", c.lost_sight_s),
            ("mav_stale_s", c.mav_stale_s),
            ("carrier_max_age_s", c.carrier_max_age_s),
            ("search_s", c.search_s),
            ("association_m", c.association_m),
            ("measurement_sigma_per_m", c.measurement_sigma_per_m),
        ];
        for (k, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(ConfigIssue::new(k, format!("must be positive, got {v}")));
            }
        }
        if c.hover_height_m >= c.height_m {
            return Err(ConfigIssue::new(
                "hover_height_m",
                "must be below height_m (fig. 4 descends from h to h_hover)",
            ));
        }
        if c.confirm_frames == 0 || c.max_attempts == 0 {
            return Err(ConfigIssue::new(
                "confirm_frames",
                "confirm_frames and max_attempts must be at least 1",
            ));
        }
        Ok(c)
    }

    fn new(c: &PickConfig, p: &mut PortBinder<'_>) -> Result<Self, GraphError> {
        Ok(Self {
            c: *c,
            mav: p.input("mav")?,
            epm: p.input("epm")?,
            sightings: p.input("sightings")?,
            carrier: p.optional_input("carrier")?,
            carrier_xy: None,
            setpoint_out: p.output("setpoint"),
            request_out: p.output("request"),
            epm_out: p.output("epm"),
            status_out: p.output("status"),
            status: PickStatus::default(),
            setpoint: MavSetpoint::default(),
            request: MavRequest::default(),
            epm_request: EpmRequest::default(),
            phase_since_ns: 0,
            engaged_at_ns: None,
            mav_stale_since_ns: None,
            pid: Pid::new(c.pid),
            tracker: ObjectTracker::new(c.tracker),
            grip: GripDetector::new(c.grip),
            last_frame: 0,
            last_fix: None,
            prev_fix: None,
            confirmed: 0,
            within_since_ns: None,
            search_height_m: c.height_m,
            descent_z: 0.0,
            descent_velocity: [0.0; 2],
            descent_xy: [0.0; 2],
            loss_xy: [0.0; 2],
            last_tick_ns: None,
            notes: heapless::Vec::new(),
            error_lp_m: f64::INFINITY,
        })
    }

    fn process(&mut self, cx: &mut Context<'_>, io: &Io<'_>) -> Result<(), Fault> {
        let now = cx.now_ns;
        let dt = self.last_tick_ns.map_or(cx.period_ns as f64 * S, |t| {
            now.saturating_sub(t) as f64 * S
        });
        self.last_tick_ns = Some(now);
        let mav = *io.read(self.mav)?;
        let epm = *io.read(self.epm)?;
        let sightings = *io.read(self.sightings)?;
        self.carrier_xy = match self.carrier {
            Some(c) => io.read(c).ok().and_then(|r| self.predict_carrier(&r, now)),
            None => None,
        };
        let grip = self.grip.update(&epm, &mav, now);
        if self.c.tracking && self.tracker.is_initialised() {
            self.tracker.predict(dt);
        }
        self.observe(&mav, &sightings, now);
        self.step(&mav, &epm, grip, now, dt);
        for (text, value) in self.notes.iter().copied() {
            cx.event(runtime::EventKind::Note { text, value });
        }
        self.notes.clear();
        self.status.target_m = self.target_xy();
        self.status.target_velocity_mps = self.target_velocity();
        io.write(self.setpoint_out, self.setpoint)?;
        io.write(self.request_out, self.request)?;
        io.write(self.epm_out, self.epm_request)?;
        io.write(self.status_out, self.status)?;
        Ok(())
    }

    fn safe_output(&mut self, _cx: &mut Context<'_>, io: &Io<'_>) {
        // The MAV endpoint's safe state holds; no pulse is asked for.
        let _ = io.write(self.status_out, self.status);
    }
}

impl MavPick {
    fn legs_z(&self, mav: &MavState) -> f64 {
        mav.position_m[2] - self.c.gripper_reach_m
    }

    /// The base's z that puts the legs `h` above the objects' top.
    fn base_z_at(&self, h: f64) -> f64 {
        self.c.surface_height_m + self.c.object_height_m + self.c.gripper_reach_m + h
    }

    fn target_xy(&self) -> [f64; 2] {
        if self.c.tracking && self.tracker.is_initialised() {
            self.tracker.position()
        } else {
            self.last_fix.map_or([0.0; 2], |f| f.0)
        }
    }

    fn target_velocity(&self) -> [f64; 2] {
        if self.c.tracking && self.tracker.is_initialised() {
            return self.tracker.velocity();
        }
        match (self.last_fix, self.prev_fix) {
            (Some((a, ta)), Some((b, tb))) if ta > tb => {
                let d = (ta - tb) as f64 * S;
                [(a[0] - b[0]) / d, (a[1] - b[1]) / d]
            }
            _ => [0.0; 2],
        }
    }

    /// Takes a new frame's sightings: the target's fix, if one is associated (true).
    fn observe(&mut self, mav: &Reading<MavState>, s: &Sightings, now: u64) -> bool {
        if s.frame == 0 || s.frame == self.last_frame || !mav.is_fresh() {
            return false;
        }
        self.last_frame = s.frame;
        let m = &mav.value;
        let height = m.position_m[2] - self.c.surface_height_m - self.c.object_height_m;
        let mut best: Option<([f64; 2], f64)> = None;
        let tip = [m.position_m[0], m.position_m[1]];
        let reference = if self.has_target() {
            self.target_xy()
        } else {
            tip
        };
        for sight in s.as_slice() {
            let Some(rel) = relative_position(sight.normalized, height, m.attitude, &self.c.mount)
            else {
                continue;
            };
            let p = [m.position_m[0] + rel[0], m.position_m[1] + rel[1]];
            let d = (p[0] - reference[0]).hypot(p[1] - reference[1]);
            if best.is_none_or(|b| d < b.1) {
                best = Some((p, d));
            }
        }
        let Some((p, d)) = best else {
            self.confirmed = 0;
            return false;
        };
        if self.has_target() && d > self.c.association_m {
            // Another object: with tracking keep the target; without, the reference switches
            // to the closest object (§IV-B), which `reference` already is when no target.
            if self.c.tracking {
                return false;
            }
        }
        let sigma = self.c.measurement_sigma_per_m * height.max(0.2);
        // The first update starts the track; a gated one is another object, or the target
        // seen again after sight was lost (then the track starts over).
        if self.c.tracking && !self.tracker.update(p, sigma) {
            if self.fix_age_s(now) > self.c.lost_sight_s {
                self.tracker.reset(p);
            } else {
                return false;
            }
        }
        self.prev_fix = self.last_fix;
        self.last_fix = Some((p, now));
        self.confirmed = self.confirmed.saturating_add(1);
        true
    }

    fn has_target(&self) -> bool {
        matches!(
            self.status.phase,
            PickPhase::Align | PickPhase::Hover | PickPhase::Descend
        )
    }

    fn fix_age_s(&self, now: u64) -> f64 {
        self.last_fix
            .map_or(f64::INFINITY, |(_, t)| now.saturating_sub(t) as f64 * S)
    }

    fn note(&mut self, text: &'static str, value: f64) {
        // A full buffer drops the note: four a step is more than a step makes.
        let _ = self.notes.push((text, value));
    }

    fn enter(&mut self, phase: PickPhase, now: u64) {
        if phase != self.status.phase {
            self.note(phase_name(phase), f64::NAN);
            self.status.phase = phase;
            self.phase_since_ns = now;
            self.within_since_ns = None;
            self.error_lp_m = f64::INFINITY;
        }
    }

    fn in_phase_s(&self, now: u64) -> f64 {
        now.saturating_sub(self.phase_since_ns) as f64 * S
    }

    fn pulse(&mut self, cmd: EpmCommand) {
        self.epm_request = EpmRequest {
            seq: self.epm_request.seq.wrapping_add(1),
            command: Some(cmd),
        };
    }

    fn ask(&mut self, action: MavAction) {
        self.request = MavRequest {
            seq: self.request.seq.wrapping_add(1),
            action,
        };
    }

    fn hold_at(&mut self, xy: [f64; 2], z: f64) {
        self.setpoint = MavSetpoint {
            position_m: [xy[0], xy[1], z],
            velocity_mps: [0.0; 3],
            yaw_rad: 0.0,
        };
    }

    /// One PID step towards the target at base height `z`; true when within ε.
    fn servo(&mut self, m: &MavState, z: f64, dt: f64) -> bool {
        let t = self.target_xy();
        let e = [t[0] - m.position_m[0], t[1] - m.position_m[1]];
        let d = self.pid.step(e, dt);
        let v = if self.c.tracking {
            self.target_velocity()
        } else {
            [0.0; 2]
        };
        self.setpoint = MavSetpoint {
            position_m: [m.position_m[0] + d[0], m.position_m[1] + d[1], z],
            velocity_mps: [v[0], v[1], 0.0],
            yaw_rad: 0.0,
        };
        // ε is tested on the error low-passed over a quarter second (ours): a gust's swing
        // through ε is not a position the MAV holds, nor a reason to start the dwell again.
        let k = dt / (0.25 + dt);
        let err = e[0].hypot(e[1]);
        if self.error_lp_m.is_finite() {
            self.error_lp_m += k * (err - self.error_lp_m);
        } else {
            self.error_lp_m = err;
        }
        self.error_lp_m <= self.c.epsilon_m
    }

    fn restart_search(&mut self, now: u64) {
        self.confirmed = 0;
        self.pid.reset();
        self.search_height_m = self.c.height_m;
        self.enter(PickPhase::Search, now);
    }

    fn step(
        &mut self,
        mav: &Reading<MavState>,
        epm: &Reading<EpmStatus>,
        grip: Grip,
        now: u64,
        dt: f64,
    ) {
        let m = mav.value;
        let xy = [m.position_m[0], m.position_m[1]];
        let engaged = m.mode == MavMode::Offboard && m.armed;
        let active = !matches!(
            self.status.phase,
            PickPhase::Prepare | PickPhase::TakeOff | PickPhase::Done | PickPhase::Failed
        );
        if mav.is_fresh() {
            self.mav_stale_since_ns = None;
        }
        if active && !mav.is_fresh() {
            let since = *self.mav_stale_since_ns.get_or_insert(now);
            if now.saturating_sub(since) as f64 * S <= self.c.mav_stale_s {
                // A gap in the telemetry: the last setpoint stands until it ends.
                return;
            }
            self.note("the MAV's state is lost; giving up", f64::NAN);
            self.enter(PickPhase::Failed, now);
        } else if active && !engaged {
            // The autopilot failsafed or a pilot took over: the driver holds; so do we.
            self.note("the MAV is not following setpoints; giving up", f64::NAN);
            self.enter(PickPhase::Failed, now);
        }
        match self.status.phase {
            PickPhase::Prepare => {
                self.hold_at(xy, m.position_m[2]);
                if !mav.is_fresh() || !epm.is_fresh() {
                    return;
                }
                let st = epm.value.state;
                if st != EpmState::Demagnetized {
                    // Power-up leaves the magnet unknown: release first so a grip means ours.
                    if epm.value.ready && st != EpmState::Pulsing && self.in_phase_s(now) > 0.5 {
                        self.pulse(EpmCommand::Demagnetize);
                        self.phase_since_ns = now;
                    }
                    return;
                }
                self.ask(MavAction::Engage);
                self.engaged_at_ns = Some(now);
                self.enter(PickPhase::TakeOff, now);
            }
            PickPhase::TakeOff => {
                let z = self.base_z_at(self.c.height_m);
                let clear = self.legs_z(&m) > self.c.surface_height_m + self.c.hover_height_m;
                // Over the carrier only once clear of its top: never sideways into it.
                let hold = if clear {
                    self.rendezvous_or(xy)
                } else {
                    self.descent_xy_or(xy)
                };
                self.hold_at(hold, z);
                if !engaged {
                    if self.in_phase_s(now) > 5.0 {
                        if self.request.seq >= 3 {
                            self.note("the autopilot did not engage", f64::NAN);
                            self.enter(PickPhase::Failed, now);
                        } else {
                            self.ask(MavAction::Engage);
                            self.phase_since_ns = now;
                        }
                    }
                    return;
                }
                if self.descent_xy == [0.0; 2] {
                    self.descent_xy = xy;
                }
                if clear && self.confirmed >= self.c.confirm_frames && self.fix_age_s(now) < 0.5 {
                    // Seen while climbing: servo at once (a carrier that drives on would be out
                    // of view by the time the MAV reached h).
                    self.pid.reset();
                    self.enter(PickPhase::Align, now);
                } else if (m.position_m[2] - z).abs() < 0.1 {
                    self.restart_search(now);
                }
            }
            PickPhase::Search => {
                let z = self.base_z_at(self.search_height_m);
                let hold = self.rendezvous_or(xy);
                self.hold_at(hold, z);
                if self.confirmed >= self.c.confirm_frames && self.fix_age_s(now) < 0.5 {
                    self.pid.reset();
                    self.enter(PickPhase::Align, now);
                } else if self.in_phase_s(now) > self.c.search_s {
                    if self.search_height_m + self.c.search_climb_m <= self.c.search_max_height_m {
                        // Wider field of view (§IV-B: re-localize in a wider field of view).
                        self.search_height_m += self.c.search_climb_m;
                        self.phase_since_ns = now;
                    } else {
                        self.note("nothing found", f64::NAN);
                        self.enter(PickPhase::Failed, now);
                    }
                }
            }
            PickPhase::Align => {
                let z = self.base_z_at(self.search_height_m.min(self.c.height_m));
                if self.search_height_m > self.c.height_m {
                    // Found from higher up: come down to h while servoing.
                    self.search_height_m = self.c.height_m;
                }
                if self.lost_sight(now) {
                    return;
                }
                let within = self.servo(&m, z, dt);
                let at_height = (m.position_m[2] - z).abs() < 0.1;
                if self.dwell(within && at_height, now) {
                    self.enter(PickPhase::Hover, now);
                }
            }
            PickPhase::Hover => {
                let z = self.base_z_at(self.c.hover_height_m);
                if self.lost_sight(now) {
                    return;
                }
                let within = self.servo(&m, z, dt);
                let dz = m.position_m[2] - z;
                let t = self.target_xy();
                let e = (t[0] - xy[0]).hypot(t[1] - xy[1]);
                // The sphere ε above the CoG (§IV-B).
                if within && e.hypot(dz) <= self.c.epsilon_m.max(0.05) {
                    self.descent_z = m.position_m[2];
                    self.descent_velocity = self.target_velocity();
                    self.descent_xy = t;
                    self.enter(PickPhase::Descend, now);
                }
            }
            PickPhase::Descend => {
                let contact = self.base_z_at(-self.c.press_m);
                self.descent_z = (self.descent_z - self.c.descent_speed_mps * dt).max(contact);
                let t = self.in_phase_s(now);
                if self.c.tracking {
                    // Still servoing on the tracked object (its prediction once it is too close
                    // to see whole), now at the descending height.
                    self.servo(&m, self.descent_z, dt);
                } else {
                    // The reference: the previous velocity carries the descent.
                    let v = self.descent_velocity;
                    self.setpoint = MavSetpoint {
                        position_m: [
                            self.descent_xy[0] + v[0] * t,
                            self.descent_xy[1] + v[1] * t,
                            self.descent_z,
                        ],
                        velocity_mps: [v[0], v[1], 0.0],
                        yaw_rad: 0.0,
                    };
                }
                let target = if self.c.tracking {
                    self.target_xy()
                } else {
                    [self.setpoint.position_m[0], self.setpoint.position_m[1]]
                };
                let e = (target[0] - xy[0]).hypot(target[1] - xy[1]);
                let legs = self.legs_z(&m);
                let top = self.c.surface_height_m + self.c.object_height_m;
                let bottom = self.descent_z <= contact + 1e-9;
                // Down when the legs reach the top, or when the MAV has settled at the bottom of
                // the descent (the autopilot lags the descending setpoint by v / k_p).
                let settled = bottom && m.velocity_mps[2].abs() < 0.05;
                let down = legs <= top + 0.01 || settled;
                let timeout = t > 3.0 * (self.c.hover_height_m / self.c.descent_speed_mps) + 2.0;
                if down && e <= self.c.epsilon_m {
                    self.status.pick_attempts += 1;
                    self.loss_xy = target;
                    self.pulse(EpmCommand::Magnetize);
                    self.enter(PickPhase::Grip, now);
                } else if timeout {
                    // Down but off the object (a gust): no pulse; approach again from h_hover.
                    self.note("off the object at the bottom: approaching again", e);
                    self.pid.reset();
                    self.enter(PickPhase::Hover, now);
                }
            }
            PickPhase::Grip => {
                // Stay down, following the object, until the magnet is on.
                let v = if self.c.tracking {
                    self.target_velocity()
                } else {
                    self.descent_velocity
                };
                let p = self.setpoint.position_m;
                self.setpoint.position_m = [p[0] + v[0] * dt, p[1] + v[1] * dt, p[2]];
                if epm.is_fresh() && epm.value.state == EpmState::Magnetized {
                    self.enter(PickPhase::Ascend, now);
                } else if self.in_phase_s(now) > 1.5 {
                    self.note("the magnet did not switch on", f64::NAN);
                    if self.status.pick_attempts >= self.c.max_attempts {
                        self.enter(PickPhase::Failed, now);
                    } else {
                        self.pulse(EpmCommand::Magnetize);
                        self.phase_since_ns = now;
                    }
                }
            }
            PickPhase::Ascend => {
                let z = self.base_z_at(self.c.height_m);
                let p = self.setpoint.position_m;
                // A gentle lift: table III's offset limits shrink with the lift's acceleration.
                let z_cmd = (p[2] + self.c.ascent_speed_mps * dt).min(z);
                self.hold_at([p[0], p[1]], z_cmd);
                let up = (m.position_m[2] - z).abs() < 0.1;
                if grip == Grip::Holding && up {
                    self.enter(PickPhase::Transport, now);
                } else if up && self.in_phase_s(now) > 0.5 && grip != Grip::Holding {
                    // Eq. 5 not met: the pick missed; release and try again (fig. 4).
                    self.note("no load after the pick: trying again", f64::NAN);
                    self.pulse(EpmCommand::Demagnetize);
                    self.after_miss(now);
                }
            }
            PickPhase::Transport => {
                let z = self.c.transport_height_m + self.c.gripper_reach_m;
                let dz = self.c.drop_zone_m;
                if grip == Grip::Lost {
                    self.status.losses += 1;
                    self.loss_xy = xy;
                    self.pulse(EpmCommand::Demagnetize);
                    self.enter(PickPhase::Return, now);
                    return;
                }
                // Climb first, then cross (the object clears what it was picked from).
                let climbing = m.position_m[2] < z - 0.2 && self.in_phase_s(now) < 3.0;
                let goal = if climbing { xy } else { dz };
                self.hold_at(goal, z);
                let d = (xy[0] - dz[0]).hypot(xy[1] - dz[1]);
                let speed = m.velocity_mps[0].hypot(m.velocity_mps[1]);
                if d <= self.c.drop_tolerance_m && speed < 0.2 {
                    self.enter(PickPhase::Release, now);
                }
            }
            PickPhase::Return => {
                let z = self.base_z_at(self.c.height_m);
                self.hold_at(self.loss_xy, z);
                let d = (xy[0] - self.loss_xy[0]).hypot(xy[1] - self.loss_xy[1]);
                if d < 0.15 && (m.position_m[2] - z).abs() < 0.15 {
                    self.descent_xy = self.loss_xy;
                    self.after_miss(now);
                }
            }
            PickPhase::Release => {
                let z = self.c.transport_height_m + self.c.gripper_reach_m;
                self.hold_at(self.c.drop_zone_m, z);
                let t = self.in_phase_s(now);
                if t >= self.c.drop_hover_s
                    && self.epm_request.command != Some(EpmCommand::Demagnetize)
                {
                    self.pulse(EpmCommand::Demagnetize);
                }
                if epm.is_fresh() && epm.value.state == EpmState::Demagnetized {
                    self.status.delivered_ns = now;
                    self.enter(PickPhase::Done, now);
                } else if t > self.c.drop_hover_s + 2.0 {
                    // The release did not go through: ask again.
                    self.pulse(EpmCommand::Demagnetize);
                    self.phase_since_ns = now - (self.c.drop_hover_s * 1e9) as u64;
                }
            }
            PickPhase::Done | PickPhase::Failed => {
                let z = m.position_m[2].max(self.c.gripper_reach_m + 0.3);
                if self.in_phase_s(now) < dt + 1e-9 {
                    self.hold_at(xy, z);
                }
            }
        }
    }

    /// The carrier's position now from its message, if the message is recent enough.
    fn predict_carrier(&self, r: &Reading<PeerState>, now: u64) -> Option<[f64; 2]> {
        if matches!(r.status, hal::Status::Failed(_)) {
            return None;
        }
        let age = now.saturating_sub(r.stamp_ns) as f64 * S;
        if age > self.c.carrier_max_age_s {
            return None;
        }
        let (p, v) = (r.value.position_m, r.value.velocity_mps);
        Some([p[0] + v[0] * age, p[1] + v[1] * age])
    }

    /// Where to search: over the carrier when it tells where it is (a handover's rendezvous),
    /// else where the descent began, else here.
    fn rendezvous_or(&self, xy: [f64; 2]) -> [f64; 2] {
        self.carrier_xy.unwrap_or_else(|| self.descent_xy_or(xy))
    }

    fn descent_xy_or(&self, xy: [f64; 2]) -> [f64; 2] {
        if self.descent_xy == [0.0; 2] {
            xy
        } else {
            self.descent_xy
        }
    }

    /// After a missed pick or a loss: search again, or give up.
    fn after_miss(&mut self, now: u64) {
        if self.status.pick_attempts >= self.c.max_attempts {
            self.note(
                "attempts exhausted: giving up",
                f64::from(self.status.pick_attempts),
            );
            self.enter(PickPhase::Failed, now);
            return;
        }
        self.last_fix = None;
        self.prev_fix = None;
        self.tracker = ObjectTracker::new(self.c.tracker);
        self.restart_search(now);
    }

    /// Sight lost during the approach: back to height h to re-localize (fig. 4). True when so.
    fn lost_sight(&mut self, now: u64) -> bool {
        if self.fix_age_s(now) <= self.c.lost_sight_s {
            return false;
        }
        self.note("lost sight of the object", f64::NAN);
        self.status.sight_losses += 1;
        self.descent_xy = self.target_xy();
        self.restart_search(now);
        true
    }

    /// True once `within` has held for t_thresh.
    fn dwell(&mut self, within: bool, now: u64) -> bool {
        if !within {
            self.within_since_ns = None;
            return false;
        }
        let since = *self.within_since_ns.get_or_insert(now);
        now.saturating_sub(since) as f64 * S > self.c.t_thresh_s
    }
}

/// The event text of entering `p`.
fn phase_name(p: PickPhase) -> &'static str {
    match p {
        PickPhase::Prepare => "prepare",
        PickPhase::TakeOff => "take off",
        PickPhase::Search => "search",
        PickPhase::Align => "align at h",
        PickPhase::Hover => "descend to h_hover",
        PickPhase::Descend => "final descent",
        PickPhase::Grip => "magnet on",
        PickPhase::Ascend => "ascend",
        PickPhase::Transport => "holding: to the drop zone",
        PickPhase::Return => "object lost: back to where it fell",
        PickPhase::Release => "over the drop zone: release",
        PickPhase::Done => "delivered",
        PickPhase::Failed => "failed: holding",
    }
}
