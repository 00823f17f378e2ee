//! The `[formation]` mission section: five (or up to eight) point robots carry an object in a
//! formation along a CBP-RRT plan (annex A, §1.3.1), for the `formation_carry` task set.
//!
//! The virtual structure starts at the mission's `start` and ends at its first goal (heading
//! `goal_yaw_rad`). Obstacles are the mission's `world.circles` (CBP handles circles only), or,
//! with `world_file`, the obstacles of an `onboard formation plan` world JSON (then the
//! mission's `world.circles` and `world.polygons` must be empty so there is one truth).

use serde::{Deserialize, Serialize};

use crate::{Validator, finite, positive, within};

/// The most robots a formation has: the controller's task list holds eight tasks, a setpoint
/// task, one tracker per robot and the safety task (`controller::formation::MAX_ROBOTS`).
pub const MAX_ROBOTS: usize = 6;

/// Which SELECT_INPUT the planner uses (annex A).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FormationMethod {
    /// CBP-RRT.
    Cbp,
    /// LI-RRT (the baseline).
    Li,
}

/// Which RRT grows the tree (annex A remark 3.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FormationVariant {
    /// Algorithm 1.
    Rrt,
    /// Bidirectional RRT.
    Birrt,
    /// RRT*.
    Rrtstar,
}

/// Planner settings of the formation planner process.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FormationPlanner {
    /// SELECT_INPUT method.
    #[serde(default = "default_method")]
    pub method: FormationMethod,
    /// RRT variant.
    #[serde(default = "default_variant")]
    pub variant: FormationVariant,
    /// Seed of the tree's sampler.
    #[serde(default)]
    pub seed: u64,
    /// Most nodes of the tree.
    #[serde(default = "default_max_nodes")]
    pub max_nodes: usize,
    /// Largest virtual-structure speed, m/s (the QP's bound on u_vs).
    #[serde(default = "default_vs_speed")]
    pub vs_max_speed_mps: f64,
    /// Largest virtual-structure turn rate, rad/s (the QP's bound on ω_vs).
    #[serde(default = "default_vs_turn")]
    pub vs_max_turn_radps: f64,
}

fn default_method() -> FormationMethod {
    FormationMethod::Cbp
}
fn default_variant() -> FormationVariant {
    FormationVariant::Rrt
}
fn default_max_nodes() -> usize {
    20_000
}
fn default_vs_speed() -> f64 {
    0.5
}
fn default_vs_turn() -> f64 {
    0.5
}

impl Default for FormationPlanner {
    fn default() -> Self {
        Self {
            method: default_method(),
            variant: default_variant(),
            seed: 0,
            max_nodes: default_max_nodes(),
            vs_max_speed_mps: default_vs_speed(),
            vs_max_turn_radps: default_vs_turn(),
        }
    }
}

/// Limits of each robot's jerk-limited setpoints (Ruckig), and of the timed path.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetpointLimits {
    /// Speed, m/s (per axis in Ruckig; the planner times slots to `slot_speed_fraction` of it).
    pub max_velocity_mps: f64,
    /// Acceleration, m/s².
    pub max_acceleration_mps2: f64,
    /// Jerk, m/s³.
    pub max_jerk_mps3: f64,
}

/// The `[formation]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FormationMission {
    /// Formation offsets d_i in the virtual structure's frame, `[x, y]` m, one per robot.
    pub offsets: Vec<[f64; 2]>,
    /// Radius of each robot's disc, m (clearance and collisions are measured from it).
    pub robot_radius_m: f64,
    /// Least distance the planner keeps between a robot's centre and an obstacle surface, m;
    /// must exceed `robot_radius_m` so that the disc keeps a margin.
    pub clearance_m: f64,
    /// Heading of the virtual structure at the goal, rad.
    #[serde(default)]
    pub goal_yaw_rad: f64,
    /// An `onboard formation plan` world JSON whose obstacles replace `world.circles`,
    /// relative to the mission file.
    #[serde(default)]
    pub world_file: Option<String>,
    /// Setpoint limits of every robot (must be within the robot file's limits).
    pub limits: SetpointLimits,
    /// The timed path keeps every slot's speed at or below this fraction of
    /// `limits.max_velocity_mps`, so the trackers have room to catch up.
    #[serde(default = "default_slot_fraction")]
    pub slot_speed_fraction: f64,
    /// Position gain of each robot's tracker, 1/s².
    #[serde(default = "default_kp")]
    pub kp: f64,
    /// Velocity gain of each robot's tracker, 1/s.
    #[serde(default = "default_kd")]
    pub kd: f64,
    /// Standard deviation of the simulated position measurement, m.
    #[serde(default = "default_position_noise")]
    pub position_noise_m: f64,
    /// Standard deviation of the simulated velocity measurement, m/s.
    #[serde(default = "default_velocity_noise")]
    pub velocity_noise_mps: f64,
    /// Every robot within this distance of its final slot (and slower than 0.05 m/s) is the goal, m.
    #[serde(default = "default_goal_tolerance")]
    pub goal_tolerance_m: f64,
    /// The mission fails when a robot strays farther than this from its slot on the planned
    /// path at the same time (the formation error), m.
    #[serde(default = "default_error_limit")]
    pub formation_error_limit_m: f64,
    /// The formation planner.
    #[serde(default)]
    pub planner: FormationPlanner,
    /// Each robot's controller in its own process (kind `formation_carry_distributed`).
    #[serde(default)]
    pub distributed: Option<DistributedTeam>,
}

/// A distributed formation (`[formation.distributed]`): every robot's controller in its own
/// process with its own iceoryx2 namespace and bridge, as on one computer per robot; the
/// coordinator (the process started with the mission) plans, sends the plan with a common start
/// time over Zenoh, and watches the robots' states.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DistributedTeam {
    /// Each robot's name (its iceoryx2 robot name and Zenoh key), one per `formation.offsets`.
    pub members: Vec<String>,
    /// The bridge file every robot runs, relative to the mission file (each robot's name and
    /// the coordinator's endpoint are given on its command line).
    pub bridge: String,
    /// The motion starts this long after the coordinator sends the plan, s: time for the plan
    /// to reach every robot and its trajectory thread to make the first setpoints.
    #[serde(default = "default_start_lead")]
    pub start_lead_s: f64,
    /// A robot silent (no state over Zenoh) for longer than this is reported lost, s.
    #[serde(default = "default_state_timeout")]
    pub state_timeout_s: f64,
}

fn default_start_lead() -> f64 {
    2.0
}

fn default_state_timeout() -> f64 {
    1.0
}

impl DistributedTeam {
    fn validate(&self, robots: usize, v: &mut Validator) {
        if self.members.len() != robots {
            v.check(
                "formation.distributed.members",
                Err(format!(
                    "one name per formation.offsets ({robots}), got {}",
                    self.members.len()
                )),
            );
        }
        for (i, m) in self.members.iter().enumerate() {
            let ok = !m.is_empty()
                && m.chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
            if !ok {
                v.check(
                    format!("formation.distributed.members[{i}]"),
                    Err(format!(
                        "{m:?}: must be letters, digits, `_` or `-` (it is part of service names and Zenoh keys)"
                    )),
                );
            }
            if self.members[..i].contains(m) {
                v.check(
                    format!("formation.distributed.members[{i}]"),
                    Err(format!("{m:?} is listed twice")),
                );
            }
        }
        if self.bridge.trim().is_empty() {
            v.check(
                "formation.distributed.bridge",
                Err("must not be empty".into()),
            );
        }
        v.check(
            "formation.distributed.start_lead_s",
            within(self.start_lead_s, 0.1, 60.0),
        );
        v.check(
            "formation.distributed.state_timeout_s",
            within(self.state_timeout_s, 0.05, 60.0),
        );
    }
}

fn default_slot_fraction() -> f64 {
    0.8
}
fn default_kp() -> f64 {
    16.0
}
fn default_kd() -> f64 {
    8.0
}
fn default_position_noise() -> f64 {
    0.002
}
fn default_velocity_noise() -> f64 {
    0.005
}
fn default_goal_tolerance() -> f64 {
    0.05
}
fn default_error_limit() -> f64 {
    // Half the 0.3 m disc clearance the shipped mission's plan keeps.
    0.15
}

impl FormationMission {
    /// Checks every value's range into `v`, with keys under `formation.`.
    pub(crate) fn validate(&self, v: &mut Validator) {
        if self.offsets.is_empty() {
            v.check(
                "formation.offsets",
                Err("must list at least one robot".into()),
            );
        }
        if self.offsets.len() > MAX_ROBOTS {
            v.check(
                "formation.offsets",
                Err(format!(
                    "at most {MAX_ROBOTS} robots, got {}",
                    self.offsets.len()
                )),
            );
        }
        for (i, d) in self.offsets.iter().enumerate() {
            v.check(
                format!("formation.offsets[{i}]"),
                finite(d[0]).and(finite(d[1])),
            );
        }
        v.check("formation.robot_radius_m", positive(self.robot_radius_m));
        v.check("formation.clearance_m", positive(self.clearance_m));
        if self.clearance_m <= self.robot_radius_m {
            v.check(
                "formation.clearance_m",
                Err(format!(
                    "must exceed formation.robot_radius_m ({}), got {}",
                    self.robot_radius_m, self.clearance_m
                )),
            );
        }
        for i in 0..self.offsets.len() {
            for j in i + 1..self.offsets.len() {
                let (a, b) = (self.offsets[i], self.offsets[j]);
                if (a[0] - b[0]).hypot(a[1] - b[1]) < 2.0 * self.robot_radius_m {
                    v.check(
                        format!("formation.offsets[{j}]"),
                        Err(format!(
                            "its disc overlaps formation.offsets[{i}] (robot_radius_m {})",
                            self.robot_radius_m
                        )),
                    );
                }
            }
        }
        v.check("formation.goal_yaw_rad", finite(self.goal_yaw_rad));
        if let Some(f) = &self.world_file
            && f.trim().is_empty()
        {
            v.check("formation.world_file", Err("must not be empty".into()));
        }
        let l = &self.limits;
        v.check(
            "formation.limits.max_velocity_mps",
            positive(l.max_velocity_mps),
        );
        v.check(
            "formation.limits.max_acceleration_mps2",
            positive(l.max_acceleration_mps2),
        );
        v.check("formation.limits.max_jerk_mps3", positive(l.max_jerk_mps3));
        v.check(
            "formation.slot_speed_fraction",
            within(self.slot_speed_fraction, 0.1, 1.0),
        );
        v.check("formation.kp", positive(self.kp));
        v.check("formation.kd", positive(self.kd));
        v.check(
            "formation.position_noise_m",
            within(self.position_noise_m, 0.0, 0.1),
        );
        v.check(
            "formation.velocity_noise_mps",
            within(self.velocity_noise_mps, 0.0, 0.1),
        );
        v.check(
            "formation.goal_tolerance_m",
            positive(self.goal_tolerance_m),
        );
        if let Some(d) = &self.distributed {
            d.validate(self.offsets.len(), v);
        }
        let p = &self.planner;
        if p.max_nodes == 0 {
            v.check("formation.planner.max_nodes", Err("must be > 0".into()));
        }
        v.check(
            "formation.planner.vs_max_speed_mps",
            positive(p.vs_max_speed_mps),
        );
        v.check(
            "formation.planner.vs_max_turn_radps",
            positive(p.vs_max_turn_radps),
        );
    }

    /// Checks what depends on the robot file: the setpoint limits must be within the robot's.
    pub(crate) fn validate_against(&self, limits: &crate::robot::Limits, v: &mut Validator) {
        let l = &self.limits;
        if l.max_velocity_mps > limits.max_linear_mps {
            v.check(
                "formation.limits.max_velocity_mps",
                Err(format!(
                    "exceeds the robot's limits.max_linear_mps ({})",
                    limits.max_linear_mps
                )),
            );
        }
        if l.max_acceleration_mps2 > limits.max_linear_accel_mps2 {
            v.check(
                "formation.limits.max_acceleration_mps2",
                Err(format!(
                    "exceeds the robot's limits.max_linear_accel_mps2 ({})",
                    limits.max_linear_accel_mps2
                )),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn good() -> FormationMission {
        FormationMission {
            offsets: vec![
                [0.0, 0.0],
                [1.0, 1.0],
                [-1.0, 1.0],
                [-1.0, -1.0],
                [1.0, -1.0],
            ],
            robot_radius_m: 0.3,
            clearance_m: 0.5,
            goal_yaw_rad: 0.0,
            world_file: None,
            limits: SetpointLimits {
                max_velocity_mps: 0.9,
                max_acceleration_mps2: 0.7,
                max_jerk_mps3: 2.0,
            },
            slot_speed_fraction: 0.8,
            kp: 16.0,
            kd: 8.0,
            position_noise_m: 0.002,
            velocity_noise_mps: 0.005,
            goal_tolerance_m: 0.05,
            formation_error_limit_m: 0.15,
            planner: FormationPlanner::default(),
            distributed: None,
        }
    }

    fn check(f: &FormationMission) -> Result<(), (String, String)> {
        let mut v = Validator::new();
        f.validate(&mut v);
        v.finish()
    }

    #[test]
    fn a_good_section_passes_and_bad_values_name_their_key() {
        assert_eq!(check(&good()), Ok(()));
        let mut f = good();
        f.clearance_m = 0.2;
        assert_eq!(check(&f).expect_err("clearance").0, "formation.clearance_m");
        let mut f = good();
        f.offsets[1] = [0.1, 0.1];
        let e = check(&f).expect_err("overlap");
        assert_eq!(e.0, "formation.offsets[1]");
        assert!(e.1.contains("overlaps formation.offsets[0]"), "{}", e.1);
        let mut f = good();
        f.limits.max_jerk_mps3 = f64::NAN;
        assert_eq!(
            check(&f).expect_err("jerk").0,
            "formation.limits.max_jerk_mps3"
        );
        let mut f = good();
        f.offsets = vec![[0.0, 0.0]; 0];
        assert_eq!(check(&f).expect_err("empty").0, "formation.offsets");
        let mut f = good();
        f.planner.max_nodes = 0;
        assert_eq!(
            check(&f).expect_err("nodes").0,
            "formation.planner.max_nodes"
        );
    }

    #[test]
    fn a_distributed_team_names_one_valid_robot_per_slot() {
        let team = |names: &[&str]| {
            let mut f = good();
            f.distributed = Some(DistributedTeam {
                members: names.iter().map(|n| n.to_string()).collect(),
                bridge: "../bridge/formation_member.toml".into(),
                start_lead_s: 2.0,
                state_timeout_s: 1.0,
            });
            check(&f)
        };
        assert_eq!(team(&["c0", "c1", "c2", "c3", "c4"]), Ok(()));
        let e = team(&["c0", "c1", "c2", "c3"]).expect_err("one short");
        assert_eq!(e.0, "formation.distributed.members");
        assert!(
            e.1.contains("one name per formation.offsets (5), got 4"),
            "{}",
            e.1
        );
        let e = team(&["c0", "c1", "c2", "c3", "c/4"]).expect_err("bad name");
        assert_eq!(e.0, "formation.distributed.members[4]");
        let e = team(&["c0", "c1", "c2", "c1", "c4"]).expect_err("twice");
        assert_eq!(e.0, "formation.distributed.members[3]");
        assert!(e.1.contains("twice"), "{}", e.1);
    }

    #[test]
    fn limits_beyond_the_robot_are_rejected() {
        let robot = crate::robot::Limits {
            max_linear_mps: 0.5,
            max_angular_radps: 1.0,
            max_linear_accel_mps2: 1.0,
            max_angular_accel_radps2: 1.0,
        };
        let mut v = Validator::new();
        good().validate_against(&robot, &mut v);
        assert_eq!(
            v.finish().expect_err("too fast").0,
            "formation.limits.max_velocity_mps"
        );
    }
}
