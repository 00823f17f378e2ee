//! Where a picture goes: a PNG through plotters' bitmap backend and its image encoder, an SVG
//! through its SVG backend (the project's one SVG writer), or memory.

use std::path::{Path, PathBuf};

use plotters::drawing::DrawingAreaErrorKind;
use plotters::prelude::{BitMapBackend, DrawingBackend, IntoDrawingArea, SVGBackend, WHITE};

use crate::{Picture, PictureError};

/// What drawing on a backend failed with: plotters' message, which names the backend's error.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DrawError(pub String);

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for DrawError {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        Self(e.to_string())
    }
}

/// A file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Portable Network Graphics, 8-bit RGB.
    Png,
    /// Scalable Vector Graphics.
    Svg,
}

impl Format {
    /// The format named by `path`'s extension (case-insensitive).
    pub fn of(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "png" => Some(Self::Png),
            "svg" => Some(Self::Svg),
            _ => None,
        }
    }
}

fn draw_on<DB: DrawingBackend>(backend: DB, picture: &impl Picture) -> Result<(), DrawError> {
    let root = backend.into_drawing_area();
    root.fill(&WHITE)?;
    picture.draw(&root)?;
    root.present()?;
    Ok(())
}

/// Draws `picture` into `path`, PNG or SVG by the extension.
pub fn write(path: &Path, picture: &impl Picture) -> Result<(), PictureError> {
    let format = Format::of(path).ok_or_else(|| PictureError::UnknownFormat {
        path: path.to_path_buf(),
    })?;
    picture.check()?;
    let size = picture.size();
    let drawn = match format {
        Format::Png => draw_on(BitMapBackend::new(path, size), picture),
        Format::Svg => draw_on(SVGBackend::new(path, size), picture),
    };
    drawn.map_err(|e| PictureError::Draw {
        path: path.to_path_buf(),
        reason: e.0,
    })
}

fn in_memory(e: DrawError) -> PictureError {
    PictureError::Draw {
        path: PathBuf::new(),
        reason: e.0,
    }
}

/// Draws `picture` as SVG text.
pub fn render_svg(picture: &impl Picture) -> Result<String, PictureError> {
    picture.check()?;
    let mut out = String::new();
    draw_on(SVGBackend::with_string(&mut out, picture.size()), picture).map_err(in_memory)?;
    Ok(out)
}

/// Draws `picture` as 8-bit RGB pixels, rows top to bottom (width × height × 3 bytes).
pub fn render_rgb(picture: &impl Picture) -> Result<Vec<u8>, PictureError> {
    picture.check()?;
    let (w, h) = picture.size();
    let mut buf = vec![0u8; w as usize * h as usize * 3];
    draw_on(BitMapBackend::with_buffer(&mut buf, (w, h)), picture).map_err(in_memory)?;
    Ok(buf)
}
