//! The `[rcamp]` mission section: communication-aware navigation with the radio planner
//! (annex B, §1.3.3). Obstacles come from the mission's `world`; the radio world from `[radio]`.

use serde::{Deserialize, Serialize};

use crate::mission::Goal;
use crate::{Validator, finite, positive, within};

/// What the radio planner minimises on the way to the mission's goals.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RcampObjective {
    /// Annex B eq. 12: traversability and predicted RSS.
    Rcamp,
    /// §1.3.3: every point of the path predicted at least `rss_min_dbm`.
    Hierarchical,
}

/// The radio map's mean function (issue 10).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum MapMean {
    /// Annex B eq. 6: a constant C; unexplored ground is the prior.
    Constant,
    /// The log-distance model with the AP, its power, η and the loss per wall of the robot's
    /// map learned from the samples; the GRF models the residuals. It extrapolates.
    #[default]
    PathLoss,
}

/// A terrain patch that is traversable at a cost (annex B eq. 10 stand-in).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TerrainPatch {
    /// Centre x, m.
    pub x: f64,
    /// Centre y, m.
    pub y: f64,
    /// Radius, m.
    pub r: f64,
    /// Surface class.
    pub class: PatchClass,
}

/// Surface classes of [`TerrainPatch`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PatchClass {
    /// Grass: slower, slightly rough.
    Grass,
    /// Rubble: rough, costly.
    Rubble,
}

/// The `[rcamp]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RcampMission {
    /// Objective of the communication-aware run (the baseline is always the shortest path).
    #[serde(default = "default_objective")]
    pub objective: RcampObjective,
    /// RSS_min of the hierarchical objective and of self-repair targets, dBm.
    #[serde(default = "default_rss_min")]
    pub rss_min_dbm: f64,
    /// Standard deviations of the radio map's prediction subtracted from its mean before it is
    /// compared with `rss_min_dbm` (hierarchical constraint and repair targets): where the map
    /// has no data the prediction is its prior, and only data can vouch for coverage.
    #[serde(default = "default_sigmas")]
    pub confidence_sigmas: f64,
    /// The hierarchical constraint is waived this close to the robot and to the goal, m.
    #[serde(default = "default_exempt")]
    pub endpoint_exempt_m: f64,
    /// Noise σ_n of the radio map's readings, dB, given rather than fitted: annex B fits
    /// [C, σ_c, σ_w] only, and fitting σ_n too let it swallow the signal (σ_c at its 0.3 dB
    /// floor: a flat, falsely certain map).
    #[serde(default = "default_noise_db")]
    pub map_noise_db: f64,
    /// Smallest kernel amplitude σ_c the radio map may fit, dB. RSS over a site varies by tens
    /// of dB; a layer whose samples all lie near its AP otherwise fits a flat field (σ_c at the
    /// optimiser's 0.3 dB floor) that is falsely certain far from its samples.
    #[serde(default = "default_min_sigma_c")]
    pub map_min_sigma_c_db: f64,
    /// The radio map's mean function.
    #[serde(default)]
    pub map_mean: MapMean,
    /// Whether the communication-aware run repairs a lost link itself (annex B "self-recovery").
    #[serde(default = "default_true")]
    pub self_repair: bool,
    /// Waypoints the operator drives first, before the goals (the "brief exploration step" of
    /// annex B §V, teleoperated-style: shortest paths, the same in both runs).
    #[serde(default)]
    pub survey: Vec<Goal>,
    /// Whether losing the link ends the survey (teleoperation needs the link; annex B
    /// scenario 3). Otherwise the survey is an earlier exploration sortie driven to its end.
    #[serde(default)]
    pub survey_ends_on_link_loss: bool,
    /// Terrain cell size of the planner's traversability map, m.
    #[serde(default = "default_resolution")]
    pub terrain_resolution_m: f64,
    /// Costly but traversable patches.
    #[serde(default)]
    pub terrain: Vec<TerrainPatch>,
    /// Radio samples between two global replans of the communication-aware run (0: never).
    #[serde(default = "default_replan_every")]
    pub replan_every_samples: u64,
    /// Seed of the randomized A*; the mission seed when absent.
    #[serde(default)]
    pub planner_seed: Option<u64>,
}

fn default_objective() -> RcampObjective {
    RcampObjective::Rcamp
}

fn default_rss_min() -> f64 {
    // 5 dB above the default -85 dBm connection threshold: our margin for fading.
    -80.0
}

fn default_sigmas() -> f64 {
    // A one-sided 97.7 % bound. With one sigma, the prior far from any sample (C - σ_c, with C
    // fitted to mostly strong readings) came out at RSS_min itself and let unexplored ground in.
    2.0
}

fn default_exempt() -> f64 {
    // About the local planner's 5 m lookahead: the last stretch to an unexplored goal.
    5.0
}

fn default_noise_db() -> f64 {
    // Samples of a moving robot: Nakagami fading (about 2-5 dB for m = 3 to 1) and the
    // adapter's 1 dB.
    4.0
}

fn default_min_sigma_c() -> f64 {
    8.0
}

fn default_true() -> bool {
    true
}

fn default_resolution() -> f64 {
    0.25
}

fn default_replan_every() -> u64 {
    // 5 s of samples at 5 Hz: the map changes noticeably over ~4 m of travel.
    25
}

impl RcampMission {
    pub(crate) fn validate(&self, v: &mut Validator) {
        v.check("rcamp.rss_min_dbm", within(self.rss_min_dbm, -120.0, 0.0));
        v.check(
            "rcamp.confidence_sigmas",
            within(self.confidence_sigmas, 0.0, 5.0),
        );
        v.check(
            "rcamp.endpoint_exempt_m",
            within(self.endpoint_exempt_m, 0.0, 100.0),
        );
        v.check("rcamp.map_noise_db", within(self.map_noise_db, 0.1, 20.0));
        v.check(
            "rcamp.map_min_sigma_c_db",
            within(self.map_min_sigma_c_db, 0.3, 60.0),
        );
        v.check(
            "rcamp.terrain_resolution_m",
            within(self.terrain_resolution_m, 0.05, 2.0),
        );
        for (i, g) in self.survey.iter().enumerate() {
            v.check(format!("rcamp.survey[{i}].x"), finite(g.x));
            v.check(format!("rcamp.survey[{i}].y"), finite(g.y));
            v.check(
                format!("rcamp.survey[{i}].tolerance_m"),
                positive(g.tolerance_m),
            );
        }
        for (i, p) in self.terrain.iter().enumerate() {
            v.check(format!("rcamp.terrain[{i}].x"), finite(p.x));
            v.check(format!("rcamp.terrain[{i}].y"), finite(p.y));
            v.check(format!("rcamp.terrain[{i}].r"), positive(p.r));
        }
    }
}
