//! Link RSS over time, one line per run, with the connection threshold as a dashed line, after
//! annex B fig. 6 (first column).

use std::collections::HashSet;

use plotters::coord::Shift;
use plotters::prelude::{DrawingArea, DrawingBackend};

use crate::layout::{Frame, beside};
use crate::legend::{Legend, column_width};
use crate::output::DrawError;
use crate::style::{AP, palette};
use crate::world::NamedPath;
use crate::{Picture, PictureError};

/// One run's curve.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text ("RCAMP", "baseline").
    pub name: String,
    /// (time s, RSS dBm) samples; non-finite ones are left out.
    pub points: Vec<(f64, f64)>,
}

/// What the RSS picture shows.
#[derive(Debug, Clone, PartialEq)]
pub struct SeriesPicture {
    /// Title.
    pub title: String,
    /// The runs, coloured by [`palette`] in order.
    pub series: Vec<Series>,
    /// RSS below which the link is down, dBm, drawn dashed.
    pub threshold_dbm: Option<f64>,
    /// Plotting area, px.
    pub plot_px: (u32, u32),
    /// Axis descriptions (x, y).
    pub axes: (String, String),
    /// Fixed axis ranges (x, y) instead of the data's (a PR curve's 0-1 axes).
    pub ranges: Option<((f64, f64), (f64, f64))>,
}

impl SeriesPicture {
    /// `series` on an 800 × 320 px plot, as RSS over time.
    pub fn new(title: impl Into<String>, series: Vec<Series>, threshold_dbm: Option<f64>) -> Self {
        Self {
            title: title.into(),
            series,
            threshold_dbm,
            plot_px: (800, 320),
            axes: ("time (s)".into(), "RSS (dBm)".into()),
            ranges: None,
        }
    }

    /// `series` as a curve of `axes` over fixed `ranges` (x, y), with no threshold line.
    pub fn curves(
        title: impl Into<String>,
        series: Vec<Series>,
        axes: (&str, &str),
        ranges: ((f64, f64), (f64, f64)),
    ) -> Self {
        Self {
            axes: (axes.0.into(), axes.1.into()),
            ranges: Some(ranges),
            ..Self::new(title, series, None)
        }
    }

    fn threshold(&self) -> Option<f64> {
        self.threshold_dbm.filter(|v| v.is_finite())
    }

    fn threshold_label(&self) -> Option<String> {
        self.threshold()
            .map(|t| format!("link threshold {t:.0} dBm"))
    }

    /// Every legend text, once.
    pub fn legend_labels(&self) -> Vec<String> {
        let mut seen = HashSet::new();
        self.series
            .iter()
            .map(|s| s.name.clone())
            .chain(self.threshold_label())
            .filter(|l| !l.is_empty() && seen.insert(l.clone()))
            .collect()
    }

    fn finite(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.series
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .filter(|(t, r)| t.is_finite() && r.is_finite())
    }

    fn frame(&self) -> Frame {
        Frame {
            plot: self.plot_px,
            caption: self.title.clone(),
            right: column_width(&self.legend_labels()),
        }
    }

    /// Time and RSS ranges: the data's time span, RSS in whole 10 dB steps around the data and
    /// the threshold.
    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        if let Some(r) = self.ranges {
            return r;
        }
        let (mut t0, mut t1, mut r0, mut r1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for (t, r) in self
            .finite()
            .chain(self.threshold().map(|th| (f64::NAN, th)))
        {
            if t.is_finite() {
                (t0, t1) = (t0.min(t), t1.max(t));
            }
            (r0, r1) = (r0.min(r), r1.max(r));
        }
        let t1 = if t1 > t0 { t1 } else { t0 + 1.0 };
        let r0 = (r0 / 10.0).floor() * 10.0;
        let r1 = ((r1 / 10.0).ceil() * 10.0).max(r0 + 10.0);
        ((t0, t1), (r0, r1))
    }
}

impl Picture for SeriesPicture {
    fn size(&self) -> (u32, u32) {
        self.frame().size()
    }

    fn check(&self) -> Result<(), PictureError> {
        if self.finite().next().is_none() {
            return Err(PictureError::Empty("no finite (time, RSS) samples".into()));
        }
        Ok(())
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawError> {
        let ((t0, t1), (r0, r1)) = self.ranges();
        let frame = self.frame();
        let mut chart = frame.chart(
            root,
            t0..t1,
            r0..r1,
            (self.axes.0.as_str(), self.axes.1.as_str()),
            true,
        )?;
        let mut legend = Legend::default();
        for (k, s) in self.series.iter().enumerate() {
            let pts = s
                .points
                .iter()
                .filter(|(t, r)| t.is_finite() && r.is_finite())
                .map(|&(t, r)| [t, r])
                .collect();
            NamedPath::solid(&s.name, pts, palette(k)).draw(&mut chart, &mut legend)?;
        }
        if let (Some(th), Some(label)) = (self.threshold(), self.threshold_label()) {
            NamedPath::dashed(label, vec![[t0, th], [t1, th]], AP)
                .width(2)
                .draw(&mut chart, &mut legend)?;
        }
        legend.draw(&beside(root, &chart, 0, frame.right))?;
        Ok(())
    }
}
