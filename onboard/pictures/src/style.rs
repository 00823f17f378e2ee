//! Colours, colour maps and text sizes shared by every picture.

use plotters::prelude::{ColorMap, DerivedColorMap, RGBColor, ViridisRGB};
use plotters::style::{IntoFont, TextStyle};

use crate::font::FAMILY;

/// A colour, red, green, blue.
pub type Rgb = [u8; 3];

/// Distinct colours for runs, paths and robots (Okabe-Ito, readable by colour-blind viewers;
/// its yellow left out, which vanishes on white).
pub const PALETTE: [Rgb; 7] = [
    [230, 159, 0],
    [86, 180, 233],
    [0, 158, 115],
    [213, 94, 0],
    [0, 114, 178],
    [204, 121, 167],
    [0, 0, 0],
];

/// The `i`-th colour of [`PALETTE`], cycling.
pub fn palette(i: usize) -> Rgb {
    PALETTE[i % PALETTE.len()]
}

/// `c` as a plotters colour.
pub(crate) fn rgb(c: Rgb) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

/// Obstacles (dark grey), AP markers (crimson), start (bluish green) and goal (vermilion)
/// markers, tree segments (light grey).
pub(crate) const OBSTACLE: Rgb = [110, 110, 110];
pub(crate) const AP: Rgb = [220, 20, 60];
pub(crate) const START: Rgb = [0, 158, 115];
pub(crate) const GOAL: Rgb = [213, 94, 0];
pub(crate) const TREE: Rgb = [150, 150, 150];

/// Text sizes, px. Chosen: legible at 100 % on a laptop screen in 800-1200 px wide pictures.
pub(crate) const TITLE_PX: u32 = 22;
pub(crate) const LABEL_PX: u32 = 16;
pub(crate) const TICK_PX: u32 = 14;

/// The embedded font at `px`.
pub(crate) fn text(px: u32) -> TextStyle<'static> {
    crate::font::ensure_registered();
    (FAMILY, px).into_font().into()
}

/// A colour map over t ∈ [0, 1]; values outside are clamped, non-finite ones are grey.
pub(crate) enum Colours {
    /// matplotlib's viridis (dark purple → yellow), for the RSS mean: strong is bright.
    Viridis,
    /// matplotlib's inferno (black → pale yellow), for the variance.
    Inferno(DerivedColorMap<RGBColor>),
}

impl Colours {
    pub(crate) fn viridis() -> Self {
        Self::Viridis
    }

    /// Inferno at 0, 1/8, ..., 1 (plotters has viridis but not inferno; it interpolates these).
    pub(crate) fn inferno() -> Self {
        Self::Inferno(DerivedColorMap::new(&[
            RGBColor(0, 0, 4),
            RGBColor(27, 12, 65),
            RGBColor(74, 12, 107),
            RGBColor(120, 28, 109),
            RGBColor(165, 44, 96),
            RGBColor(207, 68, 70),
            RGBColor(237, 105, 37),
            RGBColor(251, 155, 6),
            RGBColor(252, 255, 164),
        ]))
    }

    pub(crate) fn at(&self, t: f64) -> RGBColor {
        if !t.is_finite() {
            return RGBColor(128, 128, 128);
        }
        let t = t.clamp(0.0, 1.0) as f32;
        match self {
            Self::Viridis => ViridisRGB.get_color(t),
            Self::Inferno(m) => m.get_color(t),
        }
    }
}
