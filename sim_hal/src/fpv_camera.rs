//! The UGV's forward camera in a 2-D world: a first-person view rendered by casting one ray per
//! image column against the obstacles' outlines (walls extruded to a fixed height), with
//! coloured symbols on the walls as in annex C's maze (fig. 6). The render also says which
//! symbols the frame shows, the ground truth of "symbols found".
//!
//! The camera stands for the operator's video feed; it is not a model of a lens (pinhole
//! geometry, no distortion, no noise).

use settings::world::Obstacle;

/// A symbol on a wall: a square patch centred at (x, y) on the wall's surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallSymbol {
    /// Centre, m.
    pub x: f64,
    /// Centre, m.
    pub y: f64,
    /// Edge length, m.
    pub size_m: f64,
    /// Colour, RGB.
    pub rgb: [u8; 3],
}

/// Camera geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FpvCameraConfig {
    /// Horizontal field of view, rad.
    pub fov_rad: f64,
    /// Height of the camera above the floor, m.
    pub height_m: f64,
    /// Height of the walls, m.
    pub wall_height_m: f64,
    /// Farthest a ray looks, m.
    pub range_m: f64,
    /// A symbol counts as seen when a ray hits it within this distance, m. Ours: a 40 cm²
    /// symbol (annex C §4.5) spans a few pixels of a 160-px frame at 3 m.
    pub see_symbol_m: f64,
}

impl Default for FpvCameraConfig {
    fn default() -> Self {
        Self {
            fov_rad: 70f64.to_radians(),
            height_m: 0.5,
            wall_height_m: 1.0,
            range_m: 30.0,
            see_symbol_m: 3.0,
        }
    }
}

/// One wall segment of an obstacle's outline.
#[derive(Debug, Clone, Copy)]
struct Segment {
    a: [f64; 2],
    b: [f64; 2],
}

/// The renderer for one world.
pub struct FpvCamera {
    cfg: FpvCameraConfig,
    segments: Vec<Segment>,
    circles: Vec<(f64, f64, f64)>,
    symbols: Vec<WallSymbol>,
}

/// What a ray hit.
#[derive(Debug, Clone, Copy)]
struct Hit {
    t: f64,
    x: f64,
    y: f64,
    /// Shade of the surface, by its orientation (lit from one side, as in a game's renderer).
    shade: f64,
}

impl FpvCamera {
    /// A camera in a world of `obstacles` with `symbols` on their walls.
    pub fn new(cfg: FpvCameraConfig, obstacles: &[Obstacle], symbols: Vec<WallSymbol>) -> Self {
        let mut segments = Vec::new();
        let mut circles = Vec::new();
        for o in obstacles {
            match o {
                Obstacle::Polygon(p) => {
                    let n = p.points.len();
                    for i in 0..n {
                        segments.push(Segment {
                            a: p.points[i],
                            b: p.points[(i + 1) % n],
                        });
                    }
                }
                Obstacle::Circle(c) => circles.push((c.x, c.y, c.r)),
            }
        }
        Self {
            cfg,
            segments,
            circles,
            symbols,
        }
    }

    /// Renders the view from (x, y) looking along `heading` into `rgb` (`width × height`,
    /// row-major RGB) and returns a bit set of the symbols seen (symbol `i` is bit `i`, at most
    /// 64 symbols).
    pub fn render(
        &self,
        x: f64,
        y: f64,
        heading: f64,
        width: usize,
        height: usize,
        rgb: &mut [u8],
    ) -> u64 {
        let mut seen = 0u64;
        let focal = (width as f64 / 2.0) / (self.cfg.fov_rad / 2.0).tan();
        let horizon = height as f64 / 2.0;
        for col in 0..width {
            // Column 0 is the left of the image: the bearing is positive (counter-clockwise).
            let offset = (width as f64 / 2.0 - col as f64 - 0.5) / focal;
            let bearing = heading + offset.atan();
            let (dx, dy) = (bearing.cos(), bearing.sin());
            let hit = self.cast(x, y, dx, dy);
            // Distance along the optical axis, so straight walls look straight.
            let depth = hit.map(|h| h.t * offset.atan().cos());
            let (top, bottom) = match depth {
                Some(d) if d > 1e-3 => (
                    horizon - focal * (self.cfg.wall_height_m - self.cfg.height_m) / d,
                    horizon + focal * self.cfg.height_m / d,
                ),
                _ => (horizon, horizon),
            };
            let symbol = hit.and_then(|h| self.symbol_at(h.x, h.y).map(|i| (i, h)));
            if let Some((i, h)) = symbol
                && h.t <= self.cfg.see_symbol_m
                && i < 64
            {
                seen |= 1 << i;
            }
            for row in 0..height {
                let r = row as f64 + 0.5;
                let px = if r < top {
                    [70, 80, 95]
                } else if r > bottom {
                    [110, 100, 85]
                } else {
                    let h = hit.expect("a wall column has a hit");
                    // Fog with distance, so depth reads at a glance.
                    let fog = (1.0 - h.t / self.cfg.range_m).clamp(0.2, 1.0) * h.shade;
                    let base = match symbol {
                        Some((i, _)) if self.on_symbol_band(i, r, top, bottom) => {
                            self.symbols[i].rgb
                        }
                        _ => [200, 195, 185],
                    };
                    base.map(|c| (f64::from(c) * fog) as u8)
                };
                let k = (row * width + col) * 3;
                if let Some(dst) = rgb.get_mut(k..k + 3) {
                    dst.copy_from_slice(&px);
                }
            }
        }
        seen
    }

    /// Whether image row `r` of a wall column spanning `top..bottom` lies on symbol `i`'s band
    /// (the symbol's square, centred at camera height).
    fn on_symbol_band(&self, i: usize, r: f64, top: f64, bottom: f64) -> bool {
        let per_m = (bottom - top) / self.cfg.wall_height_m;
        let centre = bottom - per_m * self.cfg.height_m;
        (r - centre).abs() <= per_m * self.symbols[i].size_m / 2.0
    }

    /// The symbol whose square contains the wall point (x, y), if any.
    fn symbol_at(&self, x: f64, y: f64) -> Option<usize> {
        self.symbols
            .iter()
            .position(|s| (s.x - x).hypot(s.y - y) <= s.size_m / 2.0)
    }

    /// The nearest outline hit along (dx, dy) from (x, y), within range.
    fn cast(&self, x: f64, y: f64, dx: f64, dy: f64) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        let mut keep = |h: Hit| {
            if h.t > 1e-6 && h.t <= self.cfg.range_m && best.is_none_or(|b| h.t < b.t) {
                best = Some(h);
            }
        };
        for s in &self.segments {
            let (ex, ey) = (s.b[0] - s.a[0], s.b[1] - s.a[1]);
            let den = dx * ey - dy * ex;
            if den.abs() < 1e-12 {
                continue;
            }
            let (wx, wy) = (s.a[0] - x, s.a[1] - y);
            let t = (wx * ey - wy * ex) / den;
            let u = (wx * dy - wy * dx) / den;
            if (0.0..=1.0).contains(&u) {
                // Walls along x are lit, walls along y darker.
                let shade = if ex.abs() >= ey.abs() { 1.0 } else { 0.75 };
                keep(Hit {
                    t,
                    x: x + t * dx,
                    y: y + t * dy,
                    shade,
                });
            }
        }
        for &(cx, cy, r) in &self.circles {
            let (fx, fy) = (x - cx, y - cy);
            let b = fx * dx + fy * dy;
            let c = fx * fx + fy * fy - r * r;
            let disc = b * b - c;
            if disc >= 0.0 {
                let t = -b - disc.sqrt();
                keep(Hit {
                    t,
                    x: x + t * dx,
                    y: y + t * dy,
                    shade: 0.9,
                });
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use settings::world::{Circle, Polygon};

    use super::*;

    fn wall_ahead() -> Vec<Obstacle> {
        // A wall 2 m ahead, across the view.
        vec![Obstacle::Polygon(Polygon {
            points: vec![[2.0, -5.0], [2.2, -5.0], [2.2, 5.0], [2.0, 5.0]],
        })]
    }

    fn symbol(y: f64) -> WallSymbol {
        WallSymbol {
            x: 2.0,
            y,
            size_m: 0.2,
            rgb: [255, 0, 0],
        }
    }

    #[test]
    fn a_wall_ahead_fills_the_middle_rows_and_nearer_walls_look_taller() {
        let cam = FpvCamera::new(FpvCameraConfig::default(), &wall_ahead(), vec![]);
        let (w, h) = (160, 120);
        let mut near = vec![0u8; w * h * 3];
        let mut far = vec![0u8; w * h * 3];
        cam.render(0.0, 0.0, 0.0, w, h, &mut near);
        cam.render(-3.0, 0.0, 0.0, w, h, &mut far);
        let wall_rows = |img: &[u8]| (0..h).filter(|&r| img[(r * w + w / 2) * 3] > 120).count();
        let (n, f) = (wall_rows(&near), wall_rows(&far));
        assert!(n > 2 * f && f > 0, "near {n} rows, far {f} rows");
    }

    #[test]
    fn a_symbol_is_seen_when_in_view_and_near_and_not_when_behind_or_far() {
        let cam = FpvCamera::new(
            FpvCameraConfig::default(),
            &wall_ahead(),
            vec![symbol(0.0), symbol(1.8)],
        );
        let mut img = vec![0u8; 160 * 120 * 3];
        let seen = cam.render(0.0, 0.0, 0.0, 160, 120, &mut img);
        assert_eq!(
            seen, 0b01,
            "the one ahead, not the one 42° off-axis beyond the view"
        );
        // Red pixels in the middle of the frame.
        let k = (60 * 160 + 80) * 3;
        assert!(img[k] > 150 && img[k + 1] < 60, "{:?}", &img[k..k + 3]);
        // Turned to it: the second symbol.
        let seen = cam.render(0.0, 0.0, 1.8f64.atan2(2.0), 160, 120, &mut img);
        assert_eq!(seen, 0b10);
        // Facing away.
        assert_eq!(
            cam.render(0.0, 0.0, std::f64::consts::PI, 160, 120, &mut img),
            0
        );
        // Too far (5 m > 3 m).
        assert_eq!(cam.render(-3.0, 0.0, 0.0, 160, 120, &mut img), 0);
    }

    #[test]
    fn a_circle_hides_the_wall_behind_it() {
        let mut world = wall_ahead();
        world.push(Obstacle::Circle(Circle {
            x: 1.0,
            y: 0.0,
            r: 0.3,
        }));
        let cam = FpvCamera::new(FpvCameraConfig::default(), &world, vec![symbol(0.0)]);
        let mut img = vec![0u8; 160 * 120 * 3];
        assert_eq!(cam.render(0.0, 0.0, 0.0, 160, 120, &mut img), 0);
    }
}
