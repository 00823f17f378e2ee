//! RSS over time for several series (e.g. RCAMP and the baseline) with the connection
//! threshold as a dashed line, after annex B fig. 6 (first column).

use std::path::Path;

use crate::plot::PlotError;
use crate::plot::raster::{Canvas, Rgb};

/// One curve.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Name, for the caller's legend (the font has no full alphabet).
    pub label: String,
    /// Colour.
    pub colour: Rgb,
    /// (time s, RSS dBm) samples.
    pub points: Vec<(f64, f64)>,
}

const LEFT: i64 = 56;
const BOTTOM: i64 = 36;
const TOP: i64 = 16;
const RIGHT: i64 = 16;

/// Draws `series` on `width` × `height` px axes; `threshold_dbm` as a dashed red line.
pub fn render_rss_plot(
    series: &[Series],
    threshold_dbm: Option<f64>,
    width: usize,
    height: usize,
) -> Result<Canvas, PlotError> {
    let pts = series
        .iter()
        .flat_map(|s| s.points.iter())
        .filter(|(t, r)| t.is_finite() && r.is_finite());
    let (mut t0, mut t1, mut r0, mut r1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (t, r) in pts {
        (t0, t1, r0, r1) = (t0.min(*t), t1.max(*t), r0.min(*r), r1.max(*r));
    }
    if t0 > t1 {
        return Err(PlotError::Empty("no finite (t, RSS) samples".into()));
    }
    if let Some(th) = threshold_dbm.filter(|v| v.is_finite()) {
        (r0, r1) = (r0.min(th), r1.max(th));
    }
    // Whole 10 dB steps around the data, at least one step tall.
    let (r0, r1) = (
        (r0 / 10.0).floor() * 10.0,
        ((r1 / 10.0).ceil() * 10.0).max((r0 / 10.0).floor() * 10.0 + 10.0),
    );
    let t1 = if t1 > t0 { t1 } else { t0 + 1.0 };
    let (w, h) = (width.max(200) as i64, height.max(120) as i64);
    let mut c = Canvas::new(w as usize, h as usize, [255, 255, 255]);
    let (pw, ph) = ((w - LEFT - RIGHT) as f64, (h - TOP - BOTTOM) as f64);
    let px = |t: f64, r: f64| {
        (
            LEFT as f64 + (t - t0) / (t1 - t0) * pw,
            TOP as f64 + (r1 - r) / (r1 - r0) * ph,
        )
    };

    let grey = [200, 200, 200];
    let mut r = r0;
    while r <= r1 + 1e-9 {
        let (_, y) = px(t0, r);
        c.line((LEFT as f64, y), (LEFT as f64 + pw, y), 1.0, grey);
        let label = format!("{r:.0}");
        c.text(
            LEFT - 6 - Canvas::text_width(&label, 2),
            y as i64 - 5,
            &label,
            2,
            [0, 0, 0],
        );
        r += 10.0;
    }
    let step = nice_step((t1 - t0) / 6.0);
    let mut t = (t0 / step).ceil() * step;
    while t <= t1 + 1e-9 {
        let (x, _) = px(t, r0);
        c.line(
            (x, TOP as f64 + ph),
            (x, TOP as f64 + ph + 4.0),
            1.0,
            [0, 0, 0],
        );
        let label = format!("{t:.0}");
        c.text(
            x as i64 - Canvas::text_width(&label, 2) / 2,
            TOP + ph as i64 + 8,
            &label,
            2,
            [0, 0, 0],
        );
        t += step;
    }
    c.text(
        w - RIGHT - Canvas::text_width("t s", 2),
        h - 12,
        "t s",
        2,
        [0, 0, 0],
    );
    c.text(4, 2, "dBm", 2, [0, 0, 0]);
    c.line(
        (LEFT as f64, TOP as f64),
        (LEFT as f64, TOP as f64 + ph),
        1.5,
        [0, 0, 0],
    );
    c.line(
        (LEFT as f64, TOP as f64 + ph),
        (LEFT as f64 + pw, TOP as f64 + ph),
        1.5,
        [0, 0, 0],
    );

    if let Some(th) = threshold_dbm.filter(|v| v.is_finite()) {
        let (_, y) = px(t0, th);
        c.dashed_line(
            (LEFT as f64, y),
            (LEFT as f64 + pw, y),
            2.0,
            8.0,
            5.0,
            [220, 20, 60],
        );
    }
    for s in series {
        let good: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|(t, r)| t.is_finite() && r.is_finite())
            .collect();
        for p in good.windows(2) {
            c.line(px(p[0].0, p[0].1), px(p[1].0, p[1].1), 2.0, s.colour);
        }
        if let [only] = good.as_slice() {
            let (x, y) = px(only.0, only.1);
            c.disc(x, y, 2.0, s.colour);
        }
    }
    Ok(c)
}

/// 1, 2 or 5 times a power of ten, at least `raw`.
fn nice_step(raw: f64) -> f64 {
    if !(raw.is_finite() && raw > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * p)
}

/// Renders and writes the RSS plot to `path`.
pub fn write_rss_plot_png(
    path: &Path,
    series: &[Series],
    threshold_dbm: Option<f64>,
    width: usize,
    height: usize,
) -> Result<(), PlotError> {
    render_rss_plot(series, threshold_dbm, width, height)?.save_png(path)
}
