//! The tactile missions' pictures (`--out`):
//! - explore: the cloud from above with the step's targets and where each touch ended
//!   (`TAG_targets.png`), and the iso-surface's vertices from above and from the side, coloured
//!   by their height against the table (`TAG_iso.png`, `TAG_iso_side.png`);
//! - deform: the β-field's mean and variance with the pushes (`TAG_beta.png`).

use std::path::Path;

use ::pictures::{CloudLayer, CloudPicture, FieldLabels, HeatGrid, RadioMapPicture};
use planners::deform_service::{PushResult, beta_grid, grid_bounds};
use settings::tactile::DeformPlanner;

use crate::error::MissionError;

fn write(path: &Path, picture: &impl ::pictures::Picture) -> Result<(), MissionError> {
    ::pictures::write(path, picture)
        .map_err(|e| MissionError::Runtime(format!("{}: {e}", path.display())))
}

fn layer(name: &str, points: Vec<[f64; 2]>, colour: [u8; 3], radius_px: u32) -> CloudLayer {
    CloudLayer {
        name: name.into(),
        points,
        colour,
        radius_px,
    }
}

fn table_picture(title: String, layers: Vec<CloudLayer>, axes: (&str, &str)) -> CloudPicture {
    let mut p = CloudPicture::new(title, layers, axes);
    p.min_margin_m = 0.01;
    p
}

/// The cloud from above, the targets and the touches' ends.
pub fn targets(
    path: &Path,
    title: &str,
    cloud: &[[f32; 3]],
    targets: &[[f64; 3]],
    ends: &[[f64; 3]],
) -> Result<(), MissionError> {
    let xy = |p: &[f64; 3]| [p[0], p[1]];
    let layers = vec![
        layer(
            "depth camera's cloud (voxel grid)",
            cloud
                .iter()
                .map(|p| [f64::from(p[0]), f64::from(p[1])])
                .collect(),
            [150, 150, 150],
            0,
        ),
        layer(
            "target (most uncertain triangle)",
            targets.iter().map(xy).collect(),
            [213, 94, 0],
            6,
        ),
        layer(
            "touch's end",
            ends.iter().map(xy).collect(),
            [0, 114, 178],
            4,
        ),
    ];
    write(
        path,
        &table_picture(title.into(), layers, ("x (m)", "y (m)")),
    )
}

/// The iso-surface's vertices from above (`top`) and from the side (`side`), below the table
/// by more than `threshold_m` in blue, above it in vermilion, the rest grey.
pub fn iso_surface(
    top: &Path,
    side: &Path,
    title: &str,
    vertices: &[[f64; 3]],
    table_m: f64,
    threshold_m: f64,
) -> Result<(), MissionError> {
    let band = |lo: f64, hi: f64| -> Vec<[f64; 3]> {
        vertices
            .iter()
            .filter(|v| (lo..hi).contains(&(v[2] - table_m)))
            .copied()
            .collect()
    };
    let bands = [
        (
            "below the table (hole)",
            band(f64::NEG_INFINITY, -threshold_m),
            [0, 114, 178],
        ),
        (
            "at the table",
            band(-threshold_m, threshold_m),
            [170, 170, 170],
        ),
        (
            "above the table (object)",
            band(threshold_m, f64::INFINITY),
            [213, 94, 0],
        ),
    ];
    let layers = |f: fn(&[f64; 3]) -> [f64; 2]| -> Vec<CloudLayer> {
        bands
            .iter()
            .filter(|(_, v, _)| !v.is_empty())
            .map(|(name, v, c)| layer(name, v.iter().map(f).collect(), *c, 1))
            .collect()
    };
    write(
        top,
        &table_picture(
            format!("{title}: iso-surface from above"),
            layers(|v| [v[0], v[1]]),
            ("x (m)", "y (m)"),
        ),
    )?;
    write(
        side,
        &table_picture(
            format!("{title}: iso-surface from the side"),
            layers(|v| [v[0], v[2]]),
            ("x (m)", "z (m)"),
        ),
    )
}

/// The β-field of `pushes` over the surface `cloud` (the planner's grid and kernel).
pub fn beta_field(
    path: &Path,
    title: &str,
    p: &DeformPlanner,
    cloud: &[[f32; 3]],
    pushes: &[PushResult],
) -> Result<(), MissionError> {
    let points: Vec<[f64; 3]> = cloud.iter().map(|q| q.map(f64::from)).collect();
    let Some(bounds) = grid_bounds(&points) else {
        return Ok(());
    };
    let Some((grid, mean, var)) = beta_grid(p, bounds, pushes) else {
        return Ok(());
    };
    let heat = HeatGrid::new(
        [
            grid.origin_xy[0] - grid.spacing_m / 2.0,
            grid.origin_xy[1] - grid.spacing_m / 2.0,
        ],
        grid.spacing_m,
        grid.nx,
        grid.ny,
    );
    let mut picture = RadioMapPicture::new(title, heat, mean, var);
    picture.labels = FieldLabels {
        mean_caption: "β-field mean".into(),
        mean_unit: "β".into(),
        var_caption: format!("β-field variance (T_h {})", p.variance_threshold),
        var_unit: "variance".into(),
        marker: "push".into(),
    };
    picture.aps = pushes.iter().map(|q| q.xy).collect();
    write(path, &picture)
}
