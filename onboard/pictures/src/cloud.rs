//! Point clouds projected on a plane: registered UAV and UGV maps seen from above or obliquely
//! (annex F figs. 4-5), one colour per cloud, equal aspect.

use plotters::coord::Shift;
use plotters::prelude::{Circle, DrawingArea, DrawingBackend, ShapeStyle};

use crate::layout::{Frame, beside, fit};
use crate::legend::{Glyph, Legend, column_width};
use crate::output::DrawError;
use crate::style::{Rgb, rgb};
use crate::{Picture, PictureError};

/// One cloud, already projected to the picture's plane (m).
#[derive(Debug, Clone, PartialEq)]
pub struct CloudLayer {
    /// Legend text ("UAV map", "UGV sub-map, registered").
    pub name: String,
    /// Projected points; non-finite ones are left out.
    pub points: Vec<[f64; 2]>,
    /// Colour.
    pub colour: Rgb,
    /// Dot radius, px (0: one pixel).
    pub radius_px: u32,
}

/// Clouds drawn in order (later on top) over their joint extent.
#[derive(Debug, Clone, PartialEq)]
pub struct CloudPicture {
    /// Title.
    pub title: String,
    /// The clouds.
    pub layers: Vec<CloudLayer>,
    /// Axis descriptions (horizontal, vertical).
    pub axes: (String, String),
    /// Largest plotting area, px; the extent's aspect decides the rest.
    pub max_plot_px: (u32, u32),
    /// The least room around the clouds' extent, m (a site's 0.5 m; a table's centimetres).
    pub min_margin_m: f64,
}

impl CloudPicture {
    /// `layers` on a plot of at most 900 × 700 px.
    pub fn new(title: impl Into<String>, layers: Vec<CloudLayer>, axes: (&str, &str)) -> Self {
        Self {
            title: title.into(),
            layers,
            axes: (axes.0.into(), axes.1.into()),
            max_plot_px: (900, 700),
            min_margin_m: 0.5,
        }
    }

    fn finite(&self) -> impl Iterator<Item = [f64; 2]> + '_ {
        self.layers
            .iter()
            .flat_map(|l| l.points.iter().copied())
            .filter(|p| p[0].is_finite() && p[1].is_finite())
    }

    /// The joint extent, with 2 % room on each side.
    fn extent(&self) -> ((f64, f64), (f64, f64)) {
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for p in self.finite() {
            (x0, x1) = (x0.min(p[0]), x1.max(p[0]));
            (y0, y1) = (y0.min(p[1]), y1.max(p[1]));
        }
        let pad = |a: f64, b: f64| {
            let r = ((b - a) * 0.02).max(self.min_margin_m);
            (a - r, b + r)
        };
        (pad(x0, x1), pad(y0, y1))
    }

    fn labels(&self) -> Vec<String> {
        self.layers.iter().map(|l| l.name.clone()).collect()
    }

    fn frame(&self) -> Frame {
        let ((x0, x1), (y0, y1)) = self.extent();
        Frame {
            plot: fit(x1 - x0, y1 - y0, self.max_plot_px, 120),
            caption: self.title.clone(),
            right: column_width(&self.labels()),
        }
    }
}

impl Picture for CloudPicture {
    fn size(&self) -> (u32, u32) {
        self.frame().size()
    }

    fn check(&self) -> Result<(), PictureError> {
        if self.finite().next().is_none() {
            return Err(PictureError::Empty("no finite points in any cloud".into()));
        }
        Ok(())
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError> {
        let ((x0, x1), (y0, y1)) = self.extent();
        let frame = self.frame();
        let mut chart = frame.chart(
            root,
            x0..x1,
            y0..y1,
            (self.axes.0.as_str(), self.axes.1.as_str()),
            false,
        )?;
        let mut legend = Legend::default();
        for l in &self.layers {
            let style = ShapeStyle::from(rgb(l.colour)).filled();
            let r = l.radius_px;
            chart.draw_series(
                l.points
                    .iter()
                    .filter(|p| p[0].is_finite() && p[1].is_finite())
                    .map(|p| Circle::new((p[0], p[1]), r, style)),
            )?;
            legend.add(&l.name, Glyph::Disc(style));
        }
        legend.draw(&beside(root, &chart, 0, frame.right))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layer(points: Vec<[f64; 2]>) -> CloudLayer {
        CloudLayer {
            name: "cloud".into(),
            points,
            colour: [200, 30, 30],
            radius_px: 1,
        }
    }

    #[test]
    fn draws_the_points_where_they_are() {
        let p = CloudPicture::new(
            "two points",
            vec![layer(vec![[0.0, 0.0], [10.0, 5.0]])],
            ("x (m)", "y (m)"),
        );
        let (w, h) = p.size();
        let rgb = crate::render_rgb(&p).expect("drawn");
        assert_eq!(rgb.len(), (w * h * 3) as usize);
        let reddish = rgb
            .chunks(3)
            .filter(|c| c[0] > 150 && c[1] < 100 && c[2] < 100)
            .count();
        assert!(reddish > 0, "the points are drawn in their colour");
        // Equal aspect: the 10 × 5 m extent with 0.5 m of room on each side, 11 × 6 m.
        let plot = p.frame().plot;
        let ratio = f64::from(plot.0) / f64::from(plot.1);
        assert!((ratio - 11.0 / 6.0).abs() < 0.05, "aspect {ratio}");
    }

    #[test]
    fn refuses_an_empty_picture() {
        let p = CloudPicture::new("none", vec![layer(vec![[f64::NAN, 0.0]])], ("x", "y"));
        assert!(matches!(p.check(), Err(PictureError::Empty(_))));
    }
}
