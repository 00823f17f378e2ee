//! The serde description of a terrain: grid size, robot, cost weights, and the primitives
//! (rectangles, circles, walls) that paint classes onto the grid.

use serde::{Deserialize, Serialize};

use crate::geom::Point;

/// Terrain class of a cell, standing in for the point-cloud classes of annex B §III-C.1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum CellClass {
    /// Open, even ground.
    #[default]
    Flat,
    /// Vegetation: passable, slower.
    Grass,
    /// Debris: passable with effort (surmountable obstacle).
    Rubble,
    /// Walls and anything the robot cannot cross.
    Obstacle,
}

/// The surface a primitive or the base paints.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Surface {
    /// Class.
    pub class: CellClass,
    /// Ground height, m.
    #[serde(default)]
    pub height_m: f64,
    /// Deviation of points from the local plane, m (w_Dn of eq. 10).
    #[serde(default)]
    pub roughness_m: f64,
}

impl Default for Surface {
    fn default() -> Self {
        Self {
            class: CellClass::Flat,
            height_m: 0.0,
            roughness_m: 0.0,
        }
    }
}

/// A shape painted onto the grid; later primitives overwrite earlier ones.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "shape", rename_all = "snake_case", deny_unknown_fields)]
pub enum Primitive {
    /// Axis-aligned rectangle.
    Rect {
        /// Lower-left corner, m.
        min_m: Point,
        /// Upper-right corner, m.
        max_m: Point,
        /// Class painted.
        class: CellClass,
        /// Height painted (kept when absent), m.
        #[serde(default)]
        height_m: Option<f64>,
        /// Roughness painted (kept when absent), m.
        #[serde(default)]
        roughness_m: Option<f64>,
    },
    /// Disc.
    Circle {
        /// Centre, m.
        center_m: Point,
        /// Radius, m.
        radius_m: f64,
        /// Class painted.
        class: CellClass,
        /// Height painted (kept when absent), m.
        #[serde(default)]
        height_m: Option<f64>,
        /// Roughness painted (kept when absent), m.
        #[serde(default)]
        roughness_m: Option<f64>,
    },
    /// A straight wall of obstacle cells.
    Wall {
        /// One end, m.
        from_m: Point,
        /// Other end, m.
        to_m: Point,
        /// Thickness, m.
        thickness_m: f64,
    },
}

/// The robot as the traversability map sees it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobotSpec {
    /// Footprint radius: cells closer than this to an obstacle are not traversable, m.
    pub radius_m: f64,
    /// Clearance above which the clearance cost w_Cl is zero, m.
    pub safe_clearance_m: f64,
    /// Steepest traversable slope, rise over run.
    pub max_slope: f64,
    /// Roughest traversable ground, m.
    pub max_roughness_m: f64,
}

impl Default for RobotSpec {
    /// A TRADR-sized tracked UGV (about 0.8 m wide), which climbs about 30° (rise/run 0.6) and
    /// crosses debris of up to 0.3 m; the values are ours, from the platform's data sheet order
    /// of magnitude.
    fn default() -> Self {
        Self {
            radius_m: 0.4,
            safe_clearance_m: 1.0,
            max_slope: 0.6,
            max_roughness_m: 0.3,
        }
    }
}

/// Weights of the traversability cost (annex B eq. 10).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CostWeights {
    /// w_L of flat ground.
    pub flat: f64,
    /// w_L of grass.
    pub grass: f64,
    /// w_L of rubble.
    pub rubble: f64,
    /// Scale of the clearance term w_Cl (reached at the robot radius).
    pub clearance: f64,
    /// Scale of the roughness term w_Dn per `roughness_ref_m`.
    pub roughness: f64,
    /// Roughness that costs `roughness` once, m.
    pub roughness_ref_m: f64,
    /// Scale of the slope term (reached at `max_slope`).
    pub slope: f64,
}

impl Default for CostWeights {
    /// Relative effort we chose for a tracked UGV: grass 1.5× and rubble 3× flat ground; being
    /// at the robot radius from a wall doubles the cost, as does 5 cm of roughness or the
    /// steepest slope.
    fn default() -> Self {
        Self {
            flat: 1.0,
            grass: 1.5,
            rubble: 3.0,
            clearance: 1.0,
            roughness: 1.0,
            roughness_ref_m: 0.05,
            slope: 1.0,
        }
    }
}

/// A whole terrain description, e.g. read from JSON or TOML.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TerrainSpec {
    /// Lower-left corner of the map, m.
    #[serde(default)]
    pub origin_m: Point,
    /// Extent along x and y, m.
    pub size_m: [f64; 2],
    /// Cell edge, m.
    pub resolution_m: f64,
    /// Surface of every cell before the primitives.
    #[serde(default)]
    pub base: Surface,
    /// The robot.
    #[serde(default)]
    pub robot: RobotSpec,
    /// Cost weights.
    #[serde(default)]
    pub weights: CostWeights,
    /// Shapes painted in order.
    #[serde(default)]
    pub primitives: Vec<Primitive>,
}

/// Largest grid we accept, cells: 16 M cells is 2 km × 2 km at 0.5 m, and keeps the derived
/// layers under ~1 GB; a number we chose to refuse typos such as a 1 mm resolution.
pub const MAX_CELLS: usize = 16_000_000;

fn finite(name: &str, v: &[f64]) -> Result<(), (String, String)> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err((name.to_string(), format!("must be finite, got {v:?}")))
    }
}

impl TerrainSpec {
    /// Checks every number; returns (field, reason) for the first problem.
    pub fn validate(&self) -> Result<(), (String, String)> {
        finite("origin_m", &self.origin_m)?;
        finite("size_m", &self.size_m)?;
        finite("resolution_m", &[self.resolution_m])?;
        if !(self.size_m[0] > 0.0 && self.size_m[1] > 0.0) {
            return Err((
                "size_m".into(),
                format!("must be positive, got {:?}", self.size_m),
            ));
        }
        if self.resolution_m.is_nan() || self.resolution_m <= 0.0 {
            return Err((
                "resolution_m".into(),
                format!("must be positive, got {}", self.resolution_m),
            ));
        }
        let cells = (self.size_m[0] / self.resolution_m).ceil()
            * (self.size_m[1] / self.resolution_m).ceil();
        if cells > MAX_CELLS as f64 {
            return Err((
                "resolution_m".into(),
                format!("gives {cells} cells, more than {MAX_CELLS}"),
            ));
        }
        let r = &self.robot;
        finite(
            "robot",
            &[
                r.radius_m,
                r.safe_clearance_m,
                r.max_slope,
                r.max_roughness_m,
            ],
        )?;
        if !(r.radius_m >= 0.0
            && r.safe_clearance_m > r.radius_m
            && r.max_slope > 0.0
            && r.max_roughness_m >= 0.0)
        {
            return Err((
                "robot".into(),
                "need 0 <= radius_m < safe_clearance_m and positive limits".into(),
            ));
        }
        let w = &self.weights;
        let ws = [
            w.flat,
            w.grass,
            w.rubble,
            w.clearance,
            w.roughness,
            w.roughness_ref_m,
            w.slope,
        ];
        finite("weights", &ws)?;
        if ws.iter().any(|v| *v < 0.0)
            || w.roughness_ref_m <= 0.0
            || w.flat <= 0.0
            || w.grass <= 0.0
            || w.rubble <= 0.0
        {
            return Err((
                "weights".into(),
                "class weights and roughness_ref_m must be positive, the rest >= 0".into(),
            ));
        }
        for (i, p) in self.primitives.iter().enumerate() {
            p.validate()
                .map_err(|reason| (format!("primitives[{i}]"), reason))?;
        }
        Ok(())
    }
}

impl Primitive {
    /// Checks the primitive's numbers.
    pub fn validate(&self) -> Result<(), String> {
        let (nums, positive): (Vec<f64>, Option<f64>) = match self {
            Primitive::Rect {
                min_m,
                max_m,
                height_m,
                roughness_m,
                ..
            } => {
                if !(min_m[0] <= max_m[0] && min_m[1] <= max_m[1]) {
                    return Err(format!(
                        "rect min_m {min_m:?} must not exceed max_m {max_m:?}"
                    ));
                }
                let mut v = vec![min_m[0], min_m[1], max_m[0], max_m[1]];
                v.extend(height_m.iter().chain(roughness_m.iter()));
                (v, None)
            }
            Primitive::Circle {
                center_m,
                radius_m,
                height_m,
                roughness_m,
                ..
            } => {
                let mut v = vec![center_m[0], center_m[1], *radius_m];
                v.extend(height_m.iter().chain(roughness_m.iter()));
                (v, Some(*radius_m))
            }
            Primitive::Wall {
                from_m,
                to_m,
                thickness_m,
            } => (
                vec![from_m[0], from_m[1], to_m[0], to_m[1], *thickness_m],
                Some(*thickness_m),
            ),
        };
        if nums.iter().any(|v| !v.is_finite()) {
            return Err(format!("numbers must be finite, got {nums:?}"));
        }
        if positive.is_some_and(|v| v <= 0.0) {
            return Err("radius_m / thickness_m must be positive".into());
        }
        Ok(())
    }
}
