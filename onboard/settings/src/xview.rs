//! The `xview` mission (`[xview]`): seeded trials of X-View semantic localization (reference
//! annex G). Each trial generates a new district and route from its seed, builds a database graph
//! from one view (the UAV's downward camera, or a ground robot's forward camera) and localizes a
//! query sequence from another (a ground robot's forward camera, or its rear camera), then scores
//! the estimate against the simulator's truth. The simulator's noise is drawn per trial from the
//! ranges here; X-View's own priors (`[xview.estimator]`) are separate values.

use serde::{Deserialize, Serialize};

use crate::{Check, Validator, positive, within};

/// Which views the database and the query come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum XviewSetup {
    /// Database from a UAV flying the route looking down, queries from a ground robot's forward
    /// camera on a stretch of it: annex G's Airsim views, the other way round (the ground robot
    /// localizes itself in the UAV's map).
    AerialGround,
    /// Database from a ground robot's forward camera along the route, queries from a UAV flying
    /// a stretch of it looking down: annex G's Airsim set-up as §IV-B runs it (the UAV localizes
    /// itself in the ground robot's map).
    AerialInGround,
    /// Database from a ground robot's forward camera along the route, queries from its rear
    /// camera on a stretch of the same streets (annex G's SYNTHIA set-up).
    ForwardRear,
}

/// Where the query graphs are localized.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum XviewPlanner {
    /// X-View in the mission's own process.
    #[default]
    InProcess,
    /// The X-View planner process (`onboard xview-planner`), over iceoryx2.
    Process,
}

/// `[xview]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct XviewMission {
    /// The views.
    pub setup: XviewSetup,
    /// Where the query graphs are localized.
    #[serde(default)]
    pub planner: XviewPlanner,
    /// Trials, seeds `seed`, `seed + 1`, ... (the mission's `seed`).
    pub trials: u32,
    /// A localization is correct within this distance of the true position, m (annex G's t_L:
    /// 30 m on Airsim, 20 m on SYNTHIA).
    pub success_radius_m: f64,
    /// The operating point: a localization is accepted when its consistency score is at most
    /// this, m (annex G's t_c).
    pub consistency_threshold_m: f64,
    /// The consistency thresholds of the PR curve, m, increasing.
    pub pr_thresholds_m: Vec<f64>,
    /// Length of the route the database is built along, m.
    pub route_m: f64,
    /// One database frame every this many metres of route.
    pub database_spacing_m: u32,
    /// Query frames per trial.
    pub query_frames: u32,
    /// Metres of route between query frames.
    pub query_spacing_m: u32,
    /// The UAV's altitude (aerial_ground, aerial_in_ground), m.
    #[serde(default = "default_altitude")]
    pub altitude_m: f64,
    /// The simulator's odometry noise, each value drawn per trial (uniformly) from its range.
    pub odometry: OdometryRanges,
    /// The simulator's segmentation noise, drawn per trial from its ranges.
    pub segmentation: SegmentationRanges,
    /// X-View's own parameters (its priors are not the simulator's settings).
    pub estimator: XviewEstimator,
}

fn default_altitude() -> f64 {
    40.0
}

/// Ranges `[low, high]` of the simulated odometry's noise.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OdometryRanges {
    /// Translation error, fraction of the step.
    pub translation_sigma_frac: [f64; 2],
    /// Yaw error per square-root metre, rad.
    pub yaw_sigma_rad_per_sqrt_m: [f64; 2],
    /// Constant yaw drift, rad per metre.
    pub yaw_bias_rad_per_m: [f64; 2],
    /// Scale error, fraction.
    pub scale_error: [f64; 2],
}

/// Ranges of the simulated segmentation's noise.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentationRanges {
    /// Probability that a boundary pixel takes its neighbour's label.
    pub boundary_flip_probability: [f64; 2],
    /// Objects with fewer visible pixels are missed (labelled as what is behind them).
    pub min_instance_pixels: [u32; 2],
}

/// X-View's parameters for the mission (annex G §IV-D where it gives them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct XviewEstimator {
    /// Class names that become vertices: street, sidewalk, terrain, building, car, fence, hedge,
    /// tree, pole, sign.
    pub classes: Vec<String>,
    /// Same-class vertices closer than this merge, m.
    pub merge_distance_m: f64,
    /// Vertices closer than this are joined, m.
    pub edge_distance_m: f64,
    /// Random walks per vertex, n.
    pub walks: u32,
    /// Steps per walk, m (1-7).
    pub walk_depth: u32,
    /// Matches kept per query vertex.
    pub top_k: u32,
    /// RANSAC's inlier distance, m.
    pub inlier_distance_m: f64,
    /// The back-end's odometry prior per step: translation, m.
    pub odometry_sigma_m: f64,
    /// The back-end's odometry prior per step: yaw, rad.
    pub odometry_sigma_rad: f64,
}

/// The class names X-View may keep, in the simulator's id order from 1.
pub const CLASS_NAMES: [&str; 10] = [
    "street", "sidewalk", "terrain", "building", "car", "fence", "hedge", "tree", "pole", "sign",
];

fn range(r: [f64; 2], lo: f64, hi: f64) -> Check {
    within(r[0], lo, hi)?;
    within(r[1], lo, hi)?;
    if r[0] > r[1] {
        return Err(format!("[low, high] with low <= high, got {r:?}"));
    }
    Ok(())
}

impl XviewMission {
    pub(crate) fn validate(&self, v: &mut Validator) {
        if self.trials == 0 || self.trials > 10_000 {
            v.check("xview.trials", Err("must be 1 to 10000".into()));
        }
        v.check(
            "xview.success_radius_m",
            within(self.success_radius_m, 1.0, 200.0),
        );
        v.check(
            "xview.consistency_threshold_m",
            positive(self.consistency_threshold_m),
        );
        if self.pr_thresholds_m.len() < 2 {
            v.check(
                "xview.pr_thresholds_m",
                Err("a curve needs at least 2 thresholds".into()),
            );
        }
        for (i, t) in self.pr_thresholds_m.iter().enumerate() {
            v.check(format!("xview.pr_thresholds_m[{i}]"), positive(*t));
        }
        if self.pr_thresholds_m.windows(2).any(|w| w[0] >= w[1]) {
            v.check(
                "xview.pr_thresholds_m",
                Err("must be strictly increasing".into()),
            );
        }
        v.check("xview.route_m", within(self.route_m, 50.0, 5000.0));
        if !(1..=100).contains(&self.database_spacing_m) {
            v.check("xview.database_spacing_m", Err("must be 1 to 100".into()));
        }
        if !(2..=1000).contains(&self.query_frames) {
            v.check("xview.query_frames", Err("must be 2 to 1000".into()));
        }
        if !(1..=100).contains(&self.query_spacing_m) {
            v.check("xview.query_spacing_m", Err("must be 1 to 100".into()));
        }
        let stretch = f64::from(self.query_frames) * f64::from(self.query_spacing_m);
        if stretch >= self.route_m {
            v.check(
                "xview.query_frames",
                Err(format!(
                    "the query stretch ({stretch} m) must be shorter than xview.route_m ({} m)",
                    self.route_m
                )),
            );
        }
        v.check("xview.altitude_m", within(self.altitude_m, 5.0, 200.0));
        let o = &self.odometry;
        v.check(
            "xview.odometry.translation_sigma_frac",
            range(o.translation_sigma_frac, 0.0, 0.2),
        );
        v.check(
            "xview.odometry.yaw_sigma_rad_per_sqrt_m",
            range(o.yaw_sigma_rad_per_sqrt_m, 0.0, 0.1),
        );
        v.check(
            "xview.odometry.yaw_bias_rad_per_m",
            range(o.yaw_bias_rad_per_m, 0.0, 0.01),
        );
        v.check("xview.odometry.scale_error", range(o.scale_error, 0.0, 0.2));
        let s = &self.segmentation;
        v.check(
            "xview.segmentation.boundary_flip_probability",
            range(s.boundary_flip_probability, 0.0, 0.5),
        );
        v.check(
            "xview.segmentation.min_instance_pixels",
            range(
                s.min_instance_pixels.map(f64::from),
                0.0,
                f64::from(u16::MAX),
            ),
        );
        let e = &self.estimator;
        if e.classes.is_empty() {
            v.check("xview.estimator.classes", Err("must not be empty".into()));
        }
        for (i, c) in e.classes.iter().enumerate() {
            if !CLASS_NAMES.contains(&c.as_str()) {
                v.check(
                    format!("xview.estimator.classes[{i}]"),
                    Err(format!("{c:?} is not one of {}", CLASS_NAMES.join(", "))),
                );
            }
        }
        v.check(
            "xview.estimator.merge_distance_m",
            within(e.merge_distance_m, 0.5, 100.0),
        );
        v.check(
            "xview.estimator.edge_distance_m",
            within(e.edge_distance_m, 0.5, 200.0),
        );
        if !(1..=10_000).contains(&e.walks) {
            v.check("xview.estimator.walks", Err("must be 1 to 10000".into()));
        }
        if !(1..=7).contains(&e.walk_depth) {
            v.check("xview.estimator.walk_depth", Err("must be 1 to 7".into()));
        }
        if !(1..=100).contains(&e.top_k) {
            v.check("xview.estimator.top_k", Err("must be 1 to 100".into()));
        }
        v.check(
            "xview.estimator.inlier_distance_m",
            within(e.inlier_distance_m, 0.1, 200.0),
        );
        v.check(
            "xview.estimator.odometry_sigma_m",
            within(e.odometry_sigma_m, 1e-6, 10.0),
        );
        v.check(
            "xview.estimator.odometry_sigma_rad",
            within(e.odometry_sigma_rad, 1e-6, 1.0),
        );
    }

    /// The class ids of the estimator's class names (1-based, in [`CLASS_NAMES`] order).
    pub fn class_ids(&self) -> Vec<u8> {
        self.estimator
            .classes
            .iter()
            .filter_map(|c| CLASS_NAMES.iter().position(|n| n == c))
            .map(|i| (i + 1) as u8)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use crate::MissionConfig;

    fn mission() -> MissionConfig {
        let text = include_str!("../../../config/missions/xview_aerial_ground.toml");
        crate::parse_toml(std::path::Path::new("xview_aerial_ground.toml"), text)
            .expect("the figure mission parses")
    }

    fn key_of(m: &MissionConfig) -> String {
        m.validate().expect_err("invalid").0
    }

    #[test]
    fn the_figure_missions_are_valid_and_bad_values_name_their_key() {
        let m = mission();
        assert_eq!(m.validate(), Ok(()));
        let x = m.xview.clone().expect("[xview]");
        assert_eq!(x.class_ids(), vec![1, 4, 5, 6, 7, 8]);

        let mut bad = m.clone();
        if let Some(x) = bad.xview.as_mut() {
            x.odometry.scale_error = [0.02, 0.01];
        }
        assert_eq!(key_of(&bad), "xview.odometry.scale_error");

        let mut bad = m.clone();
        if let Some(x) = bad.xview.as_mut() {
            x.estimator.classes.push("sky".into());
        }
        assert_eq!(key_of(&bad), "xview.estimator.classes[6]");

        let mut bad = m.clone();
        if let Some(x) = bad.xview.as_mut() {
            x.pr_thresholds_m = vec![4.0, 2.0];
        }
        assert_eq!(key_of(&bad), "xview.pr_thresholds_m");

        let mut bad = m.clone();
        if let Some(x) = bad.xview.as_mut() {
            x.query_frames = 400;
        }
        assert_eq!(key_of(&bad), "xview.query_frames");

        let mut bad = m;
        bad.xview = None;
        assert_eq!(key_of(&bad), "xview");
    }
}
