//! N simulated point robots (holonomic UGVs seen as kinematic points) in a 2-D world of
//! obstacles: double integrators whose commanded acceleration and resulting speed saturate at the
//! robot's limits, integrated every 1 ms like [`crate::ugv`], with seeded measurement noise and
//! ground truth for the formation mission's metrics (clearance, robot-obstacle and robot-robot
//! collisions, true positions for the formation error).
//!
//! Lock-step as in [`crate::lockstep`]: the world lives in the controller's thread behind an
//! `Rc<RefCell<_>>`; the controller's clock ([`PointsClock`]) advances it to each deadline the
//! loop sleeps until, and each robot is a device ([`SimPointRobot`]: read the measured state,
//! command an acceleration).

use std::cell::RefCell;
use std::rc::Rc;

use hal::clock::{NANOS_PER_SEC, Nanos};
use hal::point::{PointRobot, PointState};
use hal::{Clock, ErrorKind, Reading};
use settings::world::Obstacle;

use crate::noise::Gaussian;

/// Integration step, ns: a robot at 1 m/s moves 1 mm per step, so no contact is stepped over.
const STEP_NS: Nanos = 1_000_000;

/// Without a new command for this long a robot brakes to a stop at its acceleration limit, as
/// a real base's watchdog does.
const COMMAND_WATCHDOG_NS: Nanos = 500_000_000;

/// What a robot's sensors report: position and velocity in the world frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PointMeasurement {
    /// x, m.
    pub x_m: f64,
    /// y, m.
    pub y_m: f64,
    /// Velocity x, m/s.
    pub vx_mps: f64,
    /// Velocity y, m/s.
    pub vy_mps: f64,
}

/// The robots and their world.
#[derive(Debug, Clone, PartialEq)]
pub struct PointsSpec {
    /// Start positions, one per robot, m.
    pub starts: Vec<[f64; 2]>,
    /// Radius of every robot's disc, m.
    pub radius_m: f64,
    /// Speed limit, m/s.
    pub max_speed_mps: f64,
    /// Acceleration limit, m/s².
    pub max_accel_mps2: f64,
    /// Obstacles.
    pub obstacles: Vec<Obstacle>,
    /// Standard deviation of measured positions, m.
    pub position_noise_m: f64,
    /// Standard deviation of measured velocities, m/s.
    pub velocity_noise_mps: f64,
    /// Seed of the noise.
    pub seed: u64,
}

/// Ground truth of the run, for mission metrics only (onboard code never reads it).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PointsTruth {
    /// World time, ns.
    pub now_ns: Nanos,
    /// True positions, m.
    pub positions: Vec<[f64; 2]>,
    /// True velocities, m/s.
    pub velocities: Vec<[f64; 2]>,
    /// Smallest distance from any robot's disc to any obstacle surface so far, m (negative:
    /// penetration; infinite without obstacles).
    pub min_clearance_m: f64,
    /// Smallest gap between two robots' discs so far, m (negative: overlap).
    pub min_separation_m: f64,
    /// Times a robot's disc went from free to touching an obstacle.
    pub obstacle_collisions: u64,
    /// Times two robots' discs went from apart to touching.
    pub robot_collisions: u64,
    /// Distance driven by each robot, m.
    pub path_length_m: Vec<f64>,
}

#[derive(Debug, Clone, Copy, Default)]
struct Body {
    p: [f64; 2],
    v: [f64; 2],
    cmd: [f64; 2],
    cmd_stamp_ns: Nanos,
    in_contact: bool,
}

/// The simulated robots and their world.
pub struct PointsWorld {
    now_ns: Nanos,
    spec: PointsSpec,
    bodies: Vec<Body>,
    pair_contact: Vec<bool>,
    noise: Gaussian,
    truth: PointsTruth,
}

impl PointsWorld {
    /// The world at time 0, every robot at rest at its start.
    pub fn new(spec: PointsSpec) -> Self {
        let n = spec.starts.len();
        let bodies = spec
            .starts
            .iter()
            .map(|&p| Body {
                p,
                ..Body::default()
            })
            .collect();
        let truth = PointsTruth {
            path_length_m: vec![0.0; n],
            min_clearance_m: f64::INFINITY,
            min_separation_m: f64::INFINITY,
            ..PointsTruth::default()
        };
        let mut w = Self {
            now_ns: 0,
            // A stream of its own, so that noise elsewhere does not change this one.
            noise: Gaussian::new(spec.seed ^ 0x706f_696e_7473),
            pair_contact: vec![false; n * n],
            bodies,
            spec,
            truth,
        };
        w.measure_contacts();
        w.sync_truth();
        w
    }

    /// World time, ns.
    pub fn now(&self) -> Nanos {
        self.now_ns
    }

    /// Number of robots.
    pub fn robots(&self) -> usize {
        self.bodies.len()
    }

    /// Ground truth so far.
    pub fn truth(&self) -> &PointsTruth {
        &self.truth
    }

    /// Robot `i`'s measured state (seeded noise); a robot that does not exist fails.
    pub fn read(&mut self, i: usize) -> Reading<PointMeasurement> {
        let Some(b) = self.bodies.get(i).copied() else {
            return Reading::failed(PointMeasurement::default(), ErrorKind::Other, self.now_ns);
        };
        let (sp, sv) = (self.spec.position_noise_m, self.spec.velocity_noise_mps);
        let m = PointMeasurement {
            x_m: b.p[0] + sp * self.noise.sample(),
            y_m: b.p[1] + sp * self.noise.sample(),
            vx_mps: b.v[0] + sv * self.noise.sample(),
            vy_mps: b.v[1] + sv * self.noise.sample(),
        };
        Reading::fresh(m, self.now_ns)
    }

    /// Sets robot `i`'s commanded acceleration (world frame, m/s²) from now on; a non-finite
    /// command brakes.
    pub fn command(&mut self, i: usize, accel: [f64; 2]) -> Result<(), ErrorKind> {
        let now = self.now_ns;
        let b = self.bodies.get_mut(i).ok_or(ErrorKind::Other)?;
        b.cmd = if accel[0].is_finite() && accel[1].is_finite() {
            accel
        } else {
            [f64::NAN; 2]
        };
        b.cmd_stamp_ns = now;
        Ok(())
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
        let (a_max, v_max) = (self.spec.max_accel_mps2, self.spec.max_speed_mps);
        for (b, len) in self.bodies.iter_mut().zip(&mut self.truth.path_length_m) {
            let stale = self.now_ns.saturating_sub(b.cmd_stamp_ns) > COMMAND_WATCHDOG_NS;
            let a = if stale || !b.cmd[0].is_finite() {
                // Brake: the acceleration that stops the robot within this step, saturated.
                [-b.v[0] / dt, -b.v[1] / dt]
            } else {
                b.cmd
            };
            let a = clamp_norm(a, a_max);
            let v = clamp_norm([b.v[0] + a[0] * dt, b.v[1] + a[1] * dt], v_max);
            // Semi-implicit Euler: exact for the piecewise-constant velocity of each step.
            let p = [b.p[0] + v[0] * dt, b.p[1] + v[1] * dt];
            *len += (p[0] - b.p[0]).hypot(p[1] - b.p[1]);
            b.v = v;
            b.p = p;
        }
        self.now_ns += dt_ns;
        self.measure_contacts();
        self.sync_truth();
    }

    /// Updates clearance, separation and the collision counts from the current positions.
    fn measure_contacts(&mut self) {
        let r = self.spec.radius_m;
        let n = self.bodies.len();
        for i in 0..n {
            let p = self.bodies[i].p;
            let c = self
                .spec
                .obstacles
                .iter()
                .map(|o| o.signed_distance(p[0], p[1]) - r)
                .fold(f64::INFINITY, f64::min);
            self.truth.min_clearance_m = self.truth.min_clearance_m.min(c);
            let contact = c < 0.0;
            if contact && !self.bodies[i].in_contact {
                self.truth.obstacle_collisions += 1;
                log::warn!(
                    "sim: robot {i} hit an obstacle at ({:.2}, {:.2}), t = {:.2} s",
                    p[0],
                    p[1],
                    self.now_ns as f64 * 1e-9
                );
            }
            self.bodies[i].in_contact = contact;
            for j in i + 1..n {
                let q = self.bodies[j].p;
                let gap = (p[0] - q[0]).hypot(p[1] - q[1]) - 2.0 * r;
                self.truth.min_separation_m = self.truth.min_separation_m.min(gap);
                let contact = gap < 0.0;
                if contact && !self.pair_contact[i * n + j] {
                    self.truth.robot_collisions += 1;
                    log::warn!(
                        "sim: robots {i} and {j} touched, t = {:.2} s",
                        self.now_ns as f64 * 1e-9
                    );
                }
                self.pair_contact[i * n + j] = contact;
            }
        }
    }

    fn sync_truth(&mut self) {
        self.truth.now_ns = self.now_ns;
        self.truth.positions.clear();
        self.truth.velocities.clear();
        for b in &self.bodies {
            self.truth.positions.push(b.p);
            self.truth.velocities.push(b.v);
        }
    }
}

/// `v` scaled down to norm `max` when longer.
fn clamp_norm(v: [f64; 2], max: f64) -> [f64; 2] {
    let n = v[0].hypot(v[1]);
    if n > max && n > 0.0 {
        [v[0] * max / n, v[1] * max / n]
    } else {
        v
    }
}

/// The shared world of a lock-step run (one thread: the controller's).
#[derive(Clone)]
pub struct PointsLockstep(Rc<RefCell<PointsWorld>>);

impl PointsLockstep {
    /// Wraps a world.
    pub fn new(world: PointsWorld) -> Self {
        Self(Rc::new(RefCell::new(world)))
    }

    /// Runs `f` on the world. Borrows never overlap (one thread, no re-entry), so the fallback
    /// is never taken; it exists so that a bug cannot panic the loop.
    pub fn with<R>(&self, fallback: R, f: impl FnOnce(&mut PointsWorld) -> R) -> R {
        match self.0.try_borrow_mut() {
            Ok(mut w) => f(&mut w),
            Err(_) => fallback,
        }
    }

    /// The clock of this world.
    pub fn clock(&self) -> PointsClock {
        PointsClock(self.clone())
    }

    /// Robot `index` as a device.
    pub fn robot(&self, index: usize) -> SimPointRobot {
        SimPointRobot {
            world: self.clone(),
            index,
        }
    }
}

/// Simulated time: `sleep_until` steps the world to the deadline.
pub struct PointsClock(PointsLockstep);

impl Clock for PointsClock {
    fn now(&self) -> Nanos {
        self.0.with(0, |w| w.now())
    }

    fn sleep_until(&mut self, deadline: Nanos) {
        self.0.with((), |w| w.advance_to(deadline));
    }
}

/// One simulated robot as a device: measured state in, acceleration commands out.
pub struct SimPointRobot {
    world: PointsLockstep,
    index: usize,
}

impl hal::Device for SimPointRobot {
    type Error = ErrorKind;

    /// Braking: the acceleration that cancels the measured velocity.
    fn safe_state(&mut self, now: Nanos) -> Result<(), ErrorKind> {
        let v = self.read_state(now).value.v;
        self.command([-v[0], -v[1]], now)
    }
}

impl PointRobot for SimPointRobot {
    fn read_state(&mut self, now: Nanos) -> Reading<PointState> {
        let i = self.index;
        let r = self.world.with(
            Reading::failed(PointMeasurement::default(), ErrorKind::Busy, now),
            |w| w.read(i),
        );
        Reading {
            value: PointState {
                p: [r.value.x_m, r.value.y_m],
                v: [r.value.vx_mps, r.value.vy_mps],
            },
            status: r.status,
            stamp_ns: r.stamp_ns,
        }
    }

    fn command(&mut self, accel: [f64; 2], _now: Nanos) -> Result<(), ErrorKind> {
        let i = self.index;
        self.world
            .with(Err(ErrorKind::Busy), |w| w.command(i, accel))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use settings::world::Circle;

    fn spec(starts: Vec<[f64; 2]>, obstacles: Vec<Obstacle>) -> PointsSpec {
        PointsSpec {
            starts,
            radius_m: 0.3,
            max_speed_mps: 1.0,
            max_accel_mps2: 0.5,
            obstacles,
            position_noise_m: 0.0,
            velocity_noise_mps: 0.0,
            seed: 1,
        }
    }

    #[test]
    fn acceleration_and_speed_saturate() {
        let mut w = PointsWorld::new(spec(vec![[0.0, 0.0]], vec![]));
        // Asks for 10 m/s² along x: gets 0.5, so x = a t² / 2 = 0.25 m after 1 s.
        for k in 1..=10 {
            w.command(0, [10.0, 0.0]).expect("robot 0");
            w.advance_to(k * 100_000_000);
        }
        let t = w.truth();
        assert!((t.positions[0][0] - 0.25).abs() < 2e-3, "{:?}", t.positions);
        assert!((t.velocities[0][0] - 0.5).abs() < 1e-9);
        for k in 11..=60 {
            w.command(0, [10.0, 0.0]).expect("robot 0");
            w.advance_to(k * 100_000_000);
        }
        assert!(
            (w.truth().velocities[0][0] - 1.0).abs() < 1e-9,
            "speed limit"
        );
        assert!(w.command(3, [0.0, 0.0]).is_err(), "no robot 3");
    }

    #[test]
    fn watchdog_and_bad_commands_brake() {
        let mut w = PointsWorld::new(spec(vec![[0.0, 0.0]], vec![]));
        w.command(0, [0.5, 0.0]).expect("robot 0");
        w.advance_to(400_000_000);
        let v = w.truth().velocities[0][0];
        assert!(v > 0.15);
        w.command(0, [f64::NAN, 0.0]).expect("robot 0");
        w.advance_to(1_000_000_000);
        assert_eq!(w.truth().velocities[0], [0.0, 0.0]);
        w.command(0, [0.5, 0.0]).expect("robot 0");
        w.advance_to(5_000_000_000);
        assert_eq!(w.truth().velocities[0], [0.0, 0.0], "watchdog stopped it");
    }

    #[test]
    fn counts_obstacle_and_robot_contacts_once_each() {
        let wall = Obstacle::Circle(Circle {
            x: 2.0,
            y: 0.0,
            r: 0.5,
        });
        let mut w = PointsWorld::new(spec(vec![[0.0, 0.0], [0.0, 2.0]], vec![wall]));
        assert!((w.truth().min_clearance_m - 1.2).abs() < 1e-12);
        assert!((w.truth().min_separation_m - 1.4).abs() < 1e-12);
        // Robot 0 drives into the circle, robot 1 down into robot 0's start.
        for k in 1..=40 {
            w.command(0, [0.5, 0.0]).expect("0");
            w.command(1, [0.0, -0.5]).expect("1");
            w.advance_to(k * 100_000_000);
        }
        let t = w.truth().clone();
        assert_eq!(t.obstacle_collisions, 1, "{t:?}");
        assert!(t.min_clearance_m < 0.0);
        assert!(t.min_separation_m < 1.4);
        let mut w = PointsWorld::new(spec(vec![[0.0, 0.0], [1.0, 0.0]], vec![]));
        for k in 1..=30 {
            w.command(0, [0.5, 0.0]).expect("0");
            w.command(1, [-0.5, 0.0]).expect("1");
            w.advance_to(k * 100_000_000);
        }
        assert_eq!(w.truth().robot_collisions, 1);
        assert!(w.truth().min_separation_m < 0.0);
    }

    #[test]
    fn noise_is_seeded_and_lockstep_clock_advances_the_world() {
        let run = || {
            let mut s = spec(vec![[1.0, 1.0]], vec![]);
            s.position_noise_m = 0.01;
            let world = PointsLockstep::new(PointsWorld::new(s));
            let mut clock = world.clock();
            let mut robot = world.robot(0);
            robot.command([0.2, 0.0], 0).expect("0");
            clock.sleep_until(500_000_000);
            assert_eq!(clock.now(), 500_000_000);
            robot.read_state(clock.now())
        };
        let (a, b) = (run(), run());
        assert_eq!(a, b);
        assert!(a.is_fresh());
        assert!(a.value.p[0] != 1.025, "noise was added");
        assert!((a.value.p[0] - 1.025).abs() < 0.06);
        assert!(
            PointsLockstep::new(PointsWorld::new(spec(vec![[0.0, 0.0]], vec![])))
                .robot(3)
                .read_state(0)
                .status
                != hal::Status::Fresh,
            "a robot that is not there fails"
        );
    }
}
