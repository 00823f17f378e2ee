//! Pixel conversions from what a V4L2 camera delivers to the detector's `Rgb8`.
//!
//! YUYV (YUV 4:2:2, the format every UVC camera offers uncompressed) is converted with the
//! BT.601 limited-range matrix in integer arithmetic, as libv4lconvert does; RGB3 is copied row
//! by row (its stride may be wider than the row). Both write a tightly packed frame (stride =
//! 3 · width) and never allocate.

/// Why a frame could not be converted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum ConvertError {
    /// The camera's buffer is shorter than its format says.
    #[error("the frame holds {got} bytes, its format needs {need}")]
    ShortFrame {
        /// Bytes the format needs.
        need: usize,
        /// Bytes delivered.
        got: usize,
    },
    /// The output buffer is too small for the RGB frame.
    #[error("the output holds {got} bytes, the RGB frame needs {need}")]
    ShortOutput {
        /// Bytes needed.
        need: usize,
        /// Bytes available.
        got: usize,
    },
    /// The rows overlap.
    #[error("a row of {row} bytes at a stride of {stride}")]
    Stride {
        /// Bytes per row in the buffer.
        stride: usize,
        /// Bytes a row of pixels needs.
        row: usize,
    },
    /// YUYV needs an even width.
    #[error("YUYV frame of odd width {0}")]
    OddWidth(u32),
}

#[inline]
fn clamp_u8(v: i32) -> u8 {
    v.clamp(0, 255) as u8
}

/// One pixel from limited-range Y'CbCr (BT.601): R = 1.164(Y−16) + 1.596(Cr−128), and so on,
/// in 8.8 fixed point.
#[inline]
fn yuv_to_rgb(y: u8, u: u8, v: u8) -> [u8; 3] {
    let c = 298 * (i32::from(y) - 16);
    let d = i32::from(u) - 128;
    let e = i32::from(v) - 128;
    [
        clamp_u8((c + 409 * e + 128) >> 8),
        clamp_u8((c - 100 * d - 208 * e + 128) >> 8),
        clamp_u8((c + 516 * d + 128) >> 8),
    ]
}

/// Checks the source holds `height` rows of `row` bytes at `stride`, and the output a packed
/// RGB frame; the RGB frame's length.
fn check(
    width: u32,
    height: u32,
    row: usize,
    stride: usize,
    src_len: usize,
    out_len: usize,
) -> Result<usize, ConvertError> {
    if stride < row {
        return Err(ConvertError::Stride { stride, row });
    }
    let h = height as usize;
    let need = if h == 0 { 0 } else { stride * (h - 1) + row };
    if src_len < need {
        return Err(ConvertError::ShortFrame { need, got: src_len });
    }
    let out_need = width as usize * h * 3;
    if out_len < out_need {
        return Err(ConvertError::ShortOutput {
            need: out_need,
            got: out_len,
        });
    }
    Ok(out_need)
}

/// YUYV (Y0 U Y1 V per two pixels) with `stride` bytes per row into packed RGB8; the bytes
/// written.
pub fn yuyv_to_rgb8(
    src: &[u8],
    width: u32,
    height: u32,
    stride: usize,
    out: &mut [u8],
) -> Result<usize, ConvertError> {
    if !width.is_multiple_of(2) {
        return Err(ConvertError::OddWidth(width));
    }
    let w = width as usize;
    let n = check(width, height, w * 2, stride, src.len(), out.len())?;
    if n == 0 {
        return Ok(0);
    }
    for (row_out, row_in) in out[..n].chunks_exact_mut(w * 3).zip(src.chunks(stride)) {
        for (px, q) in row_out
            .chunks_exact_mut(6)
            .zip(row_in[..w * 2].chunks_exact(4))
        {
            let (y0, u, y1, v) = (q[0], q[1], q[2], q[3]);
            px[..3].copy_from_slice(&yuv_to_rgb(y0, u, v));
            px[3..].copy_from_slice(&yuv_to_rgb(y1, u, v));
        }
    }
    Ok(n)
}

/// RGB3 (packed R G B) with `stride` bytes per row into packed RGB8; the bytes written.
pub fn rgb3_to_rgb8(
    src: &[u8],
    width: u32,
    height: u32,
    stride: usize,
    out: &mut [u8],
) -> Result<usize, ConvertError> {
    let w = width as usize;
    let n = check(width, height, w * 3, stride, src.len(), out.len())?;
    if n == 0 {
        return Ok(0);
    }
    for (r, row_out) in out[..n].chunks_exact_mut(w * 3).enumerate() {
        let start = r * stride;
        row_out.copy_from_slice(&src[start..start + w * 3]);
    }
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bt601_limited_range_primaries() {
        // Black, white and the primaries of 75 % colour bars (ITU-R BT.601 limited range).
        assert_eq!(yuv_to_rgb(16, 128, 128), [0, 0, 0]);
        assert_eq!(yuv_to_rgb(235, 128, 128), [255, 255, 255]);
        let red = yuv_to_rgb(81, 90, 240);
        assert!(red[0] > 250 && red[1] < 5 && red[2] < 5, "{red:?}");
        let blue = yuv_to_rgb(41, 240, 110);
        assert!(blue[2] > 250 && blue[0] < 5 && blue[1] < 5, "{blue:?}");
        let green = yuv_to_rgb(145, 54, 34);
        assert!(green[1] > 250 && green[0] < 5 && green[2] < 5, "{green:?}");
    }

    #[test]
    fn yuyv_shares_chroma_between_pixel_pairs_and_honours_stride() {
        // 4 × 2 frame, stride 12 bytes (4 bytes of padding per row).
        let mut src = vec![0u8; 24];
        // Row 0: a red pair then a white pair; row 1: black, black.
        src[..8].copy_from_slice(&[81, 90, 81, 240, 235, 128, 235, 128]);
        src[8..12].copy_from_slice(&[9, 9, 9, 9]);
        src[12..20].copy_from_slice(&[16, 128, 16, 128, 16, 128, 16, 128]);
        let mut out = [0u8; 4 * 2 * 3];
        assert_eq!(yuyv_to_rgb8(&src, 4, 2, 12, &mut out), Ok(24));
        assert!(out[0] > 250 && out[3] > 250 && out[4] < 5, "{out:?}");
        assert_eq!(&out[6..12], &[255; 6]);
        assert_eq!(&out[12..], &[0; 12]);
    }

    #[test]
    fn short_frames_odd_widths_and_small_outputs_are_refused() {
        let mut out = [0u8; 12];
        assert_eq!(
            yuyv_to_rgb8(&[0; 7], 2, 2, 4, &mut out),
            Err(ConvertError::ShortFrame { need: 8, got: 7 })
        );
        assert_eq!(
            yuyv_to_rgb8(&[0; 8], 3, 2, 6, &mut out),
            Err(ConvertError::OddWidth(3))
        );
        assert_eq!(
            yuyv_to_rgb8(&[0; 8], 2, 2, 4, &mut out[..11]),
            Err(ConvertError::ShortOutput { need: 12, got: 11 })
        );
        assert_eq!(
            yuyv_to_rgb8(&[0; 8], 2, 2, 3, &mut out),
            Err(ConvertError::Stride { stride: 3, row: 4 })
        );
        assert_eq!(yuyv_to_rgb8(&[], 0, 0, 0, &mut out), Ok(0));
        assert_eq!(
            rgb3_to_rgb8(&[0; 11], 2, 2, 6, &mut out),
            Err(ConvertError::ShortFrame { need: 12, got: 11 })
        );
    }

    #[test]
    fn rgb3_rows_are_copied_without_their_padding() {
        let src: Vec<u8> = (0..16).collect(); // 2 × 2, stride 8
        let mut out = [0u8; 12];
        assert_eq!(rgb3_to_rgb8(&src, 2, 2, 8, &mut out), Ok(12));
        assert_eq!(out, [0, 1, 2, 3, 4, 5, 8, 9, 10, 11, 12, 13]);
    }
}
