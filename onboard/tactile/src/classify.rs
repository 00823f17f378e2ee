//! The threshold classifier T_h of annex D tables I-II: the average surface height of the
//! final model over a region, against the reference (table) height: more than T_h below is a
//! hole, more than T_h above an object, else flat.
//!
//! The surface height at an xy is where Ψ's mean first crosses zero scanning down from above
//! (linearly interpolated between scan steps); where the scan finds no crossing, the random
//! field's mean height. The region is a disc sampled on a square grid.

use crate::gpis::Gpis;
use crate::{Error, check_finite, check_positive};

/// The classifier's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClassifierConfig {
    /// T_h, m. Default 3 cm: well above the camera's noise (1-2 mm) and the model's smoothing
    /// of a flat table (a few mm), below the holes and objects of tables I-II (≥ 5 cm).
    pub threshold_m: f64,
    /// Grid nodes per side of the square around the disc (those inside it are used). Default 5.
    pub grid_points_per_side: usize,
    /// Vertical scan step, m. Default 2 mm (below the mesh's 1 cm and T_h).
    pub scan_step_m: f64,
    /// The scan covers reference ± this, m. Default 0.3 m: half the VRS's 0.6 m height.
    pub scan_half_range_m: f64,
}

impl Default for ClassifierConfig {
    fn default() -> Self {
        Self {
            threshold_m: 0.03,
            grid_points_per_side: 5,
            scan_step_m: 0.002,
            scan_half_range_m: 0.3,
        }
    }
}

/// Tables I-II's labels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TerrainClass {
    /// More than T_h below the reference.
    Hole,
    /// Within T_h of the reference.
    Flat,
    /// More than T_h above the reference.
    Object,
}

/// A region's label and the heights behind it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Classification {
    /// The label.
    pub class: TerrainClass,
    /// Average surface height over the region, m.
    pub mean_height_m: f64,
    /// The reference height it was compared with, m.
    pub reference_m: f64,
    /// xy samples in the region.
    pub samples: usize,
    /// Of those, how many had a zero crossing of Ψ (the rest took the random field's mean).
    pub crossings: usize,
}

/// A robust reference height of P_VRS: the median z (the table, if it holds most points).
pub fn reference_height(points: &[[f64; 3]]) -> Result<f64, Error> {
    check_finite("point", points)?;
    if points.is_empty() {
        return Err(Error::TooFewPoints {
            what: "reference height",
            got: 0,
            need: 1,
        });
    }
    let z: Vec<f64> = points.iter().map(|p| p[2]).collect();
    Ok(gp::fit::median(&z))
}

/// Classifies the disc of `radius_m` about `centre` against `reference_m`.
pub fn classify(
    gpis: &Gpis,
    centre: [f64; 2],
    radius_m: f64,
    reference_m: f64,
    config: &ClassifierConfig,
) -> Result<Classification, Error> {
    check_finite("centre", &[centre])?;
    check_positive("radius_m", radius_m)?;
    check_positive("threshold_m", config.threshold_m)?;
    check_positive("scan_step_m", config.scan_step_m)?;
    check_positive("scan_half_range_m", config.scan_half_range_m)?;
    if !reference_m.is_finite() {
        return Err(Error::BadParameter {
            name: "reference_m",
            value: reference_m,
        });
    }
    let n = config.grid_points_per_side.max(1);
    let steps = (2.0 * config.scan_half_range_m / config.scan_step_m).ceil() as usize + 1;
    // Top down.
    let zs: Vec<f64> = (0..steps)
        .map(|k| reference_m + config.scan_half_range_m - k as f64 * config.scan_step_m)
        .collect();
    // The disc's nodes of an n × n grid over its bounding square; the centre alone if none
    // falls inside (n = 2).
    let t = |k: usize| {
        if n == 1 {
            0.0
        } else {
            -1.0 + 2.0 * k as f64 / (n - 1) as f64
        }
    };
    let mut offsets: Vec<(f64, f64)> = (0..n * n)
        .map(|ij| (t(ij / n) * radius_m, t(ij % n) * radius_m))
        .filter(|(dx, dy)| dx * dx + dy * dy <= radius_m * radius_m * (1.0 + 1e-9))
        .collect();
    if offsets.is_empty() {
        offsets.push((0.0, 0.0));
    }
    let (mut sum, mut crossings) = (0.0, 0);
    for (dx, dy) in &offsets {
        let (x, y) = (centre[0] + dx, centre[1] + dy);
        let psi = gpis.column(x, y, &zs);
        let height = match first_crossing(&zs, &psi) {
            Some(z) => {
                crossings += 1;
                z
            }
            None => gpis.grf().mean_var(x, y).mean,
        };
        sum += height;
    }
    let samples = offsets.len();
    let mean_height_m = sum / samples as f64;
    let relative = mean_height_m - reference_m;
    let class = if relative < -config.threshold_m {
        TerrainClass::Hole
    } else if relative > config.threshold_m {
        TerrainClass::Object
    } else {
        TerrainClass::Flat
    };
    Ok(Classification {
        class,
        mean_height_m,
        reference_m,
        samples,
        crossings,
    })
}

/// The first z (top down) where ψ goes from > 0 to ≤ 0, interpolated linearly.
fn first_crossing(zs: &[f64], psi: &[f64]) -> Option<f64> {
    (1..zs.len())
        .find(|&k| psi[k - 1] > 0.0 && psi[k] <= 0.0)
        .map(|k| {
            let (a, b) = (psi[k - 1], psi[k]);
            zs[k - 1] + (zs[k] - zs[k - 1]) * a / (a - b)
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossing_is_interpolated() {
        let zs = [0.3, 0.2, 0.1, 0.0];
        let psi = [1.0, 0.5, -0.5, -1.0];
        let z = first_crossing(&zs, &psi).expect("crossing");
        assert!((z - 0.15).abs() < 1e-12, "{z}");
        assert_eq!(first_crossing(&zs, &[-1.0; 4]), None);
    }
}
