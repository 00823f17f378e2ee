//! The simulated ground vehicle in its 2-D world: slip-free differential kinematics with velocity
//! and acceleration limits, noisy odometry, obstacles, scripted world events, ground truth.

use hal::base::{Odometry, VelocityCommand};
use hal::clock::{NANOS_PER_SEC, Nanos, secs_to_nanos};
use hal::{ErrorKind, Reading};
use settings::RobotConfig;
use settings::mission::MissionConfig;
use settings::world::{Circle, Obstacle};

use crate::geometry::signed_distance;
use crate::noise::Gaussian;

/// Integration step of the world, ns: fine enough that a 1 m/s robot moves 1 mm per step, so
/// collisions with thin obstacles are not stepped over.
const STEP_NS: Nanos = 1_000_000;

/// The base's own watchdog: without a new command for this long it stops, as real bases do.
const COMMAND_WATCHDOG_NS: Nanos = 500_000_000;

/// Ground truth of the run, for mission metrics only.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Truth {
    /// World time, ns.
    pub now_ns: Nanos,
    /// True x, m.
    pub x_m: f64,
    /// True y, m.
    pub y_m: f64,
    /// True heading, rad.
    pub yaw_rad: f64,
    /// Times the body went from free to touching an obstacle.
    pub collisions: u64,
    /// Smallest distance from the body to an obstacle so far, m (negative: penetration).
    pub min_clearance_m: f64,
    /// Distance driven, m.
    pub path_length_m: f64,
}

/// A world change that has fired and that the mapping side should report.
#[derive(Debug, Clone, PartialEq)]
pub struct FiredEvent {
    /// Index in the mission's event list.
    pub index: usize,
    /// Obstacles that appeared.
    pub circles: Vec<Circle>,
}

/// The simulated UGV and its world.
pub struct UgvWorld {
    now_ns: Nanos,
    radius_m: f64,
    limits: settings::robot::Limits,
    obstacles: Vec<Obstacle>,
    pending_events: Vec<(Nanos, usize, Vec<Circle>)>,
    fired: Vec<FiredEvent>,
    // True state.
    x: f64,
    y: f64,
    yaw: f64,
    v: f64,
    w: f64,
    // Command (zero-order hold) and when it was given.
    cmd: VelocityCommand,
    cmd_stamp_ns: Nanos,
    // Odometry: integrated from noisy measured speeds.
    odom: Odometry,
    linear_noise: f64,
    angular_noise: f64,
    noise: Gaussian,
    odom_fail: Option<(Nanos, Nanos)>,
    // The tracks over CANopen, when the robot has them: they, not the command, move the body.
    tracks: Option<crate::tracks::SimTracks>,
    // Metrics.
    in_contact: bool,
    truth: Truth,
}

impl UgvWorld {
    /// Builds the world of `mission` for `robot`, at time 0, seeded by the mission's seed.
    pub fn new(mission: &MissionConfig, robot: &RobotConfig) -> Self {
        let start = mission.start;
        let mut pending: Vec<(Nanos, usize, Vec<Circle>)> = mission
            .world
            .events
            .iter()
            .enumerate()
            .map(|(i, e)| (secs_to_nanos(e.at_s), i, e.add_circles.clone()))
            .collect();
        pending.sort_by_key(|(t, i, _)| (*t, *i));
        let odom_fail = mission.faults.odometry_fail_from_s.map(|from| {
            let until = mission
                .faults
                .odometry_fail_until_s
                .map(secs_to_nanos)
                .unwrap_or(Nanos::MAX);
            (secs_to_nanos(from), until)
        });
        let mut world = Self {
            now_ns: 0,
            radius_m: robot.geometry.radius_m,
            limits: robot.limits,
            obstacles: mission.world.initial_obstacles(),
            pending_events: pending,
            fired: Vec::new(),
            x: start.x,
            y: start.y,
            yaw: start.yaw,
            v: 0.0,
            w: 0.0,
            cmd: VelocityCommand::STOP,
            cmd_stamp_ns: 0,
            // The odom frame coincides with the world frame at the start (REP-105 leaves its
            // origin free; this makes the mission's coordinates usable onboard).
            odom: Odometry {
                x_m: start.x,
                y_m: start.y,
                yaw_rad: start.yaw,
                ..Odometry::default()
            },
            linear_noise: mission.sim.odometry_linear_noise,
            angular_noise: mission.sim.odometry_angular_noise,
            // A stream of its own, so that adding noise elsewhere does not change this one.
            noise: Gaussian::new(mission.seed ^ 0x6f64_6f6d),
            odom_fail,
            tracks: None,
            in_contact: false,
            truth: Truth::default(),
        };
        world.truth.min_clearance_m = world.clearance();
        world.sync_truth();
        world
    }

    /// World time, ns.
    pub fn now(&self) -> Nanos {
        self.now_ns
    }

    /// Ground truth so far.
    pub fn truth(&self) -> Truth {
        self.truth
    }

    /// World events that have fired since the last call (for the simulated mapping side).
    pub fn take_fired_events(&mut self) -> Vec<FiredEvent> {
        std::mem::take(&mut self.fired)
    }

    /// From now on the body moves as `tracks`' drives turn the sprockets (the drive base is the
    /// real driver on their bus); commands to the world are ignored.
    pub fn attach_tracks(&mut self, tracks: crate::tracks::SimTracks) {
        self.tracks = Some(tracks);
    }

    /// The tracks, when attached.
    pub fn tracks_mut(&mut self) -> Option<&mut crate::tracks::SimTracks> {
        self.tracks.as_mut()
    }

    /// Sets the command the base follows from now on.
    pub fn command(&mut self, cmd: VelocityCommand) {
        let finite = cmd.linear_mps.is_finite() && cmd.angular_radps.is_finite();
        self.cmd = if finite { cmd } else { VelocityCommand::STOP };
        self.cmd_stamp_ns = self.now_ns;
    }

    /// The odometry reading at the current time.
    pub fn read_odometry(&self) -> Reading<Odometry> {
        if let Some((from, until)) = self.odom_fail
            && (from..until).contains(&self.now_ns)
        {
            return Reading::failed(self.odom, ErrorKind::Timeout, self.now_ns);
        }
        Reading::fresh(self.odom, self.now_ns)
    }

    /// Advances the world to `t` (no-op when `t` is not later than now).
    pub fn advance_to(&mut self, t: Nanos) {
        while self.now_ns < t {
            let dt_ns = STEP_NS.min(t - self.now_ns);
            self.step(dt_ns);
        }
    }

    fn step(&mut self, dt_ns: Nanos) {
        let dt = dt_ns as f64 / NANOS_PER_SEC as f64;
        let target = if self.now_ns.saturating_sub(self.cmd_stamp_ns) > COMMAND_WATCHDOG_NS {
            VelocityCommand::STOP
        } else {
            self.cmd
        };
        if let Some(t) = self.tracks.as_mut() {
            (self.v, self.w) = t.step_to(self.now_ns + dt_ns);
        } else {
            self.follow_command(target, dt);
        }

        let (x0, y0) = (self.x, self.y);
        integrate_unicycle(&mut self.x, &mut self.y, &mut self.yaw, self.v, self.w, dt);
        self.truth.path_length_m += (self.x - x0).hypot(self.y - y0);

        // Odometry sees the speeds through multiplicative noise.
        let vm = self.v * (1.0 + self.linear_noise * self.noise.sample());
        let wm = self.w * (1.0 + self.angular_noise * self.noise.sample());
        let o = &mut self.odom;
        integrate_unicycle(&mut o.x_m, &mut o.y_m, &mut o.yaw_rad, vm, wm, dt);
        o.linear_mps = vm;
        o.angular_radps = wm;

        self.now_ns += dt_ns;
        self.fire_events();
        let clearance = self.clearance();
        self.truth.min_clearance_m = self.truth.min_clearance_m.min(clearance);
        let contact = clearance < 0.0;
        if contact && !self.in_contact {
            self.truth.collisions += 1;
            log::warn!(
                "sim: collision at ({:.2}, {:.2}), t = {:.2} s",
                self.x,
                self.y,
                self.now_ns as f64 * 1e-9
            );
        }
        self.in_contact = contact;
        self.sync_truth();
    }

    /// Without tracks: the command within the robot's speed and acceleration limits.
    fn follow_command(&mut self, target: VelocityCommand, dt: f64) {
        let l = &self.limits;
        let v_goal = target.linear_mps.clamp(-l.max_linear_mps, l.max_linear_mps);
        let w_goal = target
            .angular_radps
            .clamp(-l.max_angular_radps, l.max_angular_radps);
        self.v +=
            (v_goal - self.v).clamp(-l.max_linear_accel_mps2 * dt, l.max_linear_accel_mps2 * dt);
        self.w += (w_goal - self.w).clamp(
            -l.max_angular_accel_radps2 * dt,
            l.max_angular_accel_radps2 * dt,
        );
    }

    fn fire_events(&mut self) {
        while let Some((t, _, _)) = self.pending_events.first() {
            if *t > self.now_ns {
                break;
            }
            let (_, index, circles) = self.pending_events.remove(0);
            self.obstacles
                .extend(circles.iter().copied().map(Obstacle::Circle));
            self.fired.push(FiredEvent { index, circles });
        }
    }

    /// Distance from the robot's body to the nearest obstacle, m.
    pub fn clearance(&self) -> f64 {
        self.obstacles
            .iter()
            .map(|o| signed_distance(o, self.x, self.y) - self.radius_m)
            .fold(f64::INFINITY, f64::min)
    }

    fn sync_truth(&mut self) {
        self.truth.now_ns = self.now_ns;
        self.truth.x_m = self.x;
        self.truth.y_m = self.y;
        self.truth.yaw_rad = self.yaw;
    }
}

/// Exact integration of unicycle motion at constant (v, w) over dt.
fn integrate_unicycle(x: &mut f64, y: &mut f64, yaw: &mut f64, v: f64, w: f64, dt: f64) {
    if w.abs() < 1e-9 {
        *x += v * dt * yaw.cos();
        *y += v * dt * yaw.sin();
    } else {
        let yaw1 = *yaw + w * dt;
        *x += v / w * (yaw1.sin() - yaw.sin());
        *y -= v / w * (yaw1.cos() - yaw.cos());
        *yaw = yaw1;
    }
    *yaw = hal::angle::wrap(*yaw);
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn mission(extra: &str) -> (MissionConfig, RobotConfig) {
        let robot: RobotConfig =
            settings::parse_toml(std::path::Path::new("robot.toml"), ROBOT).expect("robot");
        let text = format!("{MISSION}\n{extra}");
        let mission: MissionConfig =
            settings::parse_toml(std::path::Path::new("m.toml"), &text).expect("mission");
        (mission, robot)
    }

    pub(crate) const ROBOT: &str = r#"
name = "ugv1"
kind = "ugv"
backend = "sim"
[geometry]
radius_m = 0.4
track_width_m = 0.5
[limits]
max_linear_mps = 1.0
max_angular_radps = 1.0
max_linear_accel_mps2 = 1.0
max_angular_accel_radps2 = 2.0
[control]
rate_hz = 100
[graph]
"#;

    const MISSION: &str = r#"
name = "t"
robot = "robot.toml"
seed = 1
duration_s = 10
kind = "ugv_navigation"
goals = [{ x = 5.0, y = 0.0 }]
start = { x = 0.0, y = 0.0 }
[world]
bounds = { min_x = -10, min_y = -10, max_x = 10, max_y = 10 }
circles = [{ x = 3.0, y = 0.0, r = 0.5 }]
"#;

    #[test]
    fn drives_straight_with_acceleration_limit() {
        let (m, r) = mission("[sim]\nodometry_linear_noise = 0.0\nodometry_angular_noise = 0.0");
        let mut w = UgvWorld::new(&m, &r);
        w.command(VelocityCommand {
            linear_mps: 1.0,
            angular_radps: 0.0,
        });
        w.advance_to(400_000_000);
        // v ramps at 1 m/s² for 0.4 s: x = a t² / 2 = 0.08 m.
        assert!((w.truth().x_m - 0.08).abs() < 1e-3, "x = {}", w.truth().x_m);
        let odo = w.read_odometry();
        assert!((odo.value.x_m - w.truth().x_m).abs() < 1e-9);
    }

    #[test]
    fn counts_a_collision_once_and_tracks_clearance() {
        let (m, r) = mission("");
        let mut w = UgvWorld::new(&m, &r);
        assert!((w.truth().min_clearance_m - 2.1).abs() < 1e-9);
        for k in 1..=60 {
            w.command(VelocityCommand {
                linear_mps: 1.0,
                angular_radps: 0.0,
            });
            w.advance_to(k * 100_000_000);
        }
        let t = w.truth();
        assert_eq!(t.collisions, 1);
        assert!(t.min_clearance_m < 0.0);
    }

    #[test]
    fn watchdog_stops_base_without_commands() {
        let (m, r) = mission("");
        let mut w = UgvWorld::new(&m, &r);
        w.command(VelocityCommand {
            linear_mps: 0.5,
            angular_radps: 0.0,
        });
        w.advance_to(3 * NANOS_PER_SEC);
        let x = w.truth().x_m;
        w.advance_to(6 * NANOS_PER_SEC);
        assert!(
            (w.truth().x_m - x).abs() < 1e-9,
            "base kept moving after watchdog"
        );
    }

    #[test]
    fn odometry_noise_is_seeded_and_fault_window_fails_reads() {
        let extra = "[faults]\nodometry_fail_from_s = 1.0\nodometry_fail_until_s = 2.0";
        let run = || {
            let (m, r) = mission(extra);
            let mut w = UgvWorld::new(&m, &r);
            w.command(VelocityCommand {
                linear_mps: 0.3,
                angular_radps: 0.2,
            });
            w.advance_to(NANOS_PER_SEC / 2);
            let a = w.read_odometry();
            w.advance_to(3 * NANOS_PER_SEC / 2);
            let b = w.read_odometry();
            (a, b)
        };
        let (a1, b1) = run();
        let (a2, _) = run();
        assert_eq!(a1, a2);
        assert!(a1.is_fresh());
        assert_eq!(b1.status, hal::Status::Failed(ErrorKind::Timeout));
    }

    #[test]
    fn scripted_event_adds_obstacle() {
        let (m, r) =
            mission("[[world.events]]\nat_s = 1.0\nadd_circles = [{ x = 0.0, y = 1.0, r = 0.2 }]");
        let mut w = UgvWorld::new(&m, &r);
        let before = w.clearance();
        w.advance_to(NANOS_PER_SEC + 1);
        let fired = w.take_fired_events();
        assert_eq!(fired.len(), 1);
        assert!(w.clearance() < before);
        assert!((w.clearance() - 0.4).abs() < 1e-9);
    }
}
