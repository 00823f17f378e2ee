//! The pictures of a `registration` mission: the error over the growing sub-map per set-up
//! (annex F fig. 6), and one registered sub-map on the UAV map from above and obliquely (figs.
//! 4-5).

use std::path::Path;

use ::pictures::{CloudLayer, CloudPicture, Series, SeriesPicture};
use ::registration::RegistrationResult;

use super::report::Cell;
use super::sweep::SizeResult;
use crate::error::MissionError;

fn write(path: &Path, picture: &impl ::pictures::Picture) -> Result<String, MissionError> {
    ::pictures::write(path, picture).map_err(|e| MissionError::Runtime(e.to_string()))?;
    Ok(path.display().to_string())
}

/// The median error over the sub-map's size, one curve per realization, for `setup`:
/// `errors_<setup>.png` (translation) and `rotation_<setup>.png`. Nothing when no cell of the
/// set-up registered.
pub fn error_curves(
    name: &str,
    setup: &str,
    cells: &[Cell],
    out: &Path,
) -> Result<Vec<String>, MissionError> {
    let cells: Vec<&Cell> = cells.iter().filter(|c| c.setup == setup).collect();
    let curves = |f: fn(&SizeResult) -> Option<f64>| -> Vec<Series> {
        cells
            .iter()
            .map(|c| Series {
                name: c.method.name().into(),
                points: c
                    .sizes
                    .iter()
                    .filter_map(|s| f(s).map(|e| (f64::from(s.scans), e)))
                    .collect(),
            })
            .filter(|s| !s.points.is_empty())
            .collect()
    };
    let max_scans = cells
        .iter()
        .flat_map(|c| c.sizes.iter().map(|s| f64::from(s.scans)))
        .fold(1.0, f64::max);
    let mut written = Vec::new();
    let translation: fn(&SizeResult) -> Option<f64> = |s| s.e_t_m.median;
    let rotation: fn(&SizeResult) -> Option<f64> = |s| s.e_r_deg.median;
    for (file, what, unit, f) in [
        (
            "errors",
            "translation error",
            "e_t, median (m)",
            translation,
        ),
        ("rotation", "rotation error", "e_r, median (°)", rotation),
    ] {
        let series = curves(f);
        if series.is_empty() {
            continue;
        }
        let top = series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.1))
            .fold(1.0, f64::max);
        let picture = SeriesPicture::curves(
            format!("{name}, {setup}: {what} over the sub-map"),
            series,
            ("UGV sub-map (scans)", unit),
            ((0.0, max_scans + 1.0), (0.0, top * 1.05)),
        );
        written.push(write(&out.join(format!("{file}_{setup}.png")), &picture)?);
    }
    Ok(written)
}

/// The registered sub-map (red) on the UAV map (grey, thinned to at most 80 000 points) from
/// above (`aligned_top.png`) and obliquely from the south-west (`aligned_oblique.png`).
pub fn aligned(
    title: &str,
    source: &[[f32; 3]],
    target: &[[f32; 3]],
    result: &RegistrationResult,
    out: &Path,
) -> Result<Vec<String>, MissionError> {
    let t = result.transform;
    let placed: Vec<[f64; 3]> = source
        .iter()
        .map(|p| {
            let p = p.map(f64::from);
            core::array::from_fn(|i| t[i][0] * p[0] + t[i][1] * p[1] + t[i][2] * p[2] + t[i][3])
        })
        .collect();
    let step = target.len().div_ceil(80_000).max(1);
    let target: Vec<[f64; 3]> = target
        .iter()
        .step_by(step)
        .map(|p| p.map(f64::from))
        .collect();
    // The oblique view: looking along d (north-east), 35° down; farther points sit higher.
    let el = 35f64.to_radians();
    let d = [std::f64::consts::FRAC_1_SQRT_2; 2];
    let oblique = |p: &[f64; 3]| {
        let right = p[0] * d[1] - p[1] * d[0];
        let depth = p[0] * d[0] + p[1] * d[1];
        [right, p[2] * el.cos() + depth * el.sin()]
    };
    let layers = |project: &dyn Fn(&[f64; 3]) -> [f64; 2]| {
        vec![
            CloudLayer {
                name: "UAV map".into(),
                points: target.iter().map(project).collect(),
                colour: [150, 150, 150],
                radius_px: 0,
            },
            CloudLayer {
                name: "UGV sub-map, registered".into(),
                points: placed.iter().map(project).collect(),
                colour: [213, 40, 20],
                radius_px: 1,
            },
        ]
    };
    let top = CloudPicture::new(
        format!("{title}: from above"),
        layers(&|p| [p[0], p[1]]),
        ("x (m, UAV map)", "y (m, UAV map)"),
    );
    let side = CloudPicture::new(
        format!("{title}: oblique, looking north-east 35° down"),
        layers(&oblique),
        ("across the view (m)", "up the view (m)"),
    );
    Ok(vec![
        write(&out.join("aligned_top.png"), &top)?,
        write(&out.join("aligned_oblique.png"), &side)?,
    ])
}
