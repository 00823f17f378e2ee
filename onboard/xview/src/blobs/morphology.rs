//! Binary dilation and erosion by a (2k + 1)² square, as two separable passes of a sliding
//! window count. The same result as `imageproc::morphology::{dilate_mut, erode_mut}` with the L∞
//! norm (a test compares them), which go through a full distance transform and took over half of
//! the blob extraction at our frame sizes.

/// Foreground value of a mask (imageproc's convention); everything else is background.
pub const ON: u8 = 255;

/// Dilates (`grow`) or erodes a row-major w × h mask in place; `scratch` is reused.
pub fn square(mask: &mut [u8], w: usize, h: usize, k: usize, grow: bool, scratch: &mut Vec<u8>) {
    if k == 0 || w == 0 || h == 0 {
        return;
    }
    scratch.clear();
    scratch.resize(w * h, 0);
    // Along rows into scratch, then along columns back into the mask.
    let rows = Lines {
        len: w,
        count: h,
        step: 1,
        line_step: w,
    };
    let cols = Lines {
        len: h,
        count: w,
        step: w,
        line_step: 1,
    };
    pass(mask, scratch, &rows, k, grow);
    pass(scratch, mask, &cols, k, grow);
}

/// `count` lines of `len` pixels, `step` apart within a line, `line_step` between line starts.
struct Lines {
    len: usize,
    count: usize,
    step: usize,
    line_step: usize,
}

/// One 1-D pass. Windows are clipped at the image's edge, as imageproc's: pixels outside count
/// as neither foreground nor background.
fn pass(src: &[u8], dst: &mut [u8], l: &Lines, k: usize, grow: bool) {
    let len = l.len;
    for line in 0..l.count {
        let base = line * l.line_step;
        let at = |i: usize| base + i * l.step;
        // Foreground pixels in the window [i - k, i + k] ∩ [0, len).
        let mut on = 0usize;
        for i in 0..k.min(len) {
            on += usize::from(src[at(i)] == ON);
        }
        for i in 0..len {
            if i + k < len {
                on += usize::from(src[at(i + k)] == ON);
            }
            if i > k {
                on -= usize::from(src[at(i - k - 1)] == ON);
            }
            let window = (i + k).min(len - 1) + 1 - i.saturating_sub(k);
            let set = if grow { on > 0 } else { on == window };
            dst[at(i)] = if set { ON } else { 0 };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::GrayImage;
    use imageproc::distance_transform::Norm;
    use imageproc::morphology::{dilate_mut, erode_mut};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn same_as_imageproc_on_random_masks() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut scratch = Vec::new();
        for case in 0..60 {
            let (w, h) = (rng.random_range(1..40u32), rng.random_range(1..30u32));
            let k = rng.random_range(1..4u8);
            let density = rng.random_range(0.05..0.95);
            let raw: Vec<u8> = (0..w * h)
                .map(|_| if rng.random::<f64>() < density { ON } else { 0 })
                .collect();
            for grow in [true, false] {
                let mut theirs = GrayImage::from_raw(w, h, raw.clone()).expect("sized buffer");
                if grow {
                    dilate_mut(&mut theirs, Norm::LInf, k);
                } else {
                    erode_mut(&mut theirs, Norm::LInf, k);
                }
                let mut ours = raw.clone();
                square(
                    &mut ours,
                    w as usize,
                    h as usize,
                    k as usize,
                    grow,
                    &mut scratch,
                );
                assert_eq!(
                    ours,
                    theirs.into_raw(),
                    "case {case}: {w}x{h}, k {k}, grow {grow}"
                );
            }
        }
    }
}
