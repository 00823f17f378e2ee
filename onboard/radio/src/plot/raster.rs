//! A small RGB raster: pixels, thick lines, markers, a 3 × 5 bitmap font, and PNG output.

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use crate::plot::PlotError;

/// An sRGB colour.
pub type Rgb = [u8; 3];

/// An RGB image, row 0 at the top.
#[derive(Debug, Clone, PartialEq)]
pub struct Canvas {
    width: usize,
    height: usize,
    data: Vec<u8>,
}

impl Canvas {
    /// A `width` × `height` image filled with `background`.
    pub fn new(width: usize, height: usize, background: Rgb) -> Self {
        let mut data = Vec::with_capacity(width * height * 3);
        for _ in 0..width * height {
            data.extend_from_slice(&background);
        }
        Self {
            width,
            height,
            data,
        }
    }

    /// Width, px.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height, px.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The colour at (x, y), if inside.
    pub fn get(&self, x: usize, y: usize) -> Option<Rgb> {
        (x < self.width && y < self.height).then(|| {
            let k = 3 * (y * self.width + x);
            [self.data[k], self.data[k + 1], self.data[k + 2]]
        })
    }

    /// Sets (x, y); outside is ignored.
    pub fn set(&mut self, x: i64, y: i64, c: Rgb) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            let k = 3 * (y as usize * self.width + x as usize);
            self.data[k..k + 3].copy_from_slice(&c);
        }
    }

    /// Fills the rectangle [x0, x1) × [y0, y1).
    pub fn fill_rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: Rgb) {
        for y in y0.max(0)..y1.min(self.height as i64) {
            for x in x0.max(0)..x1.min(self.width as i64) {
                self.set(x, y, c);
            }
        }
    }

    /// A filled disc of radius `r` px.
    pub fn disc(&mut self, cx: f64, cy: f64, r: f64, c: Rgb) {
        let (x0, x1) = ((cx - r).floor() as i64, (cx + r).ceil() as i64);
        let (y0, y1) = ((cy - r).floor() as i64, (cy + r).ceil() as i64);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (dx, dy) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
                if dx * dx + dy * dy <= r * r {
                    self.set(x, y, c);
                }
            }
        }
    }

    /// A line `width` px wide, drawn as discs every half pixel.
    pub fn line(&mut self, a: (f64, f64), b: (f64, f64), width: f64, c: Rgb) {
        let len = (b.0 - a.0).hypot(b.1 - a.1);
        if !len.is_finite() {
            return;
        }
        let n = (2.0 * len).ceil().max(1.0) as usize;
        for k in 0..=n {
            let s = k as f64 / n as f64;
            self.disc(a.0 + s * (b.0 - a.0), a.1 + s * (b.1 - a.1), 0.5 * width, c);
        }
    }

    /// A dashed line: `on` px drawn, `off` px skipped.
    pub fn dashed_line(
        &mut self,
        a: (f64, f64),
        b: (f64, f64),
        width: f64,
        on: f64,
        off: f64,
        c: Rgb,
    ) {
        let len = (b.0 - a.0).hypot(b.1 - a.1);
        if !(len.is_finite() && len > 0.0 && on > 0.0) {
            return;
        }
        let mut s = 0.0;
        while s < len {
            let e = (s + on).min(len);
            let p = |t: f64| (a.0 + t / len * (b.0 - a.0), a.1 + t / len * (b.1 - a.1));
            self.line(p(s), p(e), width, c);
            s = e + off.max(0.0);
        }
    }

    /// An AP marker: a white-ringed triangle of size `r` px.
    pub fn triangle_marker(&mut self, cx: f64, cy: f64, r: f64, fill: Rgb) {
        for ring in [(r + 2.0, [255, 255, 255]), (r, fill)] {
            let (rr, c) = ring;
            let y0 = (cy - rr).floor() as i64;
            let y1 = (cy + 0.6 * rr).ceil() as i64;
            for y in y0..=y1 {
                let t = (y as f64 - (cy - rr)) / (1.6 * rr);
                let half = t.clamp(0.0, 1.0) * rr;
                for x in (cx - half).floor() as i64..=(cx + half).ceil() as i64 {
                    self.set(x, y, c);
                }
            }
        }
    }

    /// Text in the 3 × 5 font, `scale` px per font pixel, top-left at (x, y). Unknown
    /// characters are drawn as blanks.
    pub fn text(&mut self, x: i64, y: i64, s: &str, scale: i64, c: Rgb) {
        for (n, ch) in s.chars().enumerate() {
            let rows = glyph(ch);
            let ox = x + n as i64 * 4 * scale;
            for (r, bits) in rows.iter().enumerate() {
                for col in 0..3 {
                    if bits & (0b100 >> col) != 0 {
                        self.fill_rect(
                            ox + col * scale,
                            y + r as i64 * scale,
                            ox + (col + 1) * scale,
                            y + (r as i64 + 1) * scale,
                            c,
                        );
                    }
                }
            }
        }
    }

    /// Width of `s` in the font, px.
    pub fn text_width(s: &str, scale: i64) -> i64 {
        (s.chars().count() as i64 * 4 - 1).max(0) * scale
    }

    /// Writes the image as an 8-bit RGB PNG.
    pub fn save_png(&self, path: &Path) -> Result<(), PlotError> {
        let io = |source| PlotError::Io {
            path: path.to_path_buf(),
            source,
        };
        let file = File::create(path).map_err(io)?;
        let mut enc =
            png::Encoder::new(BufWriter::new(file), self.width as u32, self.height as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let png = |e: png::EncodingError| PlotError::Png {
            path: path.to_path_buf(),
            reason: e.to_string(),
        };
        let mut w = enc.write_header().map_err(png)?;
        w.write_image_data(&self.data).map_err(png)?;
        w.finish().map_err(png)
    }
}

/// Rows of a 3 × 5 glyph, most significant of the three bits on the left.
fn glyph(c: char) -> [u8; 5] {
    match c {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 2, 2, 2],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        '-' => [0, 0, 7, 0, 0],
        '.' => [0, 0, 0, 0, 2],
        ':' => [0, 2, 0, 2, 0],
        'a' => [0, 6, 3, 5, 7],
        'B' => [6, 5, 6, 5, 6],
        'd' => [1, 1, 7, 5, 7],
        'e' => [7, 4, 7, 4, 7],
        'm' => [0, 0, 7, 7, 5],
        'n' => [0, 6, 5, 5, 5],
        'r' => [0, 5, 6, 4, 4],
        's' => [3, 4, 2, 1, 6],
        't' => [2, 7, 2, 2, 3],
        'v' => [0, 0, 5, 5, 2],
        'x' => [0, 5, 2, 2, 5],
        'y' => [5, 5, 3, 1, 6],
        '²' => [7, 1, 7, 4, 7],
        _ => [0; 5],
    }
}
