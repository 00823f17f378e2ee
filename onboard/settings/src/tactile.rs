//! The tactile missions: `[explore]` (kind `explore`, annex D: active tactile exploration of a
//! table with holes, reflective patches and occluding boxes) and `[deform]` (kind `deform`,
//! annex E: the deformability map of foams pushed by the arm).
//!
//! Both run each scenario case over `runs` seeds; each seed draws the layout and the camera's
//! noise. What the planner and the controller are told (`probe`, `planner`) is apart from what
//! only the simulator knows (the scene, its hardness, the sensor's imperfections in
//! `probe.sensor`).

use serde::{Deserialize, Serialize};

use crate::arm_touch::TouchControl;
use crate::{Validator, non_negative, positive, within};

/// How the arm touches: the free motion to a standoff, the approach, the set force.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Probe {
    /// Set normal force, N.
    pub force_n: f64,
    /// Normal force that means contact, N.
    pub contact_n: f64,
    /// The free motion ends this far before the target along the approach, m.
    pub standoff_m: f64,
    /// No contact this far beyond the target: the touch gives up (a hole), m.
    pub overtravel_m: f64,
    /// Approach speed, m/s.
    pub approach_speed_mps: f64,
    /// The force is held this long after contact, s (annex E observes the dent then).
    pub hold_s: f64,
    /// A touch still going after this long is given up, s of mission time.
    pub max_touch_s: f64,
    /// The force controller.
    pub control: TouchControl,
    /// The simulated sensor's and arm's imperfections (only the simulator knows them).
    pub sensor: ProbeSensor,
}

/// The simulated sensor and arm: what the controller's calibration does not know.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProbeSensor {
    /// Noise, N (standard deviation per sample and axis).
    pub noise_n: f64,
    /// Drift, N/√s (random walk per axis).
    pub drift_n: f64,
    /// Sensitivity error against the calibration sheet (fraction).
    pub sensitivity_error: f64,
    /// The true arm's DH lengths differ from the robot file's by up to this, m (seeded).
    pub dh_length_error_m: f64,
    /// The true arm's DH angles differ by up to this, rad (seeded).
    pub dh_angle_error_rad: f64,
}

/// Which of annex D's tables an `[explore]` mission reproduces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ExploreTable {
    /// Table I: reflective surfaces and holes in two regions (cases 1-5).
    Table1,
    /// Table II: a box and the area it occludes (cases 1-3).
    Table2,
}

impl ExploreTable {
    /// The table's cases.
    pub fn cases(self) -> u32 {
        match self {
            Self::Table1 => 5,
            Self::Table2 => 3,
        }
    }
}

/// `[explore]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExploreMission {
    /// The camera's cloud is thinned to one point per cube of this side before the planner
    /// (PCL's voxel grid), m.
    pub voxel_m: f64,
    /// Run the planner as its own process over iceoryx2 (`true`), or in the mission's.
    #[serde(default)]
    pub planner_process: bool,
    /// The table reproduced.
    pub table: ExploreTable,
    /// The cases run (1-based, as the table numbers them).
    pub cases: Vec<u32>,
    /// Seeds per case.
    pub runs: u32,
    /// The touch.
    pub probe: Probe,
    /// The exploration planner.
    pub planner: ExplorePlanner,
    /// The targets the figures are scored against.
    pub targets: ExploreTargets,
}

/// The exploration planner's parameters (annex D §IV).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExplorePlanner {
    /// The area constraint: only Delaunay triangles at least this large are candidates, m².
    pub min_area_m2: f64,
    /// The most targets (L) of one exploration step.
    pub max_targets: u32,
    /// Two targets at least this far apart, m.
    pub min_separation_m: f64,
    /// The threshold classifier's T_h: a region this far below the table is a hole, this far
    /// above an object, m.
    pub classifier_threshold_m: f64,
    /// The iso-surface's grid spacing, m.
    pub iso_spacing_m: f64,
}

/// Annex D's targets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExploreTargets {
    /// Every region's label right in at least this fraction of the runs of a case.
    pub label_rate: f64,
    /// The most interactions per case (the reference's, in case order).
    pub interactions: Vec<u32>,
    /// Compute per exploration step, arm motion excluded, at most, s.
    pub step_compute_s: f64,
}

/// `[deform]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeformMission {
    /// The camera's cloud is thinned to one point per cube of this side before the planner
    /// (PCL's voxel grid), m.
    pub voxel_m: f64,
    /// Run the planner as its own process over iceoryx2 (`true`), or in the mission's.
    #[serde(default)]
    pub planner_process: bool,
    /// The cases run (1-6, annex E table I).
    pub cases: Vec<u32>,
    /// Seeds per case.
    pub runs: u32,
    /// The push.
    pub probe: Probe,
    /// The deformability planner.
    pub planner: DeformPlanner,
    /// The targets the figures are scored against.
    pub targets: DeformTargets,
}

/// The deformability planner's parameters (annex E §III).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeformPlanner {
    /// T_h: the β-field's variance above which a region needs a push (annex E: 0.06).
    pub variance_threshold: f64,
    /// The β-field's prior standard deviation (σ_e of eq. 5).
    pub beta_prior_sd: f64,
    /// The β-field's length scale (σ_w of eq. 5), m.
    pub beta_length_m: f64,
    /// The β-field's observation noise, standard deviation.
    pub beta_noise_sd: f64,
    /// The first push, relative to the surface's centre (annex E: a predefined start), m.
    pub first_push_m: [f64; 2],
    /// The grids' spacing (the world model's ROI, the β-field's variance), m (annex E: 0.5 cm).
    pub grid_m: f64,
    /// Half the side of the square ROI around a push, m.
    pub roi_half_m: f64,
    /// Virtual tactile points of the GPR-touch (annex E: 10).
    pub tactile_points: u32,
    /// β values sampled uniformly in [0, 1) (eq. 13).
    pub beta_samples: u32,
    /// The shape-matching clusters' side, nodes (annex E: 3).
    pub cluster: u32,
    /// The quadratic deformation (eq. 11) rather than the linear one.
    pub quadratic: bool,
    /// Two pushes' β closer than this are the same region, when the regions are counted.
    pub region_gap: f64,
    /// The most pushes of a run.
    pub max_pushes: u32,
}

/// Annex E's targets.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeformTargets {
    /// The region count right in at least this fraction of the runs of a case.
    pub region_rate: f64,
    /// At most this many pushes per run.
    pub max_pushes: u32,
    /// Compute per step, arm motion excluded, at most, s.
    pub step_compute_s: f64,
}

impl Probe {
    fn validate(&self, v: &mut Validator, key: &str) {
        let k = |s: &str| format!("{key}.probe.{s}");
        v.check(k("force_n"), within(self.force_n, 0.05, 50.0));
        v.check(k("contact_n"), positive(self.contact_n));
        if self.contact_n >= self.force_n {
            v.check(k("contact_n"), Err("must be below force_n".into()));
        }
        v.check(k("standoff_m"), within(self.standoff_m, 0.001, 0.5));
        v.check(k("overtravel_m"), within(self.overtravel_m, 0.001, 0.5));
        v.check(
            k("approach_speed_mps"),
            within(self.approach_speed_mps, 1e-4, 0.5),
        );
        v.check(k("hold_s"), positive(self.hold_s));
        v.check(k("max_touch_s"), within(self.max_touch_s, 1.0, 600.0));
        let c = &self.control;
        v.check(
            k("control.time_constant_s"),
            within(c.time_constant_s, 1e-3, 10.0),
        );
        v.check(
            k("control.stiffness_min_npm"),
            positive(c.stiffness_min_npm),
        );
        if !(c.stiffness_min_npm..=c.stiffness_max_npm).contains(&c.stiffness_prior_npm) {
            v.check(
                k("control.stiffness_prior_npm"),
                Err("must lie between stiffness_min_npm and stiffness_max_npm".into()),
            );
        }
        v.check(
            k("control.max_force_speed_mps"),
            positive(c.max_force_speed_mps),
        );
        v.check(k("control.retract_m"), non_negative(c.retract_m));
        let s = &self.sensor;
        v.check(k("sensor.noise_n"), non_negative(s.noise_n));
        v.check(k("sensor.drift_n"), non_negative(s.drift_n));
        v.check(
            k("sensor.sensitivity_error"),
            within(s.sensitivity_error, -0.5, 0.5),
        );
        v.check(
            k("sensor.dh_length_error_m"),
            within(s.dh_length_error_m, 0.0, 0.01),
        );
        v.check(
            k("sensor.dh_angle_error_rad"),
            within(s.dh_angle_error_rad, 0.0, 0.05),
        );
    }
}

fn check_cases(v: &mut Validator, key: &str, cases: &[u32], max: u32) {
    if cases.is_empty() {
        v.check(
            format!("{key}.cases"),
            Err("must name at least one case".into()),
        );
    }
    for (i, c) in cases.iter().enumerate() {
        if !(1..=max).contains(c) {
            v.check(
                format!("{key}.cases[{i}]"),
                Err(format!("must be a case of the table, 1 to {max}")),
            );
        }
    }
}

impl ExploreMission {
    /// The table's name for titles ("annex D table I").
    pub fn table_name(&self) -> &'static str {
        match self.table {
            ExploreTable::Table1 => "annex D table I",
            ExploreTable::Table2 => "annex D table II",
        }
    }

    pub(crate) fn validate(&self, v: &mut Validator) {
        check_cases(v, "explore", &self.cases, self.table.cases());
        v.check("explore.voxel_m", within(self.voxel_m, 0.0, 0.05));
        v.check("explore.runs", within(f64::from(self.runs), 1.0, 10_000.0));
        self.probe.validate(v, "explore");
        let p = &self.planner;
        v.check(
            "explore.planner.min_area_m2",
            within(p.min_area_m2, 1e-6, 0.1),
        );
        v.check(
            "explore.planner.max_targets",
            within(f64::from(p.max_targets), 1.0, 64.0),
        );
        v.check(
            "explore.planner.min_separation_m",
            within(p.min_separation_m, 0.0, 0.5),
        );
        v.check(
            "explore.planner.classifier_threshold_m",
            within(p.classifier_threshold_m, 1e-3, 0.3),
        );
        v.check(
            "explore.planner.iso_spacing_m",
            within(p.iso_spacing_m, 0.002, 0.05),
        );
        let t = &self.targets;
        v.check("explore.targets.label_rate", within(t.label_rate, 0.0, 1.0));
        if t.interactions.len() != self.table.cases() as usize {
            v.check(
                "explore.targets.interactions",
                Err(format!(
                    "must give one count per case of the table ({})",
                    self.table.cases()
                )),
            );
        }
        v.check("explore.targets.step_compute_s", positive(t.step_compute_s));
    }
}

/// Annex E table I's cases.
pub const DEFORM_CASES: u32 = 6;

impl DeformMission {
    pub(crate) fn validate(&self, v: &mut Validator) {
        check_cases(v, "deform", &self.cases, DEFORM_CASES);
        v.check("deform.voxel_m", within(self.voxel_m, 0.0, 0.05));
        v.check("deform.runs", within(f64::from(self.runs), 1.0, 10_000.0));
        self.probe.validate(v, "deform");
        let p = &self.planner;
        let k = |s: &str| format!("deform.planner.{s}");
        v.check(
            k("variance_threshold"),
            within(p.variance_threshold, 1e-6, 1.0),
        );
        v.check(k("beta_prior_sd"), within(p.beta_prior_sd, 1e-3, 1.0));
        if p.beta_prior_sd * p.beta_prior_sd <= p.variance_threshold {
            v.check(
                k("beta_prior_sd"),
                Err("its square must exceed variance_threshold, or no push is ever needed".into()),
            );
        }
        v.check(k("beta_length_m"), within(p.beta_length_m, 0.005, 2.0));
        v.check(k("beta_noise_sd"), within(p.beta_noise_sd, 1e-4, 1.0));
        v.check(k("grid_m"), within(p.grid_m, 0.001, 0.05));
        v.check(k("roi_half_m"), within(p.roi_half_m, 4.0 * p.grid_m, 0.3));
        v.check(
            k("tactile_points"),
            within(f64::from(p.tactile_points), 0.0, 1000.0),
        );
        v.check(
            k("beta_samples"),
            within(f64::from(p.beta_samples), 2.0, 1000.0),
        );
        v.check(k("cluster"), within(f64::from(p.cluster), 2.0, 15.0));
        v.check(k("region_gap"), within(p.region_gap, 1e-3, 1.0));
        v.check(k("max_pushes"), within(f64::from(p.max_pushes), 1.0, 100.0));
        let t = &self.targets;
        v.check(
            "deform.targets.region_rate",
            within(t.region_rate, 0.0, 1.0),
        );
        v.check(
            "deform.targets.max_pushes",
            within(f64::from(t.max_pushes), 1.0, 100.0),
        );
        v.check("deform.targets.step_compute_s", positive(t.step_compute_s));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load(path: &str) -> crate::MissionConfig {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../config/missions")
            .join(path);
        crate::load_mission(&p).expect("the mission loads").0
    }

    fn first_error(check: impl FnOnce(&mut Validator)) -> Option<String> {
        let mut v = Validator::new();
        check(&mut v);
        v.finish().err().map(|(key, _)| key)
    }

    #[test]
    fn the_explore_missions_load_and_their_cases_must_be_the_tables() {
        let m = load("explore_table1.toml").explore.expect("[explore]");
        assert_eq!(
            (m.table, m.cases.len(), m.runs),
            (ExploreTable::Table1, 5, 10)
        );
        assert_eq!(first_error(|v| m.validate(v)), None);
        let mut bad = m.clone();
        bad.cases = vec![1, 6];
        assert_eq!(
            first_error(|v| bad.validate(v)).as_deref(),
            Some("explore.cases[1]")
        );
        let mut bad = m.clone();
        bad.targets.interactions.pop();
        assert_eq!(
            first_error(|v| bad.validate(v)).as_deref(),
            Some("explore.targets.interactions")
        );
        let mut bad = m;
        bad.probe.contact_n = bad.probe.force_n;
        assert_eq!(
            first_error(|v| bad.validate(v)).as_deref(),
            Some("explore.probe.contact_n")
        );
        let t2 = load("explore_table2.toml").explore.expect("[explore]");
        assert_eq!(
            (t2.table, t2.targets.interactions),
            (ExploreTable::Table2, vec![4, 4, 4])
        );
    }

    #[test]
    fn a_beta_field_whose_prior_is_below_the_threshold_is_refused() {
        let m = load("deform_table1.toml").deform.expect("[deform]");
        assert_eq!(first_error(|v| m.validate(v)), None);
        assert_eq!(m.planner.variance_threshold, 0.06);
        let mut bad = m.clone();
        bad.planner.beta_prior_sd = 0.2;
        assert_eq!(
            first_error(|v| bad.validate(v)).as_deref(),
            Some("deform.planner.beta_prior_sd")
        );
        let mut bad = m;
        bad.cases = vec![0];
        assert_eq!(
            first_error(|v| bad.validate(v)).as_deref(),
            Some("deform.cases[0]")
        );
    }

    #[test]
    fn a_section_of_another_kind_is_refused() {
        let mut m = load("explore_table1.toml");
        m.deform = load("deform_table1.toml").deform;
        let (key, reason) = m.validate().expect_err("two sections");
        assert_eq!(key, "deform", "{reason}");
    }
}
