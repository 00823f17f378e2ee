//! Colour-blob object detector of the down camera, reference §IV-C: undistort, down-sample to
//! 1/8, HSV, threshold on all three axes per colour, opening then closing, connected regions
//! filtered by area, the CoG from the 0th and 1st moments.
//!
//! Every step runs on buffers allocated in [`Detector::new`]. Opening and closing are
//! `imageproc`'s in-place `open_mut`/`close_mut` on a `GrayImage` owned by the detector (a
//! chessboard distance transform, i.e. a square structuring element, computed in place: no
//! allocation, which `tests/no_alloc.rs` counts). The other steps are ours: `imageproc`'s
//! `find_contours` returns freshly allocated `Vec`s of points each call, `image`'s resize and
//! `imageproc`'s warps return new images, and neither crate has HSV; the fused remap and 8×8
//! average here also reads 1/64 of what a full-size undistorted image would need.

use hal::camera::{FisheyeIntrinsics, FrameInfo, ObjectColour, PixelFormat};
use image::GrayImage;
use imageproc::distance_transform::Norm;
use imageproc::morphology::{close_mut, open_mut};
use serde::Deserialize;

use crate::error::VisionError;

/// At most this many detections per frame are returned (the closest to the optical axis).
pub const MAX_DETECTIONS: usize = 8;

/// A box in HSV space: hue in degrees [0, 360], saturation and value in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HsvRange {
    /// Hue interval, degrees; `[lo, hi]` with lo > hi wraps through 0° (red).
    pub hue_deg: [f32; 2],
    /// Saturation interval.
    pub saturation: [f32; 2],
    /// Value interval.
    pub value: [f32; 2],
}

impl HsvRange {
    fn contains(&self, h: f32, s: f32, v: f32) -> bool {
        let [hlo, hhi] = self.hue_deg;
        let hue_in = if hlo <= hhi {
            h >= hlo && h <= hhi
        } else {
            h >= hlo || h <= hhi
        };
        hue_in
            && s >= self.saturation[0]
            && s <= self.saturation[1]
            && v >= self.value[0]
            && v <= self.value[1]
    }

    fn validate(&self, key: &'static str) -> Result<(), VisionError> {
        let bad = |reason| Err(VisionError::InvalidConfig { key, reason });
        let [hlo, hhi] = self.hue_deg;
        if !(0.0..=360.0).contains(&hlo) || !(0.0..=360.0).contains(&hhi) {
            return bad("hue_deg bounds must lie in [0, 360]");
        }
        for (r, what) in [
            (
                self.saturation,
                "saturation bounds must lie in [0, 1] with lo <= hi",
            ),
            (self.value, "value bounds must lie in [0, 1] with lo <= hi"),
        ] {
            if !(0.0..=1.0).contains(&r[0]) || !(0.0..=1.0).contains(&r[1]) || r[0] > r[1] {
                return bad(what);
            }
        }
        Ok(())
    }
}

/// Settings of the detector; the defaults are the reference's (§IV-C) where it gives a number.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DetectorConfig {
    /// Down-sampling factor of the undistorted image (area average), §IV-C: 8.
    pub downsample: u32,
    /// Smallest region kept, fraction of the down-sampled image, §IV-C: 0.4 %.
    pub min_area_fraction: f64,
    /// Largest region kept, fraction of the down-sampled image, §IV-C: 90 %.
    pub max_area_fraction: f64,
    /// Red objects (hue wraps through 0°).
    pub red: HsvRange,
    /// Blue objects.
    pub blue: HsvRange,
    /// Black objects: low value, any hue and saturation.
    pub black: HsvRange,
    /// Side of the square structuring element of opening and closing, cells (odd).
    pub structuring_element: u32,
    /// Focal length of the undistorted pinhole image, full-resolution pixels. Ours: 360 px on
    /// the simulated 300 px fisheye, so the pinhole image (±42° × ±34°) stays inside the
    /// fisheye's field of view and a 15 cm plate 1.2 m below covers about 6×6 cells, 1.8 times
    /// the area filter's 19 cells (at 300 px it sat at 1.2 times and was lost near 1.2 m).
    pub pinhole_focal_px: f64,
    /// Undistort the fisheye (true, the reference's pipeline). False: the frames are taken as
    /// already rectified pinhole images with focal length `pinhole_focal_px` and the principal
    /// point at the image centre (a camera driver that rectifies), and are only down-sampled.
    pub undistort: bool,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        // HSV boxes are ours (the reference gives none): saturated red and blue well away from
        // the brownish-grey ground's hue and saturation, black below the darkest ground patch.
        Self {
            downsample: 8,
            min_area_fraction: 0.004,
            max_area_fraction: 0.90,
            red: HsvRange {
                hue_deg: [335.0, 20.0],
                saturation: [0.5, 1.0],
                value: [0.2, 1.0],
            },
            blue: HsvRange {
                hue_deg: [195.0, 255.0],
                saturation: [0.45, 1.0],
                value: [0.15, 1.0],
            },
            black: HsvRange {
                hue_deg: [0.0, 360.0],
                saturation: [0.0, 1.0],
                value: [0.0, 0.14],
            },
            structuring_element: 3,
            pinhole_focal_px: 360.0,
            undistort: true,
        }
    }
}

/// One detected object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    /// Its colour class.
    pub colour: ObjectColour,
    /// CoG on the normalized image plane of the undistorted camera: (x/z, y/z), OpenCV's axes.
    pub normalized: [f64; 2],
    /// CoG in undistorted down-sampled pixels (cell centres at integers).
    pub pixel: [f64; 2],
    /// The region's area as a fraction of the down-sampled image.
    pub area_fraction: f64,
}

/// Mask value of a foreground cell not yet assigned to a region.
const FOREGROUND: u8 = 255;
/// Mask value of a foreground cell already in a region.
const VISITED: u8 = 1;

/// A sample the remap table points at no fisheye pixel.
const NO_PIXEL: [u16; 2] = [u16::MAX, u16::MAX];

/// The detector: the remap table and every buffer, allocated once.
pub struct Detector {
    config: DetectorConfig,
    width: u32,
    height: u32,
    cells_w: usize,
    cells_h: usize,
    /// Per cell, its `downsample²` fisheye pixels (x, y): the undistortion remap (nearest
    /// neighbour; the area average that follows smooths it), cell-major for locality.
    remap: Vec<[u16; 2]>,
    /// HSV per cell; NaN value for cells mostly outside the fisheye image.
    hsv: Vec<[f32; 3]>,
    /// The binary mask of one colour: 255 foreground, 0 background (imageproc's convention);
    /// the region search marks visited cells 1.
    mask: GrayImage,
    stack: Vec<u32>,
}

fn config_error(key: &'static str, reason: &'static str) -> VisionError {
    VisionError::InvalidConfig { key, reason }
}

impl Detector {
    /// Checks the configuration, builds the undistortion remap table and allocates the buffers.
    pub fn new(
        config: &DetectorConfig,
        intrinsics: &FisheyeIntrinsics,
    ) -> Result<Self, VisionError> {
        let c = *config;
        let ds = c.downsample;
        if ds == 0 || ds > 32 {
            return Err(config_error("downsample", "must be 1..=32"));
        }
        let (w, h) = (intrinsics.width, intrinsics.height);
        if w == 0 || h == 0 || w >= u32::from(u16::MAX) || h >= u32::from(u16::MAX) {
            return Err(config_error(
                "intrinsics",
                "image size must be 1..65535 pixels",
            ));
        }
        if w % ds != 0 || h % ds != 0 {
            return Err(config_error(
                "downsample",
                "must divide the image width and height",
            ));
        }
        if !(intrinsics.fx > 0.0
            && intrinsics.fy > 0.0
            && intrinsics.fx.is_finite()
            && intrinsics.fy.is_finite())
        {
            return Err(config_error(
                "intrinsics",
                "fx and fy must be positive and finite",
            ));
        }
        if !(c.min_area_fraction >= 0.0
            && c.min_area_fraction < c.max_area_fraction
            && c.max_area_fraction <= 1.0)
        {
            return Err(config_error(
                "min_area_fraction",
                "need 0 <= min_area_fraction < max_area_fraction <= 1",
            ));
        }
        c.red.validate("red")?;
        c.blue.validate("blue")?;
        c.black.validate("black")?;
        if c.structuring_element.is_multiple_of(2) || c.structuring_element > 7 {
            return Err(config_error("structuring_element", "must be odd, 1..=7"));
        }
        if !(c.pinhole_focal_px > 0.0 && c.pinhole_focal_px.is_finite()) {
            return Err(config_error(
                "pinhole_focal_px",
                "must be positive and finite",
            ));
        }

        let cells_w = (w / ds) as usize;
        let cells_h = (h / ds) as usize;
        let n = (ds * ds) as usize;
        let cells = cells_w * cells_h;
        let (cxp, cyp) = ((f64::from(w) - 1.0) / 2.0, (f64::from(h) - 1.0) / 2.0);
        let mut remap = Vec::with_capacity(if c.undistort { cells * n } else { 0 });
        for cy in (0..cells_h).filter(|_| c.undistort) {
            for cx in 0..cells_w {
                for dy in 0..ds as usize {
                    for dx in 0..ds as usize {
                        let u = (cx * ds as usize + dx) as f64;
                        let v = (cy * ds as usize + dy) as f64;
                        let ray = [
                            (u - cxp) / c.pinhole_focal_px,
                            (v - cyp) / c.pinhole_focal_px,
                            1.0,
                        ];
                        let px = intrinsics
                            .project(ray)
                            .map(|p| [p[0].round(), p[1].round()]);
                        remap.push(match px {
                            Some([x, y])
                                if x >= 0.0 && y >= 0.0 && x < f64::from(w) && y < f64::from(h) =>
                            {
                                [x as u16, y as u16]
                            }
                            _ => NO_PIXEL,
                        });
                    }
                }
            }
        }
        Ok(Self {
            config: c,
            width: w,
            height: h,
            cells_w,
            cells_h,
            remap,
            hsv: vec![[0.0; 3]; cells],
            mask: GrayImage::new(cells_w as u32, cells_h as u32),
            stack: Vec::with_capacity(cells),
        })
    }

    /// Size of the down-sampled image, cells (width, height).
    pub fn cells(&self) -> (usize, usize) {
        (self.cells_w, self.cells_h)
    }

    /// The configuration in use.
    pub fn config(&self) -> &DetectorConfig {
        &self.config
    }

    fn check_frame(&self, rgb: &[u8], info: &FrameInfo) -> Result<(), VisionError> {
        if info.format != PixelFormat::Rgb8 {
            return Err(VisionError::FrameFormat(info.format));
        }
        if info.width != self.width || info.height != self.height {
            return Err(VisionError::FrameSize {
                width: self.width,
                height: self.height,
                got_width: info.width,
                got_height: info.height,
            });
        }
        let row = 3 * self.width as usize;
        let needed = (info.stride as usize) * (self.height as usize - 1) + row;
        if (info.stride as usize) < row || rgb.len() < needed {
            return Err(VisionError::FrameBuffer {
                needed: needed.max(row * self.height as usize),
                got: rgb.len(),
                stride: info.stride,
            });
        }
        Ok(())
    }

    /// Detects red, blue and black objects in an RGB8 frame of the calibrated fisheye. `out` is
    /// cleared and filled with at most [`MAX_DETECTIONS`] detections sorted by distance of the
    /// CoG to the optical axis, closest first: the servoing targets the closest object (§IV-B)
    /// and the axis is the nearest image point to the MAV. Never allocates.
    pub fn detect(
        &mut self,
        rgb: &[u8],
        info: &FrameInfo,
        out: &mut heapless::Vec<Detection, MAX_DETECTIONS>,
    ) -> Result<(), VisionError> {
        out.clear();
        self.check_frame(rgb, info)?;
        self.undistort_downsample_hsv(rgb, info.stride as usize);
        for colour in ObjectColour::ALL {
            let range = match colour {
                ObjectColour::Red => self.config.red,
                ObjectColour::Blue => self.config.blue,
                ObjectColour::Black => self.config.black,
            };
            for (m, p) in self.mask.iter_mut().zip(&self.hsv) {
                *m = if !p[2].is_nan() && range.contains(p[0], p[1], p[2]) {
                    FOREGROUND
                } else {
                    0
                };
            }
            // Opening (erode, dilate) removes specks; closing (dilate, erode) fills small holes.
            // The L∞ norm within k is the (2k+1)² square; outside the image is neither
            // foreground nor background, as OpenCV's default border.
            let k = (self.config.structuring_element / 2) as u8;
            open_mut(&mut self.mask, Norm::LInf, k);
            close_mut(&mut self.mask, Norm::LInf, k);
            self.regions(colour, out);
        }
        Ok(())
    }

    /// Remap to the pinhole image fused with the 1/ds area average, then HSV per cell.
    fn undistort_downsample_hsv(&mut self, rgb: &[u8], stride: usize) {
        let ds = self.config.downsample as usize;
        let n = ds * ds;
        if !self.config.undistort {
            for (i, hsv) in self.hsv.iter_mut().enumerate() {
                let (cx, cy) = (i % self.cells_w, i / self.cells_w);
                let (mut r, mut g, mut b) = (0u32, 0u32, 0u32);
                for y in cy * ds..(cy + 1) * ds {
                    let row = &rgb[y * stride + 3 * cx * ds..y * stride + 3 * (cx + 1) * ds];
                    for px in row.chunks_exact(3) {
                        r += u32::from(px[0]);
                        g += u32::from(px[1]);
                        b += u32::from(px[2]);
                    }
                }
                let k = 1.0 / (255.0 * n as f32);
                *hsv = rgb_to_hsv(r as f32 * k, g as f32 * k, b as f32 * k);
            }
            return;
        }
        for (samples, hsv) in self.remap.chunks_exact(n).zip(self.hsv.iter_mut()) {
            let (mut r, mut g, mut b, mut count) = (0u32, 0u32, 0u32, 0u32);
            for &[x, y] in samples {
                if [x, y] == NO_PIXEL {
                    continue;
                }
                let o = y as usize * stride + 3 * x as usize;
                // In bounds: check_frame verified the buffer covers every pixel of the image.
                r += u32::from(rgb[o]);
                g += u32::from(rgb[o + 1]);
                b += u32::from(rgb[o + 2]);
                count += 1;
            }
            // A cell mostly outside the fisheye's image is no evidence of anything.
            if 2 * count < n as u32 {
                *hsv = [0.0, 0.0, f32::NAN];
                continue;
            }
            let k = 1.0 / (255.0 * count as f32);
            *hsv = rgb_to_hsv(r as f32 * k, g as f32 * k, b as f32 * k);
        }
    }

    /// 8-connected regions of the mask, each with its pixel moments.
    ///
    /// Connected components stand in for OpenCV's `findContours` + `moments`: after the closing,
    /// the region of an outer contour is the component with its holes filled, and contour moments
    /// are Green's-theorem moments of the same region to within half a cell at the boundary. The
    /// component's own cells are exact, need no polygon and keep a specular hole's pull on the CoG
    /// that the reference observed (§V-E).
    fn regions(
        &mut self,
        colour: ObjectColour,
        out: &mut heapless::Vec<Detection, MAX_DETECTIONS>,
    ) {
        let (w, h) = (self.cells_w, self.cells_h);
        let total = (w * h) as f64;
        let ds = f64::from(self.config.downsample);
        let f = self.config.pinhole_focal_px;
        let (cxp, cyp) = (
            (f64::from(self.width) - 1.0) / 2.0,
            (f64::from(self.height) - 1.0) / 2.0,
        );
        for start in 0..w * h {
            if self.mask.as_raw()[start] != FOREGROUND {
                continue;
            }
            // Flood fill; a cell is marked VISITED when pushed, so the stack never exceeds the cells
            // (its capacity) and never reallocates.
            self.stack.clear();
            let mask: &mut [u8] = &mut self.mask;
            mask[start] = VISITED;
            self.stack.push(start as u32);
            let (mut m00, mut m10, mut m01) = (0.0f64, 0.0f64, 0.0f64);
            while let Some(i) = self.stack.pop() {
                let (x, y) = (i as usize % w, i as usize / w);
                m00 += 1.0;
                m10 += x as f64;
                m01 += y as f64;
                for ny in y.saturating_sub(1)..=(y + 1).min(h - 1) {
                    for nx in x.saturating_sub(1)..=(x + 1).min(w - 1) {
                        let j = ny * w + nx;
                        if mask[j] == FOREGROUND {
                            mask[j] = VISITED;
                            self.stack.push(j as u32);
                        }
                    }
                }
            }
            let area_fraction = m00 / total;
            if area_fraction < self.config.min_area_fraction
                || area_fraction > self.config.max_area_fraction
            {
                continue;
            }
            let pixel = [m10 / m00, m01 / m00];
            // Cell i covers full-resolution pixels ds·i .. ds·i + ds − 1.
            let u = pixel[0] * ds + (ds - 1.0) / 2.0;
            let v = pixel[1] * ds + (ds - 1.0) / 2.0;
            let det = Detection {
                colour,
                normalized: [(u - cxp) / f, (v - cyp) / f],
                pixel,
                area_fraction,
            };
            insert_sorted(out, det);
        }
    }
}

fn axis_distance2(d: &Detection) -> f64 {
    d.normalized[0] * d.normalized[0] + d.normalized[1] * d.normalized[1]
}

/// Inserts keeping `out` sorted by distance to the axis; when full, the farthest is dropped.
fn insert_sorted(out: &mut heapless::Vec<Detection, MAX_DETECTIONS>, det: Detection) {
    let d2 = axis_distance2(&det);
    let at = out
        .iter()
        .position(|o| axis_distance2(o) > d2)
        .unwrap_or(out.len());
    if at >= MAX_DETECTIONS {
        return;
    }
    if out.is_full() {
        out.pop();
    }
    // Cannot fail: there is room after the pop, and at <= len.
    let _ = out.insert(at, det);
}

/// HSV of an RGB colour in [0, 1]: hue in degrees [0, 360), saturation and value in [0, 1].
pub fn rgb_to_hsv(r: f32, g: f32, b: f32) -> [f32; 3] {
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let delta = max - min;
    let s = if max > 0.0 { delta / max } else { 0.0 };
    if delta <= 0.0 {
        return [0.0, s, max];
    }
    let h = if max == r {
        60.0 * ((g - b) / delta)
    } else if max == g {
        60.0 * ((b - r) / delta + 2.0)
    } else {
        60.0 * ((r - g) / delta + 4.0)
    };
    [if h < 0.0 { h + 360.0 } else { h }, s, max]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::TrackerConfig;

    #[test]
    fn hsv_of_primaries_and_greys() {
        assert_eq!(rgb_to_hsv(1.0, 0.0, 0.0), [0.0, 1.0, 1.0]);
        assert_eq!(rgb_to_hsv(0.0, 0.0, 1.0), [240.0, 1.0, 1.0]);
        assert_eq!(rgb_to_hsv(0.5, 0.5, 0.5), [0.0, 0.0, 0.5]);
        let [h, _, _] = rgb_to_hsv(1.0, 0.0, 0.1);
        assert!(
            (h - 354.0).abs() < 1e-3,
            "magenta-ish red wraps below 360: {h}"
        );
    }

    #[test]
    fn red_hue_box_wraps_through_zero() {
        let red = DetectorConfig::default().red;
        assert!(red.contains(350.0, 0.8, 0.6));
        assert!(red.contains(5.0, 0.8, 0.6));
        assert!(!red.contains(40.0, 0.8, 0.6));
        assert!(!red.contains(5.0, 0.2, 0.6), "unsaturated is not red");
    }

    #[test]
    fn opening_removes_a_speck_and_closing_fills_a_hole() {
        // What the detector relies on in imageproc: L∞ within 1 is the 3×3 square, and an
        // object at the image border is not eaten from outside. A 10×10 square with a one-cell
        // hole (far enough inside that the opening keeps cells around it), a speck, and a 2×2
        // block in the corner.
        let (w, h) = (16u32, 16u32);
        let mut img = GrayImage::new(w, h);
        for y in 3..13 {
            for x in 3..13 {
                img.put_pixel(x, y, image::Luma([FOREGROUND]));
            }
        }
        img.put_pixel(7, 7, image::Luma([0]));
        img.put_pixel(14, 1, image::Luma([FOREGROUND]));
        for y in 14..16 {
            for x in 0..2 {
                img.put_pixel(x, y, image::Luma([FOREGROUND]));
            }
        }
        open_mut(&mut img, Norm::LInf, 1);
        close_mut(&mut img, Norm::LInf, 1);
        assert_eq!(img.get_pixel(14, 1)[0], 0, "speck removed");
        assert_eq!(img.get_pixel(7, 7)[0], FOREGROUND, "hole filled");
        let square = (3..13).flat_map(|y| (3..13).map(move |x| (x, y)));
        assert!(
            square
                .clone()
                .all(|(x, y)| img.get_pixel(x, y)[0] == FOREGROUND),
            "square kept"
        );
        assert!(
            (14..16).all(|y| (0..2).all(|x| img.get_pixel(x, y)[0] == FOREGROUND)),
            "the 2×2 block in the corner survives the opening"
        );
        let on = img.pixels().filter(|p| p[0] == FOREGROUND).count();
        assert_eq!(on, 100 + 4, "nothing else set");
    }

    #[test]
    fn bad_configs_are_refused_with_their_key() {
        let k = FisheyeIntrinsics::default();
        let cases: [(DetectorConfig, &str); 5] = [
            (
                DetectorConfig {
                    downsample: 7,
                    ..Default::default()
                },
                "downsample",
            ),
            (
                DetectorConfig {
                    structuring_element: 2,
                    ..Default::default()
                },
                "structuring_element",
            ),
            (
                DetectorConfig {
                    min_area_fraction: 0.95,
                    ..Default::default()
                },
                "min_area_fraction",
            ),
            (
                DetectorConfig {
                    pinhole_focal_px: 0.0,
                    ..Default::default()
                },
                "pinhole_focal_px",
            ),
            (
                DetectorConfig {
                    blue: HsvRange {
                        hue_deg: [200.0, 250.0],
                        saturation: [0.9, 0.1],
                        value: [0.0, 1.0],
                    },
                    ..Default::default()
                },
                "blue",
            ),
        ];
        for (cfg, key) in cases {
            match Detector::new(&cfg, &k) {
                Err(VisionError::InvalidConfig { key: got, .. }) => assert_eq!(got, key),
                Err(e) => panic!("{key}: unexpected error {e}"),
                Ok(_) => panic!("{key}: accepted a bad config"),
            }
        }
    }

    #[test]
    fn config_reads_from_toml_with_defaults_and_refuses_unknown_keys() {
        let c: DetectorConfig = toml::from_str(
            "downsample = 4\n[black]\nhue_deg = [0.0, 360.0]\nsaturation = [0.0, 1.0]\nvalue = [0.0, 0.1]\n",
        )
        .expect("a partial config");
        assert_eq!(c.downsample, 4);
        assert_eq!(c.black.value, [0.0, 0.1]);
        assert_eq!(
            c.red,
            DetectorConfig::default().red,
            "unset keys keep their defaults"
        );
        let unknown = toml::from_str::<DetectorConfig>("down_sample = 4\n");
        assert!(unknown.is_err(), "a misspelt key must be refused");
        let t: TrackerConfig =
            toml::from_str("gate_chi2 = 9.21\n").expect("a partial tracker config");
        assert_eq!(t.gate_chi2, 9.21);
        assert!(toml::from_str::<TrackerConfig>("gate = 9.21\n").is_err());
    }

    #[test]
    fn wrong_frames_are_errors_not_panics() {
        let k = FisheyeIntrinsics::default();
        let mut det = Detector::new(&DetectorConfig::default(), &k).expect("default config");
        let mut out = heapless::Vec::new();
        let good = FrameInfo {
            width: 640,
            height: 480,
            stride: 1920,
            format: PixelFormat::Rgb8,
            sequence: 0,
        };
        let buf = vec![0u8; 1920 * 480];
        assert!(det.detect(&buf, &good, &mut out).is_ok());
        let mono = FrameInfo {
            format: PixelFormat::Mono8,
            ..good
        };
        assert_eq!(
            det.detect(&buf, &mono, &mut out),
            Err(VisionError::FrameFormat(PixelFormat::Mono8))
        );
        let small = FrameInfo { width: 320, ..good };
        assert!(matches!(
            det.detect(&buf, &small, &mut out),
            Err(VisionError::FrameSize { .. })
        ));
        assert!(matches!(
            det.detect(&buf[..1000], &good, &mut out),
            Err(VisionError::FrameBuffer { .. })
        ));
        let short_stride = FrameInfo {
            stride: 100,
            ..good
        };
        assert!(matches!(
            det.detect(&buf, &short_stride, &mut out),
            Err(VisionError::FrameBuffer { .. })
        ));
    }

    #[test]
    fn a_uniform_disc_is_found_at_its_centre() {
        // A synthetic red disc drawn directly in the fisheye at a known ray: the detector must
        // report that ray's normalized coordinates.
        let k = FisheyeIntrinsics::default();
        let mut det = Detector::new(&DetectorConfig::default(), &k).expect("default config");
        let target = [0.12, -0.08];
        let mut buf = vec![0u8; 640 * 480 * 3];
        for v in 0..480 {
            for u in 0..640 {
                let ray = k.unproject([u as f64, v as f64]);
                let (x, y) = (ray[0] / ray[2] - target[0], ray[1] / ray[2] - target[1]);
                let o = 3 * (v * 640 + u);
                let c = if x * x + y * y < 0.09 * 0.09 {
                    [200, 20, 20]
                } else {
                    [110, 105, 95]
                };
                buf[o..o + 3].copy_from_slice(&c);
            }
        }
        let info = FrameInfo {
            width: 640,
            height: 480,
            stride: 1920,
            format: PixelFormat::Rgb8,
            sequence: 1,
        };
        let mut out = heapless::Vec::new();
        det.detect(&buf, &info, &mut out).expect("valid frame");
        assert_eq!(out.len(), 1, "{out:?}");
        assert_eq!(out[0].colour, ObjectColour::Red);
        let e = [
            out[0].normalized[0] - target[0],
            out[0].normalized[1] - target[1],
        ];
        // One cell is 8/300 = 0.027 on the normalized plane; the CoG of a symmetric region is far
        // better than a cell.
        assert!(e[0].abs() < 0.006 && e[1].abs() < 0.006, "CoG error {e:?}");
    }
}
