//! The radio-map picture: the RSS mean (left) and its variance (right) of a Gaussian random
//! field, each with a colour bar in its unit, the driven paths named in a legend, the APs as
//! markers and the buildings and walls, north up.

use std::collections::HashSet;

use plotters::coord::Shift;
use plotters::prelude::{
    BLACK, ChartBuilder, Color, DrawingArea, DrawingBackend, PathElement, Polygon, Rectangle,
    ShapeStyle, WHITE,
};

use crate::layout::{Chart, Frame, beside, caption_height, fit, tick};
use crate::legend::{Glyph, Legend, column_width};
use crate::output::DrawError;
use crate::style::{Colours, LABEL_PX, TICK_PX, TITLE_PX, text};
use crate::world::{Marker, MarkerKind, NamedPath};
use crate::{Picture, PictureError, Point};

/// A regular grid of square cells; value k belongs to cell (k mod nx, k div nx).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeatGrid {
    /// Lower-left corner of cell (0, 0), m.
    pub origin_m: Point,
    /// Cell side, m.
    pub cell_m: f64,
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
}

impl HeatGrid {
    /// `nx` × `ny` cells of `cell_m` from `origin_m`.
    pub fn new(origin_m: Point, cell_m: f64, nx: usize, ny: usize) -> Self {
        Self {
            origin_m,
            cell_m,
            nx,
            ny,
        }
    }

    fn len(&self) -> usize {
        self.nx * self.ny
    }

    fn corner(&self, i: usize, j: usize) -> (f64, f64) {
        (
            self.origin_m[0] + i as f64 * self.cell_m,
            self.origin_m[1] + j as f64 * self.cell_m,
        )
    }

    fn upper(&self) -> Point {
        let (x, y) = self.corner(self.nx, self.ny);
        [x, y]
    }
}

/// What the radio-map picture shows.
#[derive(Debug, Clone, PartialEq)]
pub struct RadioMapPicture {
    /// Title over both panels.
    pub title: String,
    /// The cells.
    pub grid: HeatGrid,
    /// Predicted RSS per cell, dBm (non-finite: grey).
    pub mean: Vec<f64>,
    /// Its variance per cell, dB².
    pub var: Vec<f64>,
    /// Driven or planned paths, named in the legend.
    pub paths: Vec<NamedPath>,
    /// Access points, m.
    pub aps: Vec<Point>,
    /// Building outlines (closed polygons), m.
    pub buildings: Vec<Vec<Point>>,
    /// Walls as segments, m.
    pub walls: Vec<[Point; 2]>,
    /// The panels' captions and units and the markers' legend (the radio map's by default; a
    /// β-field names its own).
    pub labels: FieldLabels,
}

/// What a two-panel field picture calls its panels and markers.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldLabels {
    /// The mean panel's caption.
    pub mean_caption: String,
    /// Its colour bar's unit.
    pub mean_unit: String,
    /// The variance panel's caption.
    pub var_caption: String,
    /// Its colour bar's unit.
    pub var_unit: String,
    /// The markers' (`aps`) legend text.
    pub marker: String,
}

impl Default for FieldLabels {
    /// The radio map's: RSS in dBm, access points.
    fn default() -> Self {
        Self {
            mean_caption: "predicted RSS mean".into(),
            mean_unit: "mean (dBm)".into(),
            var_caption: "variance".into(),
            var_unit: "variance (dB²)".into(),
            marker: AP_LABEL.into(),
        }
    }
}

/// Largest plotting area of one panel, px. Chosen: two panels, their colour bars and the legend
/// fit a 1600 px wide screen.
const MAX_PANEL: (u32, u32) = (520, 520);
/// Gap between a panel and its colour bar, the bar's width and its tick-label area, px.
const BAR_GAP: u32 = 14;
const BAR_W: u32 = 22;
const BAR_LABELS: u32 = 70;
const BAR_SPACE: u32 = BAR_GAP + BAR_W + BAR_LABELS;
/// Colour-bar steps: smooth to the eye at a 520 px tall bar.
const BAR_STEPS: usize = 128;

const AP_LABEL: &str = "access point";
const BUILDING_LABEL: &str = "building";
const WALL_LABEL: &str = "wall";

struct Panel<'a> {
    caption: &'a str,
    unit: &'a str,
    values: &'a [f64],
    colours: Colours,
}

impl RadioMapPicture {
    /// A picture of `mean` and `var` on `grid` with no overlays.
    pub fn new(title: impl Into<String>, grid: HeatGrid, mean: Vec<f64>, var: Vec<f64>) -> Self {
        Self {
            title: title.into(),
            grid,
            mean,
            var,
            paths: Vec::new(),
            aps: Vec::new(),
            buildings: Vec::new(),
            walls: Vec::new(),
            labels: FieldLabels::default(),
        }
    }

    /// Every legend text, once.
    pub fn legend_labels(&self) -> Vec<String> {
        let mut seen = HashSet::new();
        let fixed = [
            (!self.buildings.is_empty()).then_some(BUILDING_LABEL),
            (!self.walls.is_empty()).then_some(WALL_LABEL),
        ];
        let ap = (!self.aps.is_empty()).then_some(self.labels.marker.as_str());
        fixed
            .into_iter()
            .flatten()
            .chain(self.paths.iter().map(|p| p.name.as_str()))
            .chain(ap)
            .filter(|l| !l.is_empty() && seen.insert(*l))
            .map(str::to_string)
            .collect()
    }

    fn frames(&self) -> [Frame; 2] {
        let [lo, hi] = [self.grid.origin_m, self.grid.upper()];
        let plot = fit(hi[0] - lo[0], hi[1] - lo[1], MAX_PANEL, 160);
        let frame = |caption: &str, right| Frame {
            plot,
            caption: caption.into(),
            right,
        };
        [
            frame(&self.labels.mean_caption, BAR_SPACE),
            frame(
                &self.labels.var_caption,
                BAR_SPACE + column_width(&self.legend_labels()),
            ),
        ]
    }

    fn title_height(&self) -> u32 {
        caption_height(&self.title, TITLE_PX + 4)
    }

    fn draw_overlay<'a, DB: DrawingBackend + 'a>(
        &self,
        chart: &mut Chart<'a, DB>,
        legend: &mut Legend,
    ) -> Result<(), DrawError> {
        for b in &self.buildings {
            let pts: Vec<(f64, f64)> = b.iter().map(|q| (q[0], q[1])).collect();
            let fill = WHITE.mix(0.45).filled();
            chart.draw_series(std::iter::once(Polygon::new(pts.clone(), fill)))?;
            let mut ring = pts;
            ring.extend(ring.first().copied());
            let edge = ShapeStyle::from(BLACK).stroke_width(2);
            chart.draw_series(std::iter::once(PathElement::new(ring, edge)))?;
            legend.add(BUILDING_LABEL, Glyph::Box(edge));
        }
        if !self.walls.is_empty() {
            let style = ShapeStyle::from(BLACK).stroke_width(4);
            chart.draw_series(
                self.walls
                    .iter()
                    .map(|[a, b]| PathElement::new(vec![(a[0], a[1]), (b[0], b[1])], style)),
            )?;
            legend.add(
                WALL_LABEL,
                Glyph::Line {
                    style,
                    dashed: false,
                },
            );
        }
        for p in &self.paths {
            p.draw(chart, legend)?;
        }
        for ap in &self.aps {
            Marker::new(MarkerKind::AccessPoint, *ap, &self.labels.marker).draw(chart, legend)?;
        }
        Ok(())
    }
}

/// The smallest and largest finite value, widened to a non-empty range.
fn finite_range(v: &[f64]) -> (f64, f64) {
    let (lo, hi) = v
        .iter()
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(*x), b.max(*x))
        });
    if lo > hi {
        (0.0, 1.0)
    } else if hi - lo < 1e-9 {
        (lo - 0.5, hi + 0.5)
    } else {
        (lo, hi)
    }
}

/// A vertical colour bar over `range` in `unit`, high at the top, filling `area`.
fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    colours: &Colours,
    (lo, hi): (f64, f64),
    unit: &str,
) -> Result<(), DrawError> {
    let mut bar = ChartBuilder::on(area)
        .right_y_label_area_size(BAR_LABELS)
        .build_cartesian_2d(0.0..1.0, lo..hi)?;
    let step = (hi - lo) / BAR_STEPS as f64;
    bar.draw_series((0..BAR_STEPS).map(|k| {
        let v0 = lo + k as f64 * step;
        let c = colours.at((k as f64 + 0.5) / BAR_STEPS as f64);
        Rectangle::new([(0.0, v0), (1.0, v0 + step)], c.filled())
    }))?;
    bar.configure_mesh()
        .disable_x_axis()
        .disable_mesh()
        .y_labels(8)
        .y_label_formatter(&tick)
        .y_desc(unit)
        .label_style(text(TICK_PX))
        .axis_desc_style(text(LABEL_PX))
        .draw()?;
    Ok(())
}

impl Picture for RadioMapPicture {
    fn size(&self) -> (u32, u32) {
        let [a, b] = self.frames().map(|f| f.size());
        (a.0 + b.0, self.title_height() + a.1.max(b.1))
    }

    fn check(&self) -> Result<(), PictureError> {
        let g = &self.grid;
        if g.len() == 0 || !(g.cell_m.is_finite() && g.cell_m > 0.0) {
            return Err(PictureError::Empty(format!("radio map grid {g:?}")));
        }
        if self.mean.len() != g.len() || self.var.len() != g.len() {
            return Err(PictureError::Empty(format!(
                "radio map of {} cells with {} means and {} variances",
                g.len(),
                self.mean.len(),
                self.var.len()
            )));
        }
        Ok(())
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError> {
        root.titled(&self.title, text(TITLE_PX + 4))?;
        let top = self.title_height();
        let panels = [
            Panel {
                caption: &self.labels.mean_caption,
                unit: &self.labels.mean_unit,
                values: &self.mean,
                colours: Colours::viridis(),
            },
            Panel {
                caption: &self.labels.var_caption,
                unit: &self.labels.var_unit,
                values: &self.var,
                colours: Colours::inferno(),
            },
        ];
        let g = self.grid;
        let [lo, hi] = [g.origin_m, g.upper()];
        let mut x0 = 0;
        for (n, (panel, frame)) in panels.iter().zip(self.frames()).enumerate() {
            debug_assert_eq!(panel.caption, frame.caption);
            let size = frame.size();
            let area = root.clone().shrink((x0, top), size);
            x0 += size.0;
            let mut chart =
                frame.chart(&area, lo[0]..hi[0], lo[1]..hi[1], ("x (m)", "y (m)"), false)?;
            let range = finite_range(panel.values);
            let norm = |v: f64| (v - range.0) / (range.1 - range.0);
            chart.draw_series((0..g.len()).map(|k| {
                let (i, j) = (k % g.nx, k / g.nx);
                let c = panel.colours.at(norm(panel.values[k]));
                Rectangle::new([g.corner(i, j), g.corner(i + 1, j + 1)], c.filled())
            }))?;
            let mut legend = Legend::default();
            self.draw_overlay(&mut chart, &mut legend)?;
            let bar_area = beside(root, &chart, BAR_GAP, BAR_W + BAR_LABELS);
            colour_bar(&bar_area, &panel.colours, range, panel.unit)?;
            if n == 1 {
                legend.draw(&beside(root, &chart, BAR_SPACE, frame.right - BAR_SPACE))?;
            }
        }
        Ok(())
    }
}
