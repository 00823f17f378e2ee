//! The legend column right of a plot: each label once, with a sample of how it is drawn.
//!
//! plotters clamps everything a chart draws to its plotting area, so a legend beside the data
//! is drawn by plotters' own series-label box on a second, empty chart that fills the column.

use plotters::coord::Shift;
use plotters::element::{DashedPathElement, DynElement};
use plotters::prelude::{
    BLACK, ChartBuilder, Circle, DrawingArea, DrawingBackend, IntoDynElement, PathElement,
    Rectangle, SeriesLabelPosition, ShapeStyle, WHITE,
};

use crate::layout::text_size;
use crate::output::DrawError;
use crate::style::{LABEL_PX, text};
use crate::world::{MarkerKind, marker_glyph};

/// Sample width, px, and the padding inside and around the legend box.
const SAMPLE_W: i32 = 30;
const PAD: u32 = 8;

/// How an entry's sample is drawn.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Glyph {
    /// A line segment, dashed or solid.
    Line { style: ShapeStyle, dashed: bool },
    /// A disc or ring.
    Disc(ShapeStyle),
    /// A filled box (polygons) or an outlined one.
    Box(ShapeStyle),
    /// A marker.
    Marker(MarkerKind),
}

impl Glyph {
    fn element<DB: DrawingBackend>(
        self,
        (x, y): (i32, i32),
    ) -> DynElement<'static, DB, (i32, i32)> {
        let mid = (x + SAMPLE_W / 2, y);
        match self {
            Self::Line { style, dashed } => {
                let ends = vec![(x, y), (x + SAMPLE_W, y)];
                if dashed {
                    DashedPathElement::new(ends, 7, 5, style).into_dyn()
                } else {
                    PathElement::new(ends, style).into_dyn()
                }
            }
            Self::Disc(style) => Circle::new(mid, 6, style).into_dyn(),
            Self::Box(style) => {
                Rectangle::new([(x, y - 6), (x + SAMPLE_W, y + 6)], style).into_dyn()
            }
            Self::Marker(kind) => marker_glyph(kind, mid),
        }
    }
}

/// The entries of one legend, each label once, in the order first added.
#[derive(Default)]
pub(crate) struct Legend {
    entries: Vec<(String, Glyph)>,
}

impl Legend {
    /// Adds `label` drawn as `glyph` unless it is empty or already there.
    pub(crate) fn add(&mut self, label: &str, glyph: Glyph) {
        if !label.is_empty() && !self.entries.iter().any(|(l, _)| l == label) {
            self.entries.push((label.to_string(), glyph));
        }
    }

    /// Draws the legend box in the top-left corner of `area`.
    pub(crate) fn draw<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
    ) -> Result<(), DrawError> {
        if self.entries.is_empty() {
            return Ok(());
        }
        let mut chart = ChartBuilder::on(area).build_cartesian_2d(0.0..1.0, 0.0..1.0)?;
        for (label, glyph) in &self.entries {
            let glyph = *glyph;
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
                .label(label.as_str())
                .legend(move |at| glyph.element(at));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .legend_area_size(SAMPLE_W + PAD as i32)
            .margin(PAD)
            .label_font(text(LABEL_PX))
            .background_style(WHITE)
            .border_style(BLACK)
            .draw()?;
        Ok(())
    }
}

/// Width of the legend column for `labels`, px (0 when there are none).
pub(crate) fn column_width(labels: &[String]) -> u32 {
    labels
        .iter()
        .map(|l| text_size(l, LABEL_PX).0)
        .max()
        .map_or(0, |w| w + SAMPLE_W as u32 + 5 * PAD)
}
