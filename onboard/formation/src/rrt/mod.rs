//! Algorithm 1 of annex A (GENERATE_RRT) with SELECT_INPUT by linear interpolation (LI-RRT) or
//! by linear interpolation then CBP (CBP-RRT), and the variants of remark 3.1.

mod bidir;
mod report;
mod sampler;
mod single;
mod steer;
mod tree;

pub use report::{PlanResult, PlanTree};

use crate::cbp::CbpConfig;
use crate::scene::Scene;
use crate::world::World;
use serde::{Deserialize, Serialize};

/// How SELECT_INPUT moves the formation between nodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// CBP-RRT: linear interpolation when it is collision free, otherwise CBP.
    Cbp,
    /// LI-RRT: linear interpolation with collision checking only.
    Li,
}

impl Method {
    /// The short name used in tables ("cbp", "li").
    pub fn name(self) -> &'static str {
        match self {
            Method::Cbp => "cbp",
            Method::Li => "li",
        }
    }
}

/// Which member of the RRT family grows the tree (annex A remark 3.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Variant {
    /// Algorithm 1 with goal sampling every N-th sample.
    Rrt,
    /// Bidirectional RRT: trees from start and goal, each new node pulls the other tree.
    BiRrt,
    /// RRT* with choose-parent and rewiring by exact linear connections.
    RrtStar,
}

/// Planner parameters; the defaults are annex A §IV.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlanConfig {
    /// SELECT_INPUT method.
    pub method: Method,
    /// RRT variant.
    pub variant: Variant,
    /// Every `goal_every`-th sample is the goal (annex A §IV: N = 20; 0 = never).
    pub goal_every: usize,
    /// Success when a new node is within this (x, y, θ) distance of the goal (annex A §IV: 0.01).
    pub goal_tolerance: f64,
    /// Most samples (iterations) drawn, so also most nodes (annex A §IV: 200 000).
    pub max_nodes: usize,
    /// Virtual-structure samples are drawn from the box around start, goal and obstacle centres
    /// grown by this margin, m; `None` grows it by the formation's reach (the largest ‖d_i‖),
    /// which is the set of virtual-structure positions from which some robot can touch the box.
    pub sample_margin_m: Option<f64>,
    /// Seed of the sampler (ChaCha8).
    pub seed: u64,
    /// CBP and motion parameters (step, horizon, speed limits).
    pub cbp: CbpConfig,
    /// RRT*: neighbours within this (x, y, θ) radius are tried as parents and rewired.
    pub star_radius: f64,
    /// RRT*: at most this many nearest neighbours are tried.
    pub star_neighbours: usize,
    /// Whether the result carries the trees (for drawing); off saves memory in experiments.
    pub keep_tree: bool,
    /// Wall-time budget of one plan, s; the search stops unsuccessful when it is spent
    /// (`None`: only `max_nodes` bounds it).
    #[serde(default)]
    pub time_limit_s: Option<f64>,
}

impl Default for PlanConfig {
    fn default() -> Self {
        Self {
            method: Method::Cbp,
            variant: Variant::Rrt,
            goal_every: 20,
            goal_tolerance: 0.01,
            max_nodes: 200_000,
            // Annex A does not say where RANDOM_STATE samples. The start itself puts robots
            // √2 m outside the obstacle square, so we sample wherever the formation can
            // overlap the square (see the crate's report for the measured effect of 0 m).
            sample_margin_m: None,
            seed: 0,
            cbp: CbpConfig::default(),
            // Chosen: 2 in the metric is within what one 5 s horizon covers at 0.5 m/s and
            // 0.5 rad/s (2.5), so a linear connection never needs two horizons; 10 neighbours
            // keep each rewiring round cheap.
            star_radius: 2.0,
            star_neighbours: 10,
            keep_tree: true,
            time_limit_s: None,
        }
    }
}

impl PlanConfig {
    /// True when the time budget is spent (looked at every 64 iterations: reading the clock
    /// costs little, but nothing is gained by reading it more often).
    pub(crate) fn out_of_time(&self, iterations: usize, t0: std::time::Instant) -> bool {
        self.time_limit_s
            .is_some_and(|l| iterations.is_multiple_of(64) && t0.elapsed().as_secs_f64() >= l)
    }

    /// Checks the parameters; the error names the field.
    pub fn validate(&self) -> Result<(), String> {
        if let Some(l) = self.time_limit_s
            && !(l.is_finite() && l > 0.0)
        {
            return Err(format!("time_limit_s must be finite and > 0, got {l}"));
        }
        self.cbp.validate()?;
        if !(self.goal_tolerance.is_finite() && self.goal_tolerance > 0.0) {
            return Err(format!(
                "goal_tolerance must be finite and > 0, got {}",
                self.goal_tolerance
            ));
        }
        if self.max_nodes == 0 {
            return Err("max_nodes must be > 0".into());
        }
        if let Some(m) = self.sample_margin_m
            && !(m.is_finite() && m >= 0.0)
        {
            return Err(format!("sample_margin_m must be finite and >= 0, got {m}"));
        }
        if !(self.star_radius.is_finite() && self.star_radius >= 0.0) {
            return Err(format!(
                "star_radius must be finite and >= 0, got {}",
                self.star_radius
            ));
        }
        Ok(())
    }
}

/// Why planning could not start (not finding a path is a result, not an error).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// The world is unusable.
    #[error("invalid world: {0}")]
    World(String),
    /// The configuration is unusable.
    #[error("invalid planner configuration: {0}")]
    Config(String),
}

/// Plans a formation motion from the world's start to its goal.
pub fn plan(world: &World, config: &PlanConfig) -> Result<PlanResult, PlanError> {
    let scene = Scene::new(world.clone()).map_err(PlanError::World)?;
    plan_scene(&scene, config)
}

/// [`plan`] on a scene that is already built.
pub fn plan_scene(scene: &Scene, config: &PlanConfig) -> Result<PlanResult, PlanError> {
    config.validate().map_err(PlanError::Config)?;
    Ok(match config.variant {
        Variant::Rrt | Variant::RrtStar => single::grow(scene, config),
        Variant::BiRrt => bidir::grow(scene, config),
    })
}

#[cfg(test)]
mod tests;
