//! The product's pictures, drawn with `plotters`: radio maps, RSS over time, mission worlds and
//! formation plans, as PNG or SVG (DESIGN.md: results people would rather see than read).
//!
//! This crate is the one place that draws. Algorithm crates provide data; the pictures take it
//! as small plain structs defined here, so that a picture can be made from a test, an example or
//! a recorded run alike:
//!
//! - [`RadioMapPicture`]: mean and variance of a radio map side by side, each with its colour
//!   bar, driven paths named in a legend, AP markers, building outlines and walls.
//! - [`CloudPicture`]: point clouds projected on a plane (registered maps), one colour each.
//! - [`SeriesPicture`]: link RSS over time, one line per run, with the connection threshold.
//! - [`WorldPicture`]: a map of the world (obstacles, tree segments, named paths, robot discs,
//!   start and goal markers); [`mission_picture`], [`carry_picture`] and
//!   [`formation_plan_picture`] build it from a mission or a formation plan.
//!
//! [`write`] chooses the format by the file's extension (`.png` or `.svg`); [`render_svg`] and
//! [`render_rgb`] draw in memory. Every picture has a title, axes with ticks and units, a legend
//! naming its runs and paths and, for heat maps, colour bars with their units.
//!
//! Dependencies: the mission and formation adapters take `settings` (the mission's world) and
//! `formation` (a plan's trees, states and formation offsets) directly, because turning those
//! into a picture is the same 20-40 lines for every caller (the CLI and the examples) and
//! should be written once, here. Radio maps need no such adapter: a grid and two arrays are
//! already plain data, so this crate does not depend on `radio`.
//!
//! Text uses DejaVu Sans, embedded with `include_bytes!` (`fonts/`, licence beside it) and
//! rasterised by `ab_glyph`, so pictures have a real font on a machine with no fonts installed.
//!
//! Pictures are drawn after runs, never inside the control loop: this crate allocates freely.
#![warn(missing_docs)]

mod cloud;
mod font;
mod formation_plan;
mod layout;
mod legend;
mod mission;
mod output;
mod radio_map;
mod series;
mod style;
mod world;

use std::path::PathBuf;

pub use cloud::{CloudLayer, CloudPicture};
pub use formation_plan::{FormationPictureOptions, formation_plan_picture};
pub use mission::{MissionTrace, carry_picture, mission_picture};
pub use output::{DrawError, Format, render_rgb, render_svg, write};
pub use radio_map::{FieldLabels, HeatGrid, RadioMapPicture};
pub use series::{Series, SeriesPicture};
pub use style::{PALETTE, Rgb, palette};
pub use world::{Disc, Marker, MarkerKind, NamedPath, PathStyle, Polygon, WorldPicture};

/// A point in the world plane, m (x east, y north).
pub type Point = [f64; 2];

/// Why a picture was not made.
#[derive(Debug, thiserror::Error)]
pub enum PictureError {
    /// The file name's extension names no format this crate writes.
    #[error("{}: unknown picture format (use .png or .svg)", .path.display())]
    UnknownFormat {
        /// The file.
        path: PathBuf,
    },
    /// Drawing or writing failed (plotters' message, which names the backend's error).
    #[error("{}: {reason}", .path.display())]
    Draw {
        /// The file (empty when drawing in memory).
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
    /// The picture has nothing to show.
    #[error("nothing to draw: {0}")]
    Empty(String),
}

/// A picture that can be drawn on any plotters backend.
pub trait Picture {
    /// Size in pixels (SVG user units), width × height.
    fn size(&self) -> (u32, u32);
    /// Checks that there is something to draw, before a file is created.
    fn check(&self) -> Result<(), PictureError>;
    /// Draws on `root`, which has [`Picture::size`].
    fn draw<DB: plotters::prelude::DrawingBackend>(
        &self,
        root: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    ) -> Result<(), DrawError>;
}

#[cfg(test)]
mod tests;
