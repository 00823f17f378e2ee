//! The teleoperation mission: `[teleop]` (kind `teleop`, §1.3.4 and annex C §4-5: the operator
//! drives the UGV through a maze from the web station, looking for symbols on the walls without
//! losing the link).
//!
//! The run is paced in real time (an operator drives); the robot's traffic to the station goes
//! through the Zenoh bridge named here, which passes nothing while the simulated link is down.

use serde::{Deserialize, Serialize};

use crate::{Validator, positive, within};

/// A symbol on a maze wall: a square patch centred on the wall's surface.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Symbol {
    /// Centre, m (on a wall's outline).
    pub x: f64,
    /// Centre, m.
    pub y: f64,
    /// Edge length, m.
    pub size_m: f64,
    /// Colour, RGB.
    pub rgb: [u8; 3],
}

/// A named region of the maze (annex C fig. 6's A-H), for coverage and where the link was lost.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Region {
    /// Its letter.
    pub name: String,
    /// Corner, m.
    pub min_x: f64,
    /// Corner, m.
    pub min_y: f64,
    /// Corner, m.
    pub max_x: f64,
    /// Corner, m.
    pub max_y: f64,
}

impl Region {
    /// Whether (x, y) lies inside.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        (self.min_x..=self.max_x).contains(&x) && (self.min_y..=self.max_y).contains(&y)
    }
}

/// The `[teleop]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeleopMission {
    /// The bridge file, relative to the mission file.
    pub bridge: String,
    /// Camera frames per second.
    pub camera_rate_hz: f64,
    /// Horizontal field of view of the camera, degrees.
    pub camera_fov_deg: f64,
    /// End the run when the link is lost, as the study did (annex C §4.5).
    #[serde(default = "yes")]
    pub stop_on_signal_lost: bool,
    /// Side of the coverage grid's squares, m (the study's 15 cm, §5.2.5).
    pub coverage_cell_m: f64,
    /// The symbols on the walls.
    pub symbols: Vec<Symbol>,
    /// The maze's regions.
    #[serde(default)]
    pub regions: Vec<Region>,
}

fn yes() -> bool {
    true
}

impl TeleopMission {
    pub(crate) fn validate(&self, v: &mut Validator) {
        v.check(
            "teleop.camera_rate_hz",
            within(self.camera_rate_hz, 1.0, 60.0),
        );
        v.check(
            "teleop.camera_fov_deg",
            within(self.camera_fov_deg, 20.0, 150.0),
        );
        v.check(
            "teleop.coverage_cell_m",
            within(self.coverage_cell_m, 0.01, 5.0),
        );
        if self.bridge.trim().is_empty() {
            v.check("teleop.bridge", Err("must name the bridge file".into()));
        }
        // The camera reports symbols seen as a 64-bit set.
        if self.symbols.len() > 64 {
            v.check(
                "teleop.symbols",
                Err(format!("{} symbols, at most 64", self.symbols.len())),
            );
        }
        for (i, s) in self.symbols.iter().enumerate() {
            v.check(format!("teleop.symbols[{i}].size_m"), positive(s.size_m));
            v.check(format!("teleop.symbols[{i}].x"), crate::finite(s.x));
            v.check(format!("teleop.symbols[{i}].y"), crate::finite(s.y));
        }
        for (i, r) in self.regions.iter().enumerate() {
            if !(r.min_x < r.max_x && r.min_y < r.max_y) {
                v.check(
                    format!("teleop.regions[{i}]"),
                    Err("min_x < max_x and min_y < max_y are needed".into()),
                );
            }
        }
    }
}
