//! The radio-map picture: mean (left) and variance (right) with colour bars, paths, training
//! samples and AP markers, north up.

use std::path::Path;

use crate::geom::{GridSpec, Point};
use crate::plot::raster::{Canvas, Rgb};
use crate::plot::{PlotError, inferno, viridis};
use crate::terrain::Terrain;
use crate::wmg::RadioMap;

/// What is drawn over the map.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MapOverlay {
    /// Polylines with their colours (e.g. RCAMP and the baseline).
    pub paths: Vec<(Vec<Point>, Rgb)>,
    /// AP positions.
    pub aps: Vec<Point>,
    /// Training-sample positions, drawn as small white dots.
    pub samples: Vec<Point>,
    /// Obstacles as axis-aligned boxes (min, max corners), shaded grey.
    pub obstacles: Vec<[Point; 2]>,
}

impl MapOverlay {
    /// Adds every obstacle cell of `terrain` as a box.
    pub fn add_terrain_obstacles(&mut self, terrain: &Terrain) {
        let g = terrain.grid();
        let h = 0.5 * g.resolution_m;
        for c in g.centers() {
            if terrain.is_obstacle(c) {
                self.obstacles
                    .push([[c[0] - h, c[1] - h], [c[0] + h, c[1] + h]]);
            }
        }
    }
}

/// One panel's values, colour map and title.
type Layer<'a> = (&'a [f64], fn(f64) -> Rgb, &'static str);

/// Panel size we aim for, px: large enough to see a 0.25 m cell on a 40 m map at scale 2+.
const TARGET_PX: usize = 400;
const TITLE_H: i64 = 24;
const PAD: i64 = 10;
const BAR_W: i64 = 16;
const LABEL_W: i64 = 64;

struct Panel {
    x0: i64,
    y0: i64,
    scale: f64,
    grid: GridSpec,
}

impl Panel {
    fn px(&self, p: Point) -> (f64, f64) {
        let g = &self.grid;
        let fx = (p[0] - g.origin_m[0]) / g.resolution_m * self.scale;
        let fy = (p[1] - g.origin_m[1]) / g.resolution_m * self.scale;
        (
            self.x0 as f64 + fx,
            self.y0 as f64 + g.ny as f64 * self.scale - fy,
        )
    }
}

/// Draws the two panels of `map` with `overlay`.
pub fn render_radio_map(map: &RadioMap, overlay: &MapOverlay) -> Result<Canvas, PlotError> {
    let g = *map.grid();
    if g.is_empty() {
        return Err(PlotError::Empty("radio map with no cells".into()));
    }
    let scale = (TARGET_PX / g.nx.max(g.ny)).max(1) as i64;
    let (w, h) = (g.nx as i64 * scale, g.ny as i64 * scale);
    let panel_w = PAD + w + PAD + BAR_W + LABEL_W;
    let mut c = Canvas::new(
        (2 * panel_w) as usize,
        (TITLE_H + h + PAD) as usize,
        [255, 255, 255],
    );
    let layers: [Layer; 2] = [
        (map.mean(), viridis, "mean dBm"),
        (map.var(), inferno, "var dB²"),
    ];
    for (n, (values, cmap, title)) in layers.into_iter().enumerate() {
        let panel = Panel {
            x0: n as i64 * panel_w + PAD,
            y0: TITLE_H,
            scale: scale as f64,
            grid: g,
        };
        let (lo, hi) = finite_range(values);
        let norm = |v: f64| if hi > lo { (v - lo) / (hi - lo) } else { 0.5 };
        for j in 0..g.ny {
            for i in 0..g.nx {
                let v = values[g.index(i, j)];
                let col = if v.is_finite() {
                    cmap(norm(v))
                } else {
                    [128, 128, 128]
                };
                let (x, y) = (
                    panel.x0 + i as i64 * scale,
                    panel.y0 + (g.ny - 1 - j) as i64 * scale,
                );
                c.fill_rect(x, y, x + scale, y + scale, col);
            }
        }
        c.text(panel.x0, 6, title, 2, [0, 0, 0]);
        // Colour bar, high at the top, with its end values.
        let bx = panel.x0 + w + PAD;
        for y in 0..h {
            c.fill_rect(
                bx,
                TITLE_H + y,
                bx + BAR_W,
                TITLE_H + y + 1,
                cmap(1.0 - y as f64 / (h - 1).max(1) as f64),
            );
        }
        c.text(bx + BAR_W + 4, TITLE_H, &format!("{hi:.0}"), 2, [0, 0, 0]);
        c.text(
            bx + BAR_W + 4,
            TITLE_H + h - 10,
            &format!("{lo:.0}"),
            2,
            [0, 0, 0],
        );
        draw_overlay(&mut c, &panel, overlay);
    }
    Ok(c)
}

fn draw_overlay(c: &mut Canvas, panel: &Panel, overlay: &MapOverlay) {
    for [lo, hi] in &overlay.obstacles {
        let (x0, y1) = panel.px(*lo);
        let (x1, y0) = panel.px(*hi);
        let (x0, x1) = (x0.round() as i64, x1.round() as i64);
        let (y0, y1) = (y0.round() as i64, y1.round() as i64);
        // Half-transparent grey, so the field underneath still shows.
        for y in y0..y1.max(y0 + 1) {
            for x in x0..x1.max(x0 + 1) {
                if let Some(old) = c
                    .get(x.max(0) as usize, y.max(0) as usize)
                    .filter(|_| x >= 0 && y >= 0)
                {
                    c.set(x, y, old.map(|v| ((v as u16 + 160) / 2) as u8));
                }
            }
        }
    }
    for s in &overlay.samples {
        let (x, y) = panel.px(*s);
        c.disc(x, y, 1.5, [255, 255, 255]);
    }
    for (path, colour) in &overlay.paths {
        for w in path.windows(2) {
            c.line(panel.px(w[0]), panel.px(w[1]), 2.5, *colour);
        }
        if let (Some(first), Some(last)) = (path.first(), path.last()) {
            let (x, y) = panel.px(*first);
            c.disc(x, y, 4.0, *colour);
            let (x, y) = panel.px(*last);
            c.disc(x, y, 5.0, [255, 255, 255]);
            c.disc(x, y, 3.5, *colour);
        }
    }
    for ap in &overlay.aps {
        let (x, y) = panel.px(*ap);
        c.triangle_marker(x, y, 7.0, [220, 20, 60]);
    }
}

fn finite_range(v: &[f64]) -> (f64, f64) {
    let r = v
        .iter()
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(*x), b.max(*x))
        });
    if r.0 <= r.1 { r } else { (0.0, 1.0) }
}

/// Renders and writes the radio-map picture to `path`.
pub fn write_radio_map_png(
    path: &Path,
    map: &RadioMap,
    overlay: &MapOverlay,
) -> Result<(), PlotError> {
    render_radio_map(map, overlay)?.save_png(path)
}
