//! The mission file: world, start, goals, duration, seed, simulation and fault settings.

use serde::{Deserialize, Serialize};

use crate::radio::MissionRadio;
use crate::robot::RobotConfig;
use crate::world::WorldSpec;
use crate::{Validator, finite, non_negative, positive, within};

/// A mission file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissionConfig {
    /// Mission name.
    pub name: String,
    /// The robot file, relative to this file.
    pub robot: String,
    /// Seed of every random process of the simulated world.
    pub seed: u64,
    /// Time limit, s of mission time.
    pub duration_s: f64,
    /// What kind of mission this is: which runner scores it, and what it needs.
    pub kind: MissionKind,
    /// The world.
    pub world: WorldSpec,
    /// Where the robot starts.
    pub start: Pose2,
    /// Goals, visited in order.
    pub goals: Vec<Goal>,
    /// Simulation settings.
    #[serde(default)]
    pub sim: SimSettings,
    /// Planner settings.
    #[serde(default)]
    pub planner: PlannerSettings,
    /// Fault injection.
    #[serde(default)]
    pub faults: Faults,
    /// The simulated CAN bus and track drives (a robot with `devices.canopen`).
    #[serde(default)]
    pub can: crate::canopen::CanSim,
    /// Communication-aware navigation (the radio planner), for the `rcamp` task set.
    #[serde(default)]
    pub rcamp: Option<crate::rcamp::RcampMission>,
    /// The simulated radio world and WiFi adapters; without it the robot has no WiFi.
    #[serde(default)]
    pub radio: Option<MissionRadio>,
    /// Formation carrying (annex A), for the `formation_carry` task set.
    #[serde(default)]
    pub formation: Option<crate::formation::FormationMission>,
    /// The arm touches a surface with a set force, for the `arm_touch` task set.
    #[serde(default)]
    pub arm_touch: Option<crate::arm_touch::ArmTouchMission>,
    /// The DoA evaluation matrix, for the `doa_evaluation` task set: without it the mission runs
    /// its own start and goals once.
    #[serde(default)]
    pub doa_matrix: Option<crate::doa_matrix::DoaMatrix>,
    /// Aerial picking trials, for the `mav_pick` task set.
    #[serde(default)]
    pub mav_pick: Option<crate::mav_pick::MavPickMission>,
    /// X-View semantic localization trials, for the `xview` kind.
    #[serde(default)]
    pub xview: Option<crate::xview::XviewMission>,
    /// UAV–UGV map registration trials, for the `registration` kind.
    #[serde(default)]
    pub registration: Option<crate::registration::RegistrationMission>,
    /// Active tactile exploration, for the `explore` kind.
    #[serde(default)]
    pub explore: Option<crate::tactile::ExploreMission>,
    /// Deformability mapping, for the `deform` kind.
    #[serde(default)]
    pub deform: Option<crate::tactile::DeformMission>,
    /// Teleoperation from the web station, for the `teleop` kind.
    #[serde(default)]
    pub teleop: Option<crate::teleop::TeleopMission>,
}

/// The kinds of mission (`kind = "..."`); the robot file's task graph must fit the kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MissionKind {
    /// UGV navigation: state estimation, plan client, path following, safety.
    UgvNavigation,
    /// UGV navigation with the radio planner (WMG + RCAMP), run against the shortest-path
    /// baseline on the same world and seed; needs `[rcamp]` and `[radio]`.
    Rcamp,
    /// DoA evaluation (annex C §3.4): the mission runs once per estimator and the DoA reports
    /// are scored against the radio world's ground truth; needs `[radio]`.
    DoaEvaluation,
    /// Formation carrying: point robots track their slots on a CBP-RRT plan; needs `[formation]`.
    FormationCarry,
    /// Formation carrying with each robot's controller in its own process, the plan and the
    /// states over Zenoh, paced in real time; needs `[formation]` with `[formation.distributed]`.
    FormationCarryDistributed,
    /// The arm approaches a surface and holds a normal force; needs `[arm_touch]`.
    ArmTouch,
    /// A MAV picks an object and delivers it to the first goal, trial after trial; needs
    /// `[mav_pick]`.
    MavPick,
    /// X-View semantic localization (annex G), trial after trial, offline on the simulated
    /// district; needs `[xview]`.
    Xview,
    /// UAV–UGV map registration (annex F), trial after trial, offline on the simulated site;
    /// needs `[registration]`.
    Registration,
    /// Active tactile exploration of a table (annex D): the arm touches where the camera's
    /// cloud is uncertain, over CAN, case after case; needs `[explore]`.
    Explore,
    /// Deformability mapping (annex E): the arm pushes foams and the β-field is learned, case
    /// after case; needs `[deform]`.
    Deform,
    /// Teleoperation (annex C's maze): an operator drives from the web station over the Zenoh
    /// bridge, paced in real time; needs `[teleop]`.
    Teleop,
}

/// A planar pose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pose2 {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Heading, rad.
    #[serde(default)]
    pub yaw: f64,
}

/// A goal position.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Goal {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Reached within this distance, m.
    #[serde(default = "default_goal_tolerance")]
    pub tolerance_m: f64,
}

fn default_goal_tolerance() -> f64 {
    0.3
}

/// Simulation settings of the world.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimSettings {
    /// Odometry speed noise, standard deviation as a fraction of the speed.
    #[serde(default = "default_noise")]
    pub odometry_linear_noise: f64,
    /// Odometry yaw-rate noise, standard deviation as a fraction of the yaw rate.
    #[serde(default = "default_noise")]
    pub odometry_angular_noise: f64,
    /// How long the lock-step runner waits (wall time) for a planner answer before it lets the
    /// world go on, ms.
    #[serde(default = "default_reply_wait")]
    pub planner_reply_wait_ms: u64,
}

fn default_noise() -> f64 {
    // 1 % is what a well-calibrated tracked base shows on flat ground; enough to make the
    // estimator's drift visible, small enough for a 40 m mission to close on its goal.
    0.01
}

fn default_reply_wait() -> u64 {
    2_000
}

impl Default for SimSettings {
    fn default() -> Self {
        Self {
            odometry_linear_noise: default_noise(),
            odometry_angular_noise: default_noise(),
            planner_reply_wait_ms: default_reply_wait(),
        }
    }
}

/// Settings of the A* planner.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlannerSettings {
    /// Occupancy grid cell size, m.
    #[serde(default = "default_resolution")]
    pub resolution_m: f64,
    /// Extra margin beyond the robot radius, m.
    #[serde(default = "default_margin")]
    pub inflation_margin_m: f64,
}

fn default_resolution() -> f64 {
    0.1
}

fn default_margin() -> f64 {
    // Covers odometry drift over the demo's length and the follower's corner cutting.
    0.25
}

impl Default for PlannerSettings {
    fn default() -> Self {
        Self {
            resolution_m: default_resolution(),
            inflation_margin_m: default_margin(),
        }
    }
}

/// Faults injected into a simulated run.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Faults {
    /// Kill the planner process at this mission time, s.
    #[serde(default)]
    pub planner_kill_at_s: Option<f64>,
    /// Start it again at this mission time, s.
    #[serde(default)]
    pub planner_restart_at_s: Option<f64>,
    /// Odometry fails from this mission time, s.
    #[serde(default)]
    pub odometry_fail_from_s: Option<f64>,
    /// Odometry works again from this mission time, s.
    #[serde(default)]
    pub odometry_fail_until_s: Option<f64>,
}

/// The most cells the planner's occupancy grid may have (one byte each: 25 MB).
pub const MAX_GRID_CELLS: f64 = 25e6;

/// The longest a lock-step run waits for one planner answer, ms.
pub const MAX_REPLY_WAIT_MS: u64 = 600_000;

/// `name` names the run's folder and files: a plain file name, nothing that leaves `runs/`.
fn plain_file_name(name: &str) -> crate::Check {
    let ok = !name.is_empty()
        && name.len() <= 128
        && name != "."
        && name != ".."
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
    if ok {
        Ok(())
    } else {
        Err(format!(
            "must be a plain file name (1 to 128 ASCII letters, digits, '_', '-' or '.'), got {name:?}"
        ))
    }
}

impl MissionConfig {
    /// Checks every value's range; `Err((key, reason))` for the first that is out.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let mut v = Validator::new();
        v.check("name", plain_file_name(&self.name));
        v.check("duration_s", positive(self.duration_s));
        self.world.validate(&mut v);
        v.check(
            "world.bounds",
            self.world
                .bounds
                .grid_cells_within(self.planner.resolution_m, MAX_GRID_CELLS)
                .map_err(|n| {
                    format!(
                        "at planner.resolution_m = {} m the planner's grid would have {n:.3e} \
                         cells, more than {MAX_GRID_CELLS:e}: shrink the world or coarsen \
                         the grid",
                        self.planner.resolution_m
                    )
                }),
        );
        let diagonal = self.world.bounds.diagonal_m();
        self.can.validate(&mut v);
        v.check("start.x", finite(self.start.x));
        v.check("start.y", finite(self.start.y));
        v.check("start.yaw", finite(self.start.yaw));
        if !self.world.bounds.contains(self.start.x, self.start.y) {
            v.check("start", Err("lies outside world.bounds".into()));
        }
        if self.goals.is_empty() {
            v.check("goals", Err("must list at least one goal".into()));
        }
        for (i, g) in self.goals.iter().enumerate() {
            v.check(format!("goals[{i}].x"), finite(g.x));
            v.check(format!("goals[{i}].y"), finite(g.y));
            v.check(format!("goals[{i}].tolerance_m"), positive(g.tolerance_m));
            if g.tolerance_m >= diagonal {
                v.check(
                    format!("goals[{i}].tolerance_m"),
                    Err(format!(
                        "{} m is not smaller than the world's diagonal ({diagonal:.1} m): \
                         every position would reach the goal",
                        g.tolerance_m
                    )),
                );
            }
            if !self.world.bounds.contains(g.x, g.y) {
                v.check(
                    format!("goals[{i}]"),
                    Err("lies outside world.bounds".into()),
                );
            }
        }
        v.check(
            "sim.odometry_linear_noise",
            within(self.sim.odometry_linear_noise, 0.0, 1.0),
        );
        v.check(
            "sim.odometry_angular_noise",
            within(self.sim.odometry_angular_noise, 0.0, 1.0),
        );
        v.check(
            "planner.resolution_m",
            within(self.planner.resolution_m, 0.01, 5.0),
        );
        v.check(
            "planner.inflation_margin_m",
            within(self.planner.inflation_margin_m, 0.0, 10.0),
        );
        v.check(
            "sim.planner_reply_wait_ms",
            if (1..=MAX_REPLY_WAIT_MS).contains(&self.sim.planner_reply_wait_ms) {
                Ok(())
            } else {
                Err(format!(
                    "must be between 1 and {MAX_REPLY_WAIT_MS} ms, got {}",
                    self.sim.planner_reply_wait_ms
                ))
            },
        );
        let f = &self.faults;
        for (k, t) in [
            ("faults.planner_kill_at_s", f.planner_kill_at_s),
            ("faults.planner_restart_at_s", f.planner_restart_at_s),
            ("faults.odometry_fail_from_s", f.odometry_fail_from_s),
            ("faults.odometry_fail_until_s", f.odometry_fail_until_s),
        ] {
            if let Some(t) = t {
                v.check(k, non_negative(t));
            }
        }
        if let (Some(k), Some(r)) = (f.planner_kill_at_s, f.planner_restart_at_s)
            && r <= k
        {
            v.check(
                "faults.planner_restart_at_s",
                Err("must be after faults.planner_kill_at_s".into()),
            );
        }
        if f.planner_restart_at_s.is_some() && f.planner_kill_at_s.is_none() {
            v.check(
                "faults.planner_restart_at_s",
                Err("needs faults.planner_kill_at_s".into()),
            );
        }
        if let Some(r) = &self.rcamp {
            r.validate(&mut v);
            for (i, g) in r.survey.iter().enumerate() {
                if !self.world.bounds.contains(g.x, g.y) {
                    v.check(
                        format!("rcamp.survey[{i}]"),
                        Err("lies outside world.bounds".into()),
                    );
                }
            }
        }
        if self.kind == MissionKind::Rcamp && self.radio.as_ref().is_none_or(|r| r.aps.is_empty()) {
            v.check(
                "radio.aps",
                Err("a mission of kind rcamp needs at least one access point".into()),
            );
        }
        if self.kind == MissionKind::Rcamp && self.rcamp.is_none() {
            v.check(
                "rcamp",
                Err("a mission of kind rcamp needs an [rcamp] section".into()),
            );
        }
        if let Some(r) = &self.radio
            && let Err((key, reason)) = r.validate()
        {
            v.check(key, Err(reason));
        }
        if let Some(m) = &self.doa_matrix {
            m.validate(&mut v);
            for (i, p) in m.paths.iter().enumerate() {
                for (j, g) in p.goals.iter().enumerate() {
                    if !self.world.bounds.contains(g.x, g.y) {
                        v.check(
                            format!("doa_matrix.paths[{i}].goals[{j}]"),
                            Err("lies outside world.bounds".into()),
                        );
                    }
                }
            }
        }
        if self.kind == MissionKind::DoaEvaluation && self.radio.is_none() {
            v.check(
                "radio",
                Err("a mission of kind doa_evaluation needs a [radio] section".into()),
            );
        }
        if let Some(f) = &self.formation {
            f.validate(&mut v);
            if f.world_file.is_some()
                && !(self.world.circles.is_empty() && self.world.polygons.is_empty())
            {
                v.check(
                    "formation.world_file",
                    Err("the obstacles come from the world file: \
                         world.circles and world.polygons must be empty"
                        .into()),
                );
            }
            if !self.world.polygons.is_empty() {
                v.check(
                    "world.polygons",
                    Err("the formation planner handles circles only".into()),
                );
            }
        }
        if let Some(a) = &self.arm_touch {
            a.validate(&mut v);
        }
        if let Some(m) = &self.mav_pick {
            m.validate(&mut v);
        }
        if self.kind == MissionKind::MavPick && self.mav_pick.is_none() {
            v.check(
                "mav_pick",
                Err("a mission of kind mav_pick needs a [mav_pick] section".into()),
            );
        }
        if let Some(x) = &self.xview {
            x.validate(&mut v);
        }
        if self.kind == MissionKind::Xview && self.xview.is_none() {
            v.check(
                "xview",
                Err("a mission of kind xview needs an [xview] section".into()),
            );
        }
        if self.kind != MissionKind::Xview && self.xview.is_some() {
            v.check(
                "xview",
                Err("an [xview] section belongs to a mission of kind xview".into()),
            );
        }
        if let Some(r) = &self.registration {
            r.validate(&mut v);
        }
        if self.kind == MissionKind::Registration && self.registration.is_none() {
            v.check(
                "registration",
                Err("a mission of kind registration needs a [registration] section".into()),
            );
        }
        if self.kind != MissionKind::Registration && self.registration.is_some() {
            v.check(
                "registration",
                Err("a [registration] section belongs to a mission of kind registration".into()),
            );
        }
        for (kind, present, section) in [
            (MissionKind::Explore, self.explore.is_some(), "explore"),
            (MissionKind::Deform, self.deform.is_some(), "deform"),
            (MissionKind::Teleop, self.teleop.is_some(), "teleop"),
        ] {
            if self.kind == kind && !present {
                v.check(
                    section,
                    Err(format!(
                        "a mission of kind {section} needs a [{section}] section"
                    )),
                );
            }
            if self.kind != kind && present {
                v.check(
                    section,
                    Err(format!(
                        "a [{section}] section belongs to a mission of kind {section}"
                    )),
                );
            }
        }
        if let Some(e) = &self.explore {
            e.validate(&mut v);
        }
        if let Some(d) = &self.deform {
            d.validate(&mut v);
        }
        if let Some(t) = &self.teleop {
            t.validate(&mut v);
        }
        if self.kind == MissionKind::ArmTouch && self.arm_touch.is_none() {
            v.check(
                "arm_touch",
                Err("a mission of kind arm_touch needs an [arm_touch] section".into()),
            );
        }
        if self.kind == MissionKind::FormationCarry && self.formation.is_none() {
            v.check(
                "formation",
                Err("a mission of kind formation_carry needs a [formation] section".into()),
            );
        }
        let distributed = self.formation.as_ref().map(|f| f.distributed.is_some());
        match (self.kind, distributed) {
            (MissionKind::FormationCarryDistributed, None | Some(false)) => v.check(
                "formation.distributed",
                Err("a mission of kind formation_carry_distributed needs a [formation.distributed] section".into()),
            ),
            (k, Some(true)) if k != MissionKind::FormationCarryDistributed => v.check(
                "formation.distributed",
                Err("only a mission of kind formation_carry_distributed runs its robots in processes of their own".into()),
            ),
            _ => {}
        }
        v.finish()
    }

    /// Checks what depends on the robot (the start must leave room for its body).
    pub fn validate_against(&self, robot: &RobotConfig) -> Result<(), (String, String)> {
        let mut v = Validator::new();
        let r = robot.geometry.radius_m;
        for (i, c) in self.world.circles.iter().enumerate() {
            if (c.x - self.start.x).hypot(c.y - self.start.y) < c.r + r {
                v.check(
                    "start",
                    Err(format!("the robot's body overlaps world.circles[{i}]")),
                );
            }
        }
        for (i, p) in self.world.polygons.iter().enumerate() {
            let d = crate::world::Obstacle::Polygon(p.clone())
                .signed_distance(self.start.x, self.start.y);
            if d < r {
                v.check(
                    "start",
                    Err(format!("the robot's body overlaps world.polygons[{i}]")),
                );
            }
        }
        if let Some(r) = &self.radio
            && let Err((key, reason)) = r.validate_against(&robot.radio_or_default())
        {
            v.check(key, Err(reason));
        }
        if let Some(f) = &self.formation {
            f.validate_against(&robot.limits, &mut v);
        }
        if self.arm_touch.is_some() && (robot.arm.is_none() || robot.force_sensor.is_none()) {
            v.check(
                "arm_touch",
                Err("the robot file has no [arm] or no [force_sensor]".into()),
            );
        }
        v.finish()
    }
}
