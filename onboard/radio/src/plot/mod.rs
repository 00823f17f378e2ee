//! Pictures people would rather see than read (DESIGN.md): radio-map mean and variance with
//! paths and AP markers, and RSS over time with the connection threshold, as PNG.

mod map;
mod raster;
mod series;

use std::path::PathBuf;

pub use map::{MapOverlay, render_radio_map, write_radio_map_png};
pub use raster::{Canvas, Rgb};
pub use series::{Series, render_rss_plot, write_rss_plot_png};

/// Why a picture was not written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The file could not be created.
    #[error("{}: {source}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// PNG encoding failed.
    #[error("{}: PNG encoding: {reason}", .path.display())]
    Png {
        /// The file.
        path: PathBuf,
        /// The encoder's message.
        reason: String,
    },
    /// Nothing to draw.
    #[error("nothing to plot: {0}")]
    Empty(String),
}

/// Distinct colours for paths and series (Okabe-Ito, readable by colour-blind viewers).
pub const PALETTE: [Rgb; 6] = [
    [230, 159, 0],
    [86, 180, 233],
    [0, 158, 115],
    [240, 228, 66],
    [213, 94, 0],
    [204, 121, 167],
];

/// Colour-map key points (matplotlib's viridis at 0, 1/8, ..., 1).
const VIRIDIS: [Rgb; 9] = [
    [68, 1, 84],
    [72, 40, 120],
    [62, 73, 137],
    [49, 104, 142],
    [38, 130, 142],
    [31, 158, 137],
    [53, 183, 121],
    [110, 206, 88],
    [253, 231, 37],
];

/// Colour-map key points (matplotlib's inferno at 0, 1/8, ..., 1).
const INFERNO: [Rgb; 9] = [
    [0, 0, 4],
    [27, 12, 65],
    [74, 12, 107],
    [120, 28, 109],
    [165, 44, 96],
    [207, 68, 70],
    [237, 105, 37],
    [251, 155, 6],
    [252, 255, 164],
];

fn lerp_map(stops: &[Rgb; 9], t: f64) -> Rgb {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let f = t * 8.0;
    let i = (f.floor() as usize).min(7);
    let s = f - i as f64;
    let (a, b) = (stops[i], stops[i + 1]);
    [0, 1, 2].map(|k| (a[k] as f64 + s * (b[k] as f64 - a[k] as f64)).round() as u8)
}

/// Viridis at t ∈ [0, 1] (dark purple → yellow); used for the RSS mean (strong = yellow).
pub fn viridis(t: f64) -> Rgb {
    lerp_map(&VIRIDIS, t)
}

/// Inferno at t ∈ [0, 1] (black → pale yellow); used for the variance.
pub fn inferno(t: f64) -> Rgb {
    lerp_map(&INFERNO, t)
}

#[cfg(test)]
mod tests;
