//! The ROI selector (annex D §IV-A, fig. 3): of the Delaunay triangles whose xy area is at
//! least a minimum (large triangles are gaps in the cloud), query the random field's variance
//! (eq. 4) at the barycentres B_VRS and keep the L most uncertain, T_INT, as touch targets.
//! Optionally a candidate within a minimum distance of an already chosen target is skipped, so
//! that the L touches do not all land in one gap.

use crate::grf::TerrainGrf;
use crate::triangulation::Triangle;
use crate::{Error, check_positive};

/// How targets are chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoiConfig {
    /// The area constraint, m². Default 2 cm²: ~10 times a triangle of a depth camera's cloud at
    /// 6 mm spacing, so only gaps of ≳ 2 cm are candidates.
    pub min_area_m2: f64,
    /// L, the most targets per exploration step. Default 4 (annex D: 4-8 touches per step).
    pub max_targets: usize,
    /// Skip a candidate closer (in xy) than this to a chosen target, m; 0 keeps all. Default
    /// 3 cm: about the span of the gripper's fingers, whose touch covers that much.
    pub min_separation_m: f64,
}

impl Default for RoiConfig {
    fn default() -> Self {
        Self {
            min_area_m2: 2e-4,
            max_targets: 4,
            min_separation_m: 0.03,
        }
    }
}

/// One touch target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    /// The triangle's barycentre in xy, z the random field's mean there, m.
    pub point: [f64; 3],
    /// Unit approach vector, into the surface (z < 0).
    pub approach: [f64; 3],
    /// The random field's variance at the barycentre, m².
    pub variance: f64,
    /// The triangle's xy area, m².
    pub area_m2: f64,
    /// The triangle's vertices, m.
    pub vertices: [[f64; 3]; 3],
}

/// The selector's output.
#[derive(Debug, Clone, PartialEq)]
pub struct Selection {
    /// Targets, most uncertain first.
    pub targets: Vec<Target>,
    /// Barycentres that met the area constraint and were queried (B_VRS).
    pub candidates: usize,
}

/// Picks the targets among `triangles` by the random field's variance.
pub fn select_targets(
    triangles: &[Triangle],
    grf: &TerrainGrf,
    config: &RoiConfig,
) -> Result<Selection, Error> {
    if !(config.min_area_m2 >= 0.0 && config.min_area_m2.is_finite()) {
        return Err(Error::BadParameter {
            name: "min_area_m2",
            value: config.min_area_m2,
        });
    }
    if config.min_separation_m != 0.0 {
        check_positive("min_separation_m", config.min_separation_m)?;
    }
    let large: Vec<&Triangle> = triangles
        .iter()
        .filter(|t| t.area_m2 >= config.min_area_m2)
        .collect();
    let xy: Vec<[f64; 2]> = large
        .iter()
        .map(|t| [t.barycentre[0], t.barycentre[1]])
        .collect();
    let predictions = grf.predict_many(&xy);
    let mut order: Vec<usize> = (0..large.len()).collect();
    order.sort_by(|&a, &b| predictions[b].var.total_cmp(&predictions[a].var));
    let sep2 = config.min_separation_m * config.min_separation_m;
    let mut targets: Vec<Target> = Vec::with_capacity(config.max_targets);
    for i in order {
        if targets.len() == config.max_targets {
            break;
        }
        let [x, y] = xy[i];
        let too_close = targets
            .iter()
            .any(|t| (t.point[0] - x).powi(2) + (t.point[1] - y).powi(2) < sep2);
        if too_close {
            continue;
        }
        targets.push(Target {
            point: [x, y, predictions[i].mean],
            approach: large[i].approach,
            variance: predictions[i].var,
            area_m2: large[i].area_m2,
            vertices: large[i].vertices,
        });
    }
    Ok(Selection {
        targets,
        candidates: large.len(),
    })
}
