//! The embedded font: DejaVu Sans, registered with plotters' ab_glyph text renderer once.

use std::sync::Once;

use plotters::style::FontStyle;

/// The family name pictures ask plotters for.
pub const FAMILY: &str = "sans-serif";

/// DejaVu Sans 2.37 (Bitstream Vera licence, `fonts/LICENSE-DejaVu.txt`).
static DEJAVU_SANS: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

static REGISTER: Once = Once::new();

/// Registers the font under [`FAMILY`] for every style (bold and italic fall back to it).
pub fn ensure_registered() {
    REGISTER.call_once(|| {
        // The bytes are a valid TrueType file checked in with the crate; a test draws text.
        if plotters::style::register_font(FAMILY, FontStyle::Normal, DEJAVU_SANS).is_err() {
            log::error!("the embedded DejaVu Sans font did not parse; pictures will lack text");
        }
    });
}
