//! What the radio planner is configured with, and the traversability map it plans over.

use radio::Point;
use radio::rcamp::{Objective, RcampConfig, RepairConfig};
use radio::terrain::{CellClass, Primitive, Terrain, TerrainSpec};
use radio::wmg::{Footprint, PathLossConfig, Prediction, RadioMap, RssField, WmgConfig};
use settings::MissionConfig;
use settings::rcamp::{MapMean, PatchClass, RcampMission, RcampObjective};
use settings::world::Obstacle;

/// Which planner this process is: the communication-aware one or the baseline.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RadioPlannerKind {
    /// RCAMP (or its hierarchical variant), with replanning and self-repair.
    Rcamp,
    /// The same search without the radio term, no replanning, no repair ("PP" of annex B §V).
    ShortestPath,
}

/// Everything the radio planner is configured with.
#[derive(Debug, Clone)]
pub struct RadioPlannerConfig {
    /// Which planner.
    pub kind: RadioPlannerKind,
    /// Objective of goal requests for [`RadioPlannerKind::Rcamp`].
    pub objective: Objective,
    /// Self-repair on link loss.
    pub self_repair: bool,
    /// Repair targets.
    pub repair: RepairConfig,
    /// Survey waypoints: requests to these are teleoperation-style shortest paths.
    pub survey: Vec<Point>,
    /// Samples between global replans (0: never).
    pub replan_every_samples: u64,
    /// The mission start (a known-good place for repair).
    pub start: Point,
    /// RSS the WMG is told where the link is lost, dBm (the adapters' sensitivity floor).
    pub floor_dbm: f64,
    /// The radio map.
    pub wmg: WmgConfig,
    /// The search.
    pub rcamp: RcampConfig,
    /// The extrapolating radio map, when the mission's `map_mean` is `path_loss`.
    pub extrapolation: Option<Extrapolation>,
    /// The oracle of the layout benchmark: plan on this field (the simulator's true mean RSS)
    /// instead of the learned map. Never set outside simulation.
    pub oracle: Option<RadioMap>,
}

/// What the extrapolating map is built on: the robot's own map, never the simulator's.
#[derive(Debug, Clone)]
pub struct Extrapolation {
    /// The building footprints of the robot's map (its axis-aligned obstacles).
    pub footprints: Vec<Footprint>,
    /// Where the AP may be and the map is computed: the mission's world bounds, m.
    pub bounds: [Point; 2],
    /// The model's settings.
    pub model: PathLossConfig,
}

impl Extrapolation {
    /// From the mission's world: its rectangles are the buildings whose walls the ray crosses.
    pub fn for_mission(mission: &MissionConfig) -> Self {
        let b = &mission.world.bounds;
        let footprints = mission
            .world
            .initial_obstacles()
            .into_iter()
            .filter_map(|o| match o {
                Obstacle::Polygon(p) if p.points.len() == 4 => {
                    let fold = |k: usize, f: fn(f64, f64) -> f64, init: f64| {
                        p.points.iter().map(|q| q[k]).fold(init, f)
                    };
                    Some(Footprint {
                        min: [fold(0, f64::min, f64::MAX), fold(1, f64::min, f64::MAX)],
                        max: [fold(0, f64::max, f64::MIN), fold(1, f64::max, f64::MIN)],
                    })
                }
                _ => None,
            })
            .collect();
        Self {
            footprints,
            bounds: [[b.min_x, b.min_y], [b.max_x, b.max_y]],
            model: PathLossConfig::default(),
        }
    }
}

/// A field that knows nothing (before the WMG is ready): the search degenerates to the
/// shortest path.
pub(super) struct NoRadioMap;

impl RssField for NoRadioMap {
    fn predict(&self, _: Point) -> Prediction {
        Prediction {
            mean_dbm: 0.0,
            var_db2: 0.0,
        }
    }
    fn prior_var(&self) -> f64 {
        1.0
    }
}

/// Builds the planner's traversability map from the mission's obstacles and `[rcamp]` patches.
pub fn terrain_for(
    mission: &MissionConfig,
    rc: &RcampMission,
    robot_radius_m: f64,
) -> Result<Terrain, String> {
    let b = &mission.world.bounds;
    let mut primitives = Vec::new();
    for o in mission.world.initial_obstacles() {
        match o {
            Obstacle::Circle(c) => primitives.push(Primitive::Circle {
                center_m: [c.x, c.y],
                radius_m: c.r,
                class: CellClass::Obstacle,
                height_m: None,
                roughness_m: None,
            }),
            Obstacle::Polygon(p) => {
                let xs = p.points.iter().map(|q| q[0]);
                let ys = p.points.iter().map(|q| q[1]);
                let (x0, x1) = (
                    xs.clone().fold(f64::MAX, f64::min),
                    xs.fold(f64::MIN, f64::max),
                );
                let (y0, y1) = (
                    ys.clone().fold(f64::MAX, f64::min),
                    ys.fold(f64::MIN, f64::max),
                );
                let axis_aligned = p.points.len() == 4
                    && p.points
                        .iter()
                        .all(|q| (q[0] == x0 || q[0] == x1) && (q[1] == y0 || q[1] == y1));
                if !axis_aligned {
                    return Err(
                        "the radio planner's terrain takes circles and axis-aligned rectangles; \
                         a world polygon is neither"
                            .into(),
                    );
                }
                primitives.push(Primitive::Rect {
                    min_m: [x0, y0],
                    max_m: [x1, y1],
                    class: CellClass::Obstacle,
                    height_m: None,
                    roughness_m: None,
                });
            }
        }
    }
    for patch in &rc.terrain {
        primitives.push(Primitive::Circle {
            center_m: [patch.x, patch.y],
            radius_m: patch.r,
            class: match patch.class {
                PatchClass::Grass => CellClass::Grass,
                PatchClass::Rubble => CellClass::Rubble,
            },
            height_m: None,
            roughness_m: None,
        });
    }
    let spec = TerrainSpec {
        origin_m: [b.min_x, b.min_y],
        size_m: [b.max_x - b.min_x, b.max_y - b.min_y],
        resolution_m: rc.terrain_resolution_m,
        base: Default::default(),
        robot: radio::terrain::RobotSpec {
            radius_m: robot_radius_m,
            ..Default::default()
        },
        weights: Default::default(),
        primitives,
    };
    Terrain::from_spec(&spec).map_err(|e| format!("rcamp terrain: {e}"))
}

impl RadioPlannerConfig {
    /// The configuration for `mission` (which must have an `[rcamp]` section).
    pub fn for_mission(
        mission: &MissionConfig,
        kind: RadioPlannerKind,
        floor_dbm: f64,
    ) -> Result<Self, String> {
        let rc = mission
            .rcamp
            .as_ref()
            .ok_or("the mission has no [rcamp] section")?;
        let objective = match (kind, rc.objective) {
            (RadioPlannerKind::ShortestPath, _) => Objective::ShortestPath,
            (RadioPlannerKind::Rcamp, RcampObjective::Rcamp) => Objective::Rcamp,
            (RadioPlannerKind::Rcamp, RcampObjective::Hierarchical) => Objective::Hierarchical {
                rss_min_dbm: rc.rss_min_dbm,
            },
        };
        Ok(Self {
            kind,
            objective,
            self_repair: rc.self_repair && kind == RadioPlannerKind::Rcamp,
            repair: RepairConfig {
                rss_min_dbm: rc.rss_min_dbm,
                confidence_sigmas: rc.confidence_sigmas,
                ..RepairConfig::default()
            },
            survey: rc.survey.iter().map(|g| [g.x, g.y]).collect(),
            replan_every_samples: match kind {
                RadioPlannerKind::Rcamp => rc.replan_every_samples,
                RadioPlannerKind::ShortestPath => 0,
            },
            start: [mission.start.x, mission.start.y],
            floor_dbm,
            wmg: {
                let mut w = WmgConfig::default();
                w.initial_hyper.sigma_n_db = rc.map_noise_db;
                w.optimiser.optimise_noise = false;
                w.optimiser.bounds.sigma_c_db[0] = rc.map_min_sigma_c_db;
                w.initial_hyper.sigma_c_db = w.initial_hyper.sigma_c_db.max(rc.map_min_sigma_c_db);
                w
            },
            rcamp: RcampConfig {
                seed: rc.planner_seed.unwrap_or(mission.seed),
                cost: radio::rcamp::CostConfig {
                    confidence_sigmas: rc.confidence_sigmas,
                    endpoint_exempt_m: rc.endpoint_exempt_m,
                    ..Default::default()
                },
                ..RcampConfig::default()
            },
            extrapolation: (kind == RadioPlannerKind::Rcamp && rc.map_mean == MapMean::PathLoss)
                .then(|| Extrapolation::for_mission(mission)),
            oracle: None,
        })
    }
}
