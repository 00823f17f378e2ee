//! The reference estimator: central finite differences of the four corners (annex C eqs. 2-3).
//!
//! Annex C writes eq. 2 with x to the right and y forward. In REP-103 (x forward, y left) it reads
//! `g_x = ((R_FR - R_BR) + (R_FL - R_BL)) / (2 D_x)` and
//! `g_y = ((R_FL - R_FR) + (R_BL - R_BR)) / (2 D_y)`, with `D_x`, `D_y` the front-back and
//! left-right antenna separations; eq. 3 is then `atan2(g_y, g_x)`.

use hal::Nanos;

use crate::config::DoaConfig;
use crate::estimate::{Estimate, angle_std};
use crate::geometry::corner_index;
use crate::input::FrontEnd;
use crate::output::DoaStatus;

/// The finite-difference gradient of eq. 2 over the corners' filtered RSS.
#[derive(Debug, Clone, Copy)]
pub struct FiniteDifference {
    /// Adapter index of FR, FL, BR, BL.
    corners: [Option<usize>; 4],
    dx_m: f64,
    dy_m: f64,
}

impl FiniteDifference {
    /// Finds the corners in `cfg` and their separations.
    pub fn new(cfg: &DoaConfig) -> Self {
        let mut corners = [None; 4];
        for (i, a) in cfg.adapters.iter().enumerate() {
            if let Some(c) = corner_index(a.placement) {
                corners[c] = Some(i);
            }
        }
        let pos = |c: usize| corners[c].map(|i| (cfg.adapters[i].x_m, cfg.adapters[i].y_m));
        let (mut dx_m, mut dy_m) = (f64::NAN, f64::NAN);
        if let (Some(fr), Some(fl), Some(br), Some(bl)) = (pos(0), pos(1), pos(2), pos(3)) {
            dx_m = (fr.0 + fl.0 - br.0 - bl.0) / 2.0;
            dy_m = (fl.1 + bl.1 - fr.1 - br.1) / 2.0;
        }
        Self {
            corners,
            dx_m,
            dy_m,
        }
    }

    /// Eq. 2 on the current filtered corner values; the reason when it cannot be formed.
    pub fn estimate(&self, front: &FrontEnd, now: Nanos) -> Result<Estimate, DoaStatus> {
        if !(self.dx_m.abs() > 1e-3 && self.dy_m.abs() > 1e-3) {
            return Err(DoaStatus::TooFewAdapters);
        }
        let mut r = [0.0; 4];
        let mut v = [0.0; 4];
        for (c, slot) in self.corners.iter().enumerate() {
            let Some(i) = *slot else {
                return Err(DoaStatus::TooFewAdapters);
            };
            let Some((mean, var)) = front.filtered(i, now) else {
                return Err(DoaStatus::TooFewAdapters);
            };
            if !front.is_ready(i, now) {
                return Err(DoaStatus::WarmingUp);
            }
            r[c] = mean;
            v[c] = var;
        }
        let [fr, fl, br, bl] = r;
        let gx = ((fr - br) + (fl - bl)) / (2.0 * self.dx_m); // annex C eq. 2, REP-103 axes
        let gy = ((fl - fr) + (bl - br)) / (2.0 * self.dy_m);
        // Each filtered corner value is an independent mean with variance v[c].
        let sum_var: f64 = v.iter().sum();
        let cross = (-v[0] + v[1] + v[2] - v[3]) / (4.0 * self.dx_m * self.dy_m);
        let cov = [
            [sum_var / (4.0 * self.dx_m * self.dx_m), cross],
            [cross, sum_var / (4.0 * self.dy_m * self.dy_m)],
        ];
        Ok(Estimate {
            gradient_robot: [gx, gy],
            angle_std_rad: angle_std([gx, gy], cov),
            adapters_used: 4,
        })
    }
}
