//! The DoA evaluation matrix (`[doa_matrix]` of a `doa_evaluation` mission): the mission runs once
//! per cell of AP power x adapter gain error x path, each cell with both estimators, an oracle and
//! ours with one adapter failed. The cells and paths are fixed in the file before any run.

use serde::{Deserialize, Serialize};

use crate::mission::{Goal, Pose2};
use crate::radio::MAX_GAIN_ERROR_DB;
use crate::{Validator, positive, within};

/// `[doa_matrix]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DoaMatrix {
    /// The AP's RSS at 1 m for a 0 dBi receiver of every cell, dBm (every AP of `[radio]` gets it).
    pub ap_rss_d0_dbm: Vec<f64>,
    /// The adapters' gain-error bound of every cell, dB (`radio.wifi.gain_error_db`).
    pub gain_error_db: Vec<f64>,
    /// The paths: each replaces the mission's start, goals and time limit.
    pub paths: Vec<DoaPath>,
}

/// One path of the matrix.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DoaPath {
    /// A name for the report.
    pub name: String,
    /// Where the robot starts.
    pub start: Pose2,
    /// Goals, visited in order.
    pub goals: Vec<Goal>,
    /// Time limit of the path, s of mission time.
    pub duration_s: f64,
}

impl DoaMatrix {
    /// Checks every value's range; keys start with `doa_matrix.`.
    pub(crate) fn validate(&self, v: &mut Validator) {
        let nonempty = |n: usize| -> crate::Check {
            if n > 0 {
                Ok(())
            } else {
                Err("must list at least one value".into())
            }
        };
        v.check(
            "doa_matrix.ap_rss_d0_dbm",
            nonempty(self.ap_rss_d0_dbm.len()),
        );
        for (i, p) in self.ap_rss_d0_dbm.iter().enumerate() {
            v.check(
                format!("doa_matrix.ap_rss_d0_dbm[{i}]"),
                within(*p, -120.0, 30.0),
            );
        }
        v.check(
            "doa_matrix.gain_error_db",
            nonempty(self.gain_error_db.len()),
        );
        for (i, g) in self.gain_error_db.iter().enumerate() {
            v.check(
                format!("doa_matrix.gain_error_db[{i}]"),
                within(*g, 0.0, MAX_GAIN_ERROR_DB),
            );
        }
        v.check("doa_matrix.paths", nonempty(self.paths.len()));
        for (i, p) in self.paths.iter().enumerate() {
            let key = |k: &str| format!("doa_matrix.paths[{i}].{k}");
            v.check(key("goals"), nonempty(p.goals.len()));
            v.check(key("duration_s"), positive(p.duration_s));
            v.check(key("start.x"), crate::finite(p.start.x));
            v.check(key("start.y"), crate::finite(p.start.y));
            v.check(key("start.yaw"), crate::finite(p.start.yaw));
            for (j, g) in p.goals.iter().enumerate() {
                v.check(key(&format!("goals[{j}].x")), crate::finite(g.x));
                v.check(key(&format!("goals[{j}].y")), crate::finite(g.y));
                v.check(
                    key(&format!("goals[{j}].tolerance_m")),
                    positive(g.tolerance_m),
                );
            }
        }
    }
}
