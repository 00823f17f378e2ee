//! Segmentation noise: what a real segmenter does to a perfect segmentation (annex G Fig. 6f
//! compares perfect and CNN segmentation): labels flip at class boundaries and small objects are
//! missed.

use std::collections::HashMap;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::SegmentedFrame;

/// Options of the noise; [`SegmentationNoise::default`] applies none.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SegmentationNoise {
    /// Probability that a pixel next to another class takes that class.
    pub boundary_flip_probability: f64,
    /// Instances with fewer visible pixels than this are missed: they take the class around them.
    pub min_instance_pixels: usize,
}

impl SegmentationNoise {
    /// Applies the noise to `frame`'s classes (depth and instances, the truth, are left as is).
    pub fn apply(&self, frame: &mut SegmentedFrame, seed: u64) {
        let (w, h) = (frame.width as usize, frame.height as usize);
        if self.min_instance_pixels > 0 {
            self.miss_small(frame, w, h);
        }
        if self.boundary_flip_probability > 0.0 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let before = frame.class.clone();
            for y in 0..h {
                for x in 0..w {
                    let k = y * w + x;
                    let n = neighbours(x, y, w, h).find(|&j| before[j] != before[k]);
                    if let Some(j) = n
                        && rng.random::<f64>() < self.boundary_flip_probability
                    {
                        frame.class[k] = before[j];
                    }
                }
            }
        }
    }

    fn miss_small(&self, frame: &mut SegmentedFrame, w: usize, h: usize) {
        let mut counts: HashMap<u32, usize> = HashMap::new();
        for &i in frame.instance.iter().filter(|&&i| i != 0) {
            *counts.entry(i).or_default() += 1;
        }
        let mut small: Vec<u32> = counts
            .into_iter()
            .filter(|&(_, c)| c < self.min_instance_pixels)
            .map(|(i, _)| i)
            .collect();
        // Filled in id order: a fill changes what its neighbours see around them, so the
        // hash map's order would make the frame differ from run to run.
        small.sort_unstable();
        for id in small {
            // The class most seen around the instance.
            let mut around: HashMap<u8, usize> = HashMap::new();
            for k in (0..w * h).filter(|&k| frame.instance[k] == id) {
                for j in neighbours(k % w, k / w, w, h) {
                    if frame.instance[j] != id {
                        *around.entry(frame.class[j]).or_default() += 1;
                    }
                }
            }
            let fill = around
                .into_iter()
                .max_by_key(|&(c, n)| (n, c))
                .map_or(0, |(c, _)| c);
            for k in 0..w * h {
                if frame.instance[k] == id {
                    frame.class[k] = fill;
                }
            }
        }
    }
}

/// The 4-neighbours of (x, y) inside the image.
fn neighbours(x: usize, y: usize, w: usize, h: usize) -> impl Iterator<Item = usize> {
    let k = y * w + x;
    [
        (x > 0).then(|| k - 1),
        (x + 1 < w).then(|| k + 1),
        (y > 0).then(|| k - w),
        (y + 1 < h).then(|| k + w),
    ]
    .into_iter()
    .flatten()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame() -> SegmentedFrame {
        // 10×10 of class 1; a 2×2 instance 7 of class 5 and a 4×4 instance 8 of class 4.
        let mut f = SegmentedFrame {
            width: 10,
            height: 10,
            class: vec![1; 100],
            instance: vec![0; 100],
            depth: vec![5.0; 100],
        };
        for (x0, s, id, c) in [(1, 2, 7, 5), (5, 4, 8, 4)] {
            for y in x0..x0 + s {
                for x in x0..x0 + s {
                    f.class[y * 10 + x] = c;
                    f.instance[y * 10 + x] = id;
                }
            }
        }
        f
    }

    #[test]
    fn missed_instances_are_filled_in_id_order_on_every_run() {
        // [2, A, A, B, B, 3]: filling A (id 7) first makes both 6, B (id 8) first both 5; the
        // hash map's order must not decide (each map has its own random order).
        let frame = || SegmentedFrame {
            width: 6,
            height: 1,
            class: vec![2, 5, 5, 6, 6, 3],
            instance: vec![0, 7, 7, 8, 8, 0],
            depth: vec![5.0; 6],
        };
        for _ in 0..40 {
            let mut f = frame();
            SegmentationNoise {
                boundary_flip_probability: 0.0,
                min_instance_pixels: 3,
            }
            .apply(&mut f, 1);
            assert_eq!(f.class, vec![2, 6, 6, 6, 6, 3]);
        }
    }

    #[test]
    fn small_instances_vanish_into_their_surroundings() {
        let mut f = frame();
        SegmentationNoise {
            boundary_flip_probability: 0.0,
            min_instance_pixels: 5,
        }
        .apply(&mut f, 1);
        assert!(!f.class.contains(&5), "the 4-pixel car is missed");
        assert_eq!(
            f.class.iter().filter(|&&c| c == 4).count(),
            16,
            "the big one stays"
        );
        assert_eq!(f.instance, frame().instance, "truth untouched");
    }

    #[test]
    fn flips_happen_only_at_boundaries() {
        let clean = frame();
        let mut f = frame();
        SegmentationNoise {
            boundary_flip_probability: 0.5,
            min_instance_pixels: 0,
        }
        .apply(&mut f, 3);
        let flipped: Vec<usize> = (0..100).filter(|&k| f.class[k] != clean.class[k]).collect();
        assert!(!flipped.is_empty());
        for k in flipped {
            assert!(
                neighbours(k % 10, k / 10, 10, 10).any(|j| clean.class[j] != clean.class[k]),
                "pixel {k} flipped away from a boundary"
            );
        }
    }
}
