//! Blob extraction (annex G §III-B): per class, the mask is smoothed by a dilation then an
//! erosion, split into connected regions, small regions are dropped, and each region's 3-D centre
//! is the mean of its pixels back-projected with their depth.

use image::{GrayImage, Luma};
use imageproc::distance_transform::Norm;
use imageproc::morphology::{dilate_mut, erode_mut};
use imageproc::region_labelling::{Connectivity, connected_components};
use nalgebra::{Point3, Vector3};

use crate::config::BlobConfig;
use crate::{SemanticFrame, XViewError};

/// A connected region of one class.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blob {
    /// Class id.
    pub class: u8,
    /// Pixels of the smoothed region.
    pub pixels: usize,
    /// Mean of the back-projected pixels of the class inside the region, in the body frame.
    pub centre: Point3<f64>,
}

/// Extracts blobs; owns the mask it reuses between frames.
#[derive(Debug, Clone)]
pub struct BlobExtractor {
    config: BlobConfig,
    mask: GrayImage,
}

impl BlobExtractor {
    /// An extractor with the given parameters (checked by [`crate::XViewConfig::validate`]).
    pub fn new(config: BlobConfig) -> Self {
        Self {
            config,
            mask: GrayImage::new(0, 0),
        }
    }

    /// The blobs of a frame, class by class in the configured order.
    pub fn extract(&mut self, frame: &SemanticFrame) -> Result<Vec<Blob>, XViewError> {
        frame.validate()?;
        let (w, h) = (frame.width, frame.height);
        if self.mask.dimensions() != (w, h) {
            self.mask = GrayImage::new(w, h);
        }
        let mut blobs = Vec::new();
        let k = self.config.morphology_radius_px;
        for &class in &self.config.classes {
            let mut any = false;
            for (p, &c) in self.mask.iter_mut().zip(&frame.class) {
                *p = if c == class { 255 } else { 0 };
                any |= c == class;
            }
            if !any {
                continue;
            }
            if k > 0 {
                // Closing: fills holes and thin cracks, joins blobs split by a thin occluder.
                dilate_mut(&mut self.mask, Norm::LInf, k);
                erode_mut(&mut self.mask, Norm::LInf, k);
            }
            let labels = connected_components(&self.mask, Connectivity::Eight, Luma([0u8]));
            let n = labels.iter().copied().max().unwrap_or(0) as usize;
            let mut count = vec![0usize; n + 1];
            let mut sum = vec![(Vector3::zeros(), 0usize); n + 1];
            for v in 0..h {
                for u in 0..w {
                    let i = (v * w + u) as usize;
                    let label = labels.as_raw()[i] as usize;
                    if label == 0 {
                        continue;
                    }
                    count[label] += 1;
                    // Only the class's own pixels have its depth: pixels the closing added carry
                    // the depth of what covered them.
                    let d = frame.depth[i] as f64;
                    if frame.class[i] != class || !(d.is_finite() && d > 0.0) {
                        continue;
                    }
                    let p = frame.intrinsics.back_project(u, v, d);
                    if p.norm() > self.config.max_range_m {
                        continue;
                    }
                    sum[label].0 += p;
                    sum[label].1 += 1;
                }
            }
            for label in 1..=n {
                let (s, m) = sum[label];
                if count[label] < self.config.min_blob_pixels || m == 0 {
                    continue;
                }
                blobs.push(Blob {
                    class,
                    pixels: count[label],
                    centre: frame.mount * Point3::from(s / m as f64),
                });
            }
        }
        Ok(blobs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Intrinsics;
    use nalgebra::Isometry3;

    fn frame(w: u32, h: u32) -> SemanticFrame {
        SemanticFrame {
            width: w,
            height: h,
            class: vec![0; (w * h) as usize],
            depth: vec![10.0; (w * h) as usize],
            intrinsics: Intrinsics {
                fx: 50.0,
                fy: 50.0,
                cx: w as f64 / 2.0,
                cy: h as f64 / 2.0,
            },
            mount: Isometry3::identity(),
        }
    }

    fn paint(f: &mut SemanticFrame, x0: u32, y0: u32, x1: u32, y1: u32, c: u8) {
        for y in y0..y1 {
            for x in x0..x1 {
                f.class[(y * f.width + x) as usize] = c;
            }
        }
    }

    fn config() -> BlobConfig {
        BlobConfig {
            classes: vec![1, 2],
            morphology_radius_px: 1,
            min_blob_pixels: 20,
            max_range_m: 100.0,
        }
    }

    #[test]
    fn small_blobs_are_dropped_and_big_ones_centred() {
        let mut f = frame(40, 40);
        paint(&mut f, 2, 2, 6, 6, 1); // 16 pixels: below the minimum
        paint(&mut f, 20, 20, 30, 30, 1); // 100 pixels
        let blobs = BlobExtractor::new(config())
            .extract(&f)
            .expect("valid frame");
        assert_eq!(blobs.len(), 1, "{blobs:?}");
        assert_eq!(blobs[0].pixels, 100);
        // Centre pixel 25 (the mean of 20..30 + ½) back-projects to x = (25 - 20) / 50 * 10 = 1.
        assert!((blobs[0].centre - Point3::new(1.0, 1.0, 10.0)).norm() < 1e-9);
    }

    #[test]
    fn closing_fills_a_crack_and_classes_stay_apart() {
        let mut f = frame(40, 40);
        paint(&mut f, 5, 5, 15, 30, 1);
        paint(&mut f, 16, 5, 26, 30, 1); // a one-pixel crack at x = 15
        paint(&mut f, 30, 5, 38, 30, 2);
        let blobs = BlobExtractor::new(config())
            .extract(&f)
            .expect("valid frame");
        let ones: Vec<_> = blobs.iter().filter(|b| b.class == 1).collect();
        assert_eq!(ones.len(), 1, "the crack is closed: {blobs:?}");
        assert_eq!(blobs.iter().filter(|b| b.class == 2).count(), 1);
        let mut open = config();
        open.morphology_radius_px = 0;
        let blobs = BlobExtractor::new(open).extract(&f).expect("valid frame");
        assert_eq!(blobs.iter().filter(|b| b.class == 1).count(), 2);
    }

    #[test]
    fn pixels_without_depth_do_not_count_in_the_centre() {
        let mut f = frame(40, 40);
        paint(&mut f, 10, 10, 30, 20, 1);
        for y in 10..20 {
            for x in 10..20 {
                f.depth[y * 40 + x] = 0.0;
            }
        }
        let blobs = BlobExtractor::new(config())
            .extract(&f)
            .expect("valid frame");
        assert_eq!(blobs.len(), 1);
        // Only x in 20..30 has depth: centre pixel 25.
        assert!((blobs[0].centre.x - 1.0).abs() < 1e-9);
        let mut short = f.clone();
        short.depth.pop();
        assert!(BlobExtractor::new(config()).extract(&short).is_err());
    }
}
