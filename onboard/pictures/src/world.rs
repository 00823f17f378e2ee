//! A map of the world, north up, equal scale on both axes: obstacles, tree segments, named
//! paths, robot discs and markers, with a legend naming each labelled thing once.

use std::collections::HashSet;

use plotters::coord::Shift;
use plotters::prelude::{
    Circle, Color, Cross, DashedLineSeries, DrawingArea, DrawingBackend, IntoDynElement,
    LineSeries, PathElement, Polygon as PolygonElement, ShapeStyle, TriangleMarker,
};

use crate::layout::{Chart, Frame, beside, fit};
use crate::legend::{Glyph, Legend, column_width};
use crate::output::DrawError;
use crate::style::{AP, GOAL, START, TREE, rgb};
use crate::{Picture, PictureError, Point, Rgb};

/// How a path is stroked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathStyle {
    /// Colour.
    pub colour: Rgb,
    /// Dashed (plans) or solid (what was driven).
    pub dashed: bool,
    /// Line width, px.
    pub width_px: u32,
}

/// A polyline with the name the legend gives it ("RCAMP", "robot 0 planned", ...). Paths that
/// share a name share one legend entry; an empty name has none.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedPath {
    /// Legend text.
    pub name: String,
    /// Vertices, m.
    pub points: Vec<Point>,
    /// Stroke.
    pub style: PathStyle,
}

impl NamedPath {
    /// A solid 2 px line.
    pub fn solid(name: impl Into<String>, points: Vec<Point>, colour: Rgb) -> Self {
        Self {
            name: name.into(),
            points,
            style: PathStyle {
                colour,
                dashed: false,
                width_px: 2,
            },
        }
    }

    /// A dashed 1 px line.
    pub fn dashed(name: impl Into<String>, points: Vec<Point>, colour: Rgb) -> Self {
        Self {
            name: name.into(),
            points,
            style: PathStyle {
                colour,
                dashed: true,
                width_px: 1,
            },
        }
    }

    /// The same path `px` wide.
    pub fn width(mut self, px: u32) -> Self {
        self.style.width_px = px;
        self
    }

    /// Draws the path on `chart`, with a legend entry unless its name was `seen` already.
    pub(crate) fn draw<'a, DB: DrawingBackend + 'a>(
        &self,
        chart: &mut Chart<'a, DB>,
        legend: &mut Legend,
    ) -> Result<(), DrawError> {
        let s = self.style;
        let style = ShapeStyle::from(rgb(s.colour)).stroke_width(s.width_px);
        let pts = self.points.iter().map(|p| (p[0], p[1]));
        // Dash and gap, px. Chosen: long enough to read as dashes at 1-2 px width.
        if s.dashed {
            chart.draw_series(DashedLineSeries::new(pts, 7, 5, style))?;
        } else {
            chart.draw_series(LineSeries::new(pts, style))?;
        }
        legend.add(
            &self.name,
            Glyph::Line {
                style,
                dashed: s.dashed,
            },
        );
        Ok(())
    }
}

/// A disc or ring of a radius in metres: an obstacle, a clearance halo, a robot.
#[derive(Debug, Clone, PartialEq)]
pub struct Disc {
    /// Centre, m.
    pub centre: Point,
    /// Radius, m (drawn at least 2 px, so point obstacles show).
    pub r_m: f64,
    /// Colour.
    pub colour: Rgb,
    /// Filled, or only the outline.
    pub filled: bool,
    /// Opacity of the fill or outline, 0..1.
    pub opacity: f64,
    /// Legend text; discs that share it share one entry, empty has none.
    pub label: String,
}

impl Disc {
    /// A filled opaque disc.
    pub fn filled(centre: Point, r_m: f64, colour: Rgb) -> Self {
        Self {
            centre,
            r_m,
            colour,
            filled: true,
            opacity: 1.0,
            label: String::new(),
        }
    }

    /// An opaque ring.
    pub fn ring(centre: Point, r_m: f64, colour: Rgb) -> Self {
        Self {
            filled: false,
            ..Self::filled(centre, r_m, colour)
        }
    }

    /// The same disc with a legend label.
    pub fn labelled(mut self, label: impl Into<String>) -> Self {
        self.label = label.into();
        self
    }

    /// The same disc at `opacity`.
    pub fn opacity(mut self, opacity: f64) -> Self {
        self.opacity = opacity;
        self
    }

    fn style(&self) -> ShapeStyle {
        let c = rgb(self.colour).mix(self.opacity.clamp(0.0, 1.0));
        if self.filled {
            c.filled()
        } else {
            ShapeStyle::from(c).stroke_width(1)
        }
    }
}

/// A filled polygon: a building, a wall, a polygonal obstacle.
#[derive(Debug, Clone, PartialEq)]
pub struct Polygon {
    /// Vertices, m, in order (closed implicitly).
    pub points: Vec<Point>,
    /// Fill colour (the outline is drawn darker).
    pub colour: Rgb,
    /// Legend text, shared like [`Disc::label`].
    pub label: String,
}

/// What a marker shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MarkerKind {
    /// Where a robot started: a green triangle.
    Start,
    /// A goal: a vermilion cross.
    Goal,
    /// A WiFi access point: a crimson triangle.
    AccessPoint,
}

/// A point of interest drawn at a fixed pixel size.
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    /// Position, m.
    pub at: Point,
    /// Kind.
    pub kind: MarkerKind,
    /// Legend text, shared like [`Disc::label`].
    pub label: String,
}

impl Marker {
    /// A marker of `kind` at `at` with a legend label.
    pub fn new(kind: MarkerKind, at: Point, label: impl Into<String>) -> Self {
        Self {
            at,
            kind,
            label: label.into(),
        }
    }

    /// Draws the marker on `chart`, with a legend entry unless its label was `seen` already.
    pub(crate) fn draw<'a, DB: DrawingBackend + 'a>(
        &self,
        chart: &mut Chart<'a, DB>,
        legend: &mut Legend,
    ) -> Result<(), DrawError> {
        let at = (self.at[0], self.at[1]);
        match self.kind {
            MarkerKind::Start => chart.draw_series(std::iter::once(TriangleMarker::new(
                at,
                9,
                rgb(START).filled(),
            )))?,
            MarkerKind::Goal => chart.draw_series(std::iter::once(Cross::new(
                at,
                7,
                ShapeStyle::from(rgb(GOAL)).stroke_width(3),
            )))?,
            MarkerKind::AccessPoint => chart.draw_series(std::iter::once(TriangleMarker::new(
                at,
                9,
                rgb(AP).filled(),
            )))?,
        };
        legend.add(&self.label, Glyph::Marker(self.kind));
        Ok(())
    }
}

/// The legend sample of a marker of `kind` at `at`.
pub(crate) fn marker_glyph<DB: DrawingBackend>(
    kind: MarkerKind,
    at: (i32, i32),
) -> plotters::element::DynElement<'static, DB, (i32, i32)> {
    match kind {
        MarkerKind::Start => TriangleMarker::new(at, 7, rgb(START).filled()).into_dyn(),
        MarkerKind::Goal => {
            Cross::new(at, 6, ShapeStyle::from(rgb(GOAL)).stroke_width(3)).into_dyn()
        }
        MarkerKind::AccessPoint => TriangleMarker::new(at, 7, rgb(AP).filled()).into_dyn(),
    }
}

/// A map of the world. Drawn bottom to top: polygons, discs, segments, paths, markers.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldPicture {
    /// Title.
    pub title: String,
    /// The box shown, (min, max) corners, m.
    pub bounds: [Point; 2],
    /// Filled polygons.
    pub polygons: Vec<Polygon>,
    /// Discs and rings.
    pub discs: Vec<Disc>,
    /// Thin grey segments (an RRT tree), m.
    pub segments: Vec<[Point; 2]>,
    /// The segments' legend text (empty: none).
    pub segments_label: String,
    /// Named paths.
    pub paths: Vec<NamedPath>,
    /// Markers.
    pub markers: Vec<Marker>,
}

/// Largest plotting area of a world picture, px. Chosen: fits a laptop screen beside the legend.
const MAX_PLOT: (u32, u32) = (900, 720);

impl WorldPicture {
    /// An empty picture of `bounds`.
    pub fn new(title: impl Into<String>, bounds: [Point; 2]) -> Self {
        Self {
            title: title.into(),
            bounds,
            polygons: Vec::new(),
            discs: Vec::new(),
            segments: Vec::new(),
            segments_label: String::new(),
            paths: Vec::new(),
            markers: Vec::new(),
        }
    }

    /// Every legend text, once, in drawing order.
    pub fn legend_labels(&self) -> Vec<String> {
        let mut seen = HashSet::new();
        let labels = self
            .polygons
            .iter()
            .map(|p| &p.label)
            .chain(self.discs.iter().map(|d| &d.label))
            .chain(std::iter::once(&self.segments_label).filter(|_| !self.segments.is_empty()))
            .chain(self.paths.iter().map(|p| &p.name))
            .chain(self.markers.iter().map(|m| &m.label));
        labels
            .filter(|l| !l.is_empty() && seen.insert(l.as_str()))
            .cloned()
            .collect()
    }

    /// Pixels per metre of the plotting area.
    pub(crate) fn px_per_m(&self) -> f64 {
        self.frame().plot.0 as f64 / self.span().0
    }

    fn span(&self) -> (f64, f64) {
        let [lo, hi] = self.bounds;
        (hi[0] - lo[0], hi[1] - lo[1])
    }

    fn frame(&self) -> Frame {
        let (dx, dy) = self.span();
        Frame {
            plot: fit(dx, dy, MAX_PLOT, 200),
            caption: self.title.clone(),
            right: column_width(&self.legend_labels()),
        }
    }
}

impl Picture for WorldPicture {
    fn size(&self) -> (u32, u32) {
        self.frame().size()
    }

    fn check(&self) -> Result<(), PictureError> {
        let (dx, dy) = self.span();
        let finite = self.bounds.iter().flatten().all(|v| v.is_finite());
        if finite && dx > 0.0 && dy > 0.0 {
            Ok(())
        } else {
            Err(PictureError::Empty(format!(
                "world bounds {:?} enclose no area",
                self.bounds
            )))
        }
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError> {
        let frame = self.frame();
        let [lo, hi] = self.bounds;
        let mut chart = frame.chart(root, lo[0]..hi[0], lo[1]..hi[1], ("x (m)", "y (m)"), true)?;
        let px_per_m = self.px_per_m();
        let mut legend = Legend::default();
        for p in &self.polygons {
            let pts: Vec<(f64, f64)> = p.points.iter().map(|q| (q[0], q[1])).collect();
            let fill = rgb(p.colour);
            let mut ring = pts.clone();
            ring.extend(ring.first().copied());
            chart.draw_series(std::iter::once(PolygonElement::new(
                pts,
                fill.mix(0.85).filled(),
            )))?;
            chart.draw_series(std::iter::once(PathElement::new(
                ring,
                fill.stroke_width(1),
            )))?;
            legend.add(&p.label, Glyph::Box(fill.filled()));
        }
        for d in &self.discs {
            let r_px = ((d.r_m * px_per_m).round() as i32).max(2);
            let style = d.style();
            chart.draw_series(std::iter::once(Circle::new(
                (d.centre[0], d.centre[1]),
                r_px,
                style,
            )))?;
            legend.add(&d.label, Glyph::Disc(style));
        }
        if !self.segments.is_empty() {
            let style = ShapeStyle::from(rgb(TREE).mix(0.8)).stroke_width(1);
            chart.draw_series(
                self.segments
                    .iter()
                    .map(|[a, b]| PathElement::new(vec![(a[0], a[1]), (b[0], b[1])], style)),
            )?;
            legend.add(
                &self.segments_label,
                Glyph::Line {
                    style,
                    dashed: false,
                },
            );
        }
        for p in &self.paths {
            p.draw(&mut chart, &mut legend)?;
        }
        for m in &self.markers {
            m.draw(&mut chart, &mut legend)?;
        }
        legend.draw(&beside(root, &chart, 0, frame.right))?;
        Ok(())
    }
}
