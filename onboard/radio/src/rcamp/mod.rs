//! RCAMP, the Resilient Communication-Aware Motion Planner (annex B §III-C, §1.3.3): a
//! randomized A* over the traversable map whose step cost (eq. 12) weighs traversability (π1)
//! and predicted RSS (π2); its hierarchical variant that keeps the predicted RSS above RSS_min;
//! global and local planners with replanning; and self-repair on link loss.
//!
//! Every search is seeded (ChaCha8) and deterministic for a seed. The same search without π2 is
//! the shortest-path baseline ("PP" in annex B §V).

mod cost;
mod planner;
mod repair;
mod search;
#[cfg(test)]
mod tests;

use serde::{Deserialize, Serialize};

pub use planner::{Rcamp, ReplanReason, Replanner, Step};
pub use repair::{RepairConfig, RepairPlan, RepairTarget, self_repair};

use crate::geom::Point;

/// What a search minimises.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Objective {
    /// The baseline: eq. 12 with π2 = 1 (traversability and distance only).
    ShortestPath,
    /// Eq. 12 with both π1 and π2 (annex B).
    Rcamp,
    /// §1.3.3 hierarchical optimisation: every point of the path has predicted RSS ≥ RSS_min
    /// (a hard constraint), and among those paths eq. 12 with π1 only is minimised.
    Hierarchical {
        /// Minimum predicted RSS along the path, dBm.
        rss_min_dbm: f64,
    },
}

/// Weights of the eq. 12 cost.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CostConfig {
    /// λ_t, weight of the normalised traversability cost π1.
    pub lambda_t: f64,
    /// λ_r, weight of the normalised RSS cost π2.
    pub lambda_r: f64,
    /// τ, decay time of π2, s.
    pub tau_s: f64,
    /// Planning time charged per expansion, s: t in e^(-t/τ) counts expansions rather than
    /// reading a clock, so that a plan is deterministic for a seed.
    pub expansion_time_s: f64,
    /// ε of eq. 12.
    pub epsilon: f64,
    /// [rss_min, rss_max] of eq. 12, dBm; None samples the field over the map.
    pub rss_range_dbm: Option<[f64; 2]>,
    /// Standard deviations subtracted from the mean for the hierarchical constraint and for
    /// self-repair targets (0: the mean, as §1.3.3 states it).
    pub confidence_sigmas: f64,
    /// The hierarchical constraint does not apply within this distance of the start and the
    /// goal, m: the robot is where it is and must go where it is sent, whatever the map
    /// predicts there; without it an unexplored goal makes every path infeasible (0: off).
    pub endpoint_exempt_m: f64,
}

impl Default for CostConfig {
    /// λ_t = 1 and λ_r = 4 make a dead zone cost up to five times open, connected ground, which
    /// in our scenario tests is enough to pay a 25 % detour; τ = 5 s at 10 µs per expansion
    /// (benches/rcamp.rs measures 10-15 µs) decays π2 after ~500 000 expansions, far beyond
    /// the default budget, so it only matters for long searches as annex B intends.
    fn default() -> Self {
        Self {
            lambda_t: 1.0,
            lambda_r: 4.0,
            tau_s: 5.0,
            expansion_time_s: 1e-5,
            epsilon: 1e-6,
            rss_range_dbm: None,
            confidence_sigmas: 0.0,
            endpoint_exempt_m: 0.0,
        }
    }
}

/// Tree expansion of the randomized A*.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SearchConfig {
    /// Expansions before the search gives up.
    pub max_expansions: usize,
    /// Children drawn per expansion.
    pub children_per_expansion: usize,
    /// Smallest neighbourhood radius δ(n), m.
    pub min_step_m: f64,
    /// Largest neighbourhood radius δ(n), m.
    pub max_step_m: f64,
    /// A child closer than this to a visited node (kd-tree) is dropped, m.
    pub node_spacing_m: f64,
    /// The goal is joined from any node closer than this (or than δ(n)), m.
    pub goal_tolerance_m: f64,
    /// Step along segments for collision and RSS checks, m.
    pub check_step_m: f64,
    /// A start or goal this close to the traversable map is moved onto it, m.
    pub snap_radius_m: f64,
}

impl Default for SearchConfig {
    /// Values we chose for a 0.8 m UGV on 0.25 m grids: steps of 0.5-2.5 m (δ is the clearance,
    /// annex B), 6 children, nodes at least 0.35 m apart, checks every 0.1 m.
    fn default() -> Self {
        Self {
            max_expansions: 40_000,
            children_per_expansion: 6,
            min_step_m: 0.5,
            max_step_m: 2.5,
            node_spacing_m: 0.35,
            goal_tolerance_m: 0.5,
            check_step_m: 0.1,
            snap_radius_m: 1.0,
        }
    }
}

/// The local planner's neighbourhood (annex B §III-C.3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LocalConfig {
    /// The local search stays within this distance of the robot, m.
    pub window_radius_m: f64,
    /// The local goal is the first global waypoint at least this far along, m.
    pub lookahead_m: f64,
    /// Replan globally after this many radio-map versions (0: only when invalid).
    pub replan_radio_versions: u64,
}

impl Default for LocalConfig {
    /// A window about a laser scan's reliable range indoors (8 m), a 5 m lookahead, and a
    /// global replan every 25 radio-map changes (about 12 m of travel at 0.5 m spacing).
    fn default() -> Self {
        Self {
            window_radius_m: 8.0,
            lookahead_m: 5.0,
            replan_radio_versions: 25,
        }
    }
}

/// Everything RCAMP needs besides the maps.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct RcampConfig {
    /// Step cost.
    pub cost: CostConfig,
    /// Tree expansion.
    pub search: SearchConfig,
    /// Local planner.
    pub local: LocalConfig,
    /// Seed of every search.
    pub seed: u64,
}

/// A planned path.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Waypoints from start to goal, m.
    pub waypoints: Vec<Point>,
    /// Total cost J of eq. 11.
    pub cost: f64,
    /// Path length, m.
    pub length_m: f64,
    /// Nodes expanded.
    pub expansions: usize,
    /// Nodes in the tree.
    pub nodes: usize,
    /// What was minimised.
    pub objective: Objective,
}

/// Why no plan came out.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// A coordinate was not finite or a setting was out of range.
    #[error("planner input: {0}")]
    Invalid(String),
    /// The start is not on (or near) the traversable map.
    #[error("start ({}, {}) is not traversable", .0[0], .0[1])]
    StartBlocked(Point),
    /// The goal is not on (or near) the traversable map.
    #[error("goal ({}, {}) is not traversable", .0[0], .0[1])]
    GoalBlocked(Point),
    /// The goal's predicted RSS is below RSS_min.
    #[error("goal ({}, {}) has predicted RSS {rss_dbm:.1} dBm < RSS_min {rss_min_dbm:.1} dBm", .goal[0], .goal[1])]
    GoalBelowRssMin {
        /// The goal.
        goal: Point,
        /// Its predicted RSS, dBm.
        rss_dbm: f64,
        /// The minimum asked for, dBm.
        rss_min_dbm: f64,
    },
    /// The search ran out of expansions or of tree.
    #[error("no path for {objective:?} after {expansions} expansions")]
    NoPath {
        /// The objective searched.
        objective: Objective,
        /// Expansions done.
        expansions: usize,
    },
}
