//! Pixel layout shared by the pictures: a chart's frame (caption, label areas, a legend column
//! on the right) and equal-aspect fitting of world extents.

use std::ops::Range;

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::{
    BLACK, Cartesian2d, ChartBuilder, ChartContext, Color, DrawingArea, DrawingBackend, TRANSPARENT,
};

use crate::output::DrawError;
use crate::style::{LABEL_PX, TICK_PX, TITLE_PX, text};

/// A chart over metres (or seconds and dBm).
pub(crate) type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Space around the plotting area, px. Chosen: room for tick labels like "-100" and a rotated
/// axis description at the tick and label sizes of `style`.
pub(crate) const Y_LABEL_AREA: u32 = 68;
pub(crate) const X_LABEL_AREA: u32 = 52;
pub(crate) const MARGIN: u32 = 12;

/// Height of a caption in `font_px` as plotters lays it out (`DrawingArea::titled`: the text's
/// height plus twice min(height / 2, 5)).
pub(crate) fn caption_height(title: &str, font_px: u32) -> u32 {
    let h = text_size(title, font_px).1;
    h + 2 * (h / 2).min(5)
}

/// Width and height of `s` in the embedded font at `font_px`.
pub(crate) fn text_size(s: &str, font_px: u32) -> (u32, u32) {
    // Layout only fails for a font that did not load; then no text is drawn either.
    text(font_px).font.box_size(s).unwrap_or((0, font_px))
}

/// The largest (width, height) no bigger than `max` with width / height = `dx / dy`, at least
/// `min` px on each side.
pub(crate) fn fit(dx: f64, dy: f64, max: (u32, u32), min: u32) -> (u32, u32) {
    let aspect = if dx > 0.0 && dy > 0.0 && (dx / dy).is_finite() {
        dx / dy
    } else {
        1.0
    };
    let (mw, mh) = (max.0 as f64, max.1 as f64);
    let (w, h) = if mw / mh > aspect {
        (mh * aspect, mh)
    } else {
        (mw, mw / aspect)
    };
    ((w.round() as u32).max(min), (h.round() as u32).max(min))
}

/// A tick label: at most two decimals, trailing zeros dropped ("10", "2.5", "-0.25").
pub(crate) fn tick(v: &f64) -> String {
    let s = format!("{v:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

/// A chart with a caption, left and bottom axes and `right` px of free space beside the
/// plotting area, whose size is exactly `plot`.
pub(crate) struct Frame {
    /// Plotting area, px.
    pub plot: (u32, u32),
    /// Caption text.
    pub caption: String,
    /// Free space right of the plotting area (legend, colour bar), px.
    pub right: u32,
}

impl Frame {
    fn top(&self) -> u32 {
        caption_height(&self.caption, TITLE_PX) + MARGIN
    }

    /// The whole area the frame takes.
    pub(crate) fn size(&self) -> (u32, u32) {
        (
            MARGIN + Y_LABEL_AREA + self.plot.0 + self.right + MARGIN,
            self.top() + self.plot.1 + X_LABEL_AREA + MARGIN,
        )
    }

    /// Builds the chart in the top-left corner of `area` over `x` × `y`, with its mesh:
    /// ticks, axis descriptions `x_desc` and `y_desc`, no grid lines when `grid` is false.
    pub(crate) fn chart<'a, DB: DrawingBackend>(
        &self,
        area: &'a DrawingArea<DB, Shift>,
        x: Range<f64>,
        y: Range<f64>,
        (x_desc, y_desc): (&str, &str),
        grid: bool,
    ) -> Result<Chart<'a, DB>, DrawError> {
        let (w, h) = self.size();
        let area_w = area.dim_in_pixel().0;
        let mut chart = ChartBuilder::on(area)
            .caption(&self.caption, text(TITLE_PX))
            .margin_top(MARGIN)
            .margin_left(MARGIN)
            .margin_right(area_w.saturating_sub(w) + self.right + MARGIN)
            .margin_bottom(area.dim_in_pixel().1.saturating_sub(h) + MARGIN)
            .x_label_area_size(X_LABEL_AREA)
            .y_label_area_size(Y_LABEL_AREA)
            .build_cartesian_2d(x, y)?;
        let mut mesh = chart.configure_mesh();
        mesh.x_desc(x_desc)
            .y_desc(y_desc)
            .label_style(text(TICK_PX))
            .axis_desc_style(text(LABEL_PX))
            .x_labels(8)
            .y_labels(8)
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .bold_line_style(BLACK.mix(0.12))
            .light_line_style(TRANSPARENT);
        if !grid {
            mesh.disable_mesh();
        }
        mesh.draw()?;
        Ok(chart)
    }
}

/// The area `gap` px right of `chart`'s plotting area, `width` px wide and as tall, on `root`
/// (the area the chart was built on or one containing it).
pub(crate) fn beside<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    chart: &Chart<'_, DB>,
    gap: u32,
    width: u32,
) -> DrawingArea<DB, Shift> {
    let (xs, ys) = chart.plotting_area().get_pixel_range();
    let (bx, by) = root.get_base_pixel();
    root.clone().shrink(
        (
            (xs.end - bx).max(0) as u32 + gap,
            (ys.start - by).max(0) as u32,
        ),
        (width, ys.len() as u32),
    )
}
