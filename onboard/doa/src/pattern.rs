//! Antenna gain patterns in the estimator's inner loops: the pattern itself is a hardware
//! description (`hal::antenna`); here it is tabulated so that no cycle calls a transcendental
//! function per adapter.

use core::f64::consts::{PI, TAU};

pub use hal::antenna::AntennaPattern;

/// Bins of [`GainTable`] over one turn. Our choice: 1.4 degree bins keep the linear
/// interpolation error under 0.05 dB for the default pattern.
pub const GAIN_TABLE_BINS: usize = 256;

/// A pattern tabulated over one turn, for the estimator's inner loops (no transcendental calls).
#[derive(Debug, Clone, Copy)]
pub struct GainTable {
    gains: [f32; GAIN_TABLE_BINS + 1],
    constant: bool,
}

impl GainTable {
    /// Tabulates `pattern`.
    pub fn new(pattern: &AntennaPattern) -> Self {
        let mut gains = [0.0_f32; GAIN_TABLE_BINS + 1];
        for (i, g) in gains.iter_mut().enumerate() {
            let a = -PI + TAU * i as f64 / GAIN_TABLE_BINS as f64;
            *g = pattern.gain_db(a) as f32;
        }
        Self {
            gains,
            constant: !pattern.is_directional(),
        }
    }

    /// Gain in dBi `off_boresight_rad` off boresight (any angle; wrapped).
    #[inline]
    pub fn gain_db(&self, off_boresight_rad: f64) -> f64 {
        if self.constant {
            return f64::from(self.gains[0]);
        }
        let mut u = (off_boresight_rad + PI) / TAU;
        u -= libm::floor(u);
        let x = u * GAIN_TABLE_BINS as f64;
        let i = (x as usize).min(GAIN_TABLE_BINS - 1);
        let f = x - i as f64;
        let g0 = f64::from(self.gains[i]);
        let g1 = f64::from(self.gains[i + 1]);
        g0 + f * (g1 - g0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DIR: AntennaPattern = AntennaPattern::Directional {
        peak_gain_dbi: 6.0,
        front_to_back_db: 15.0,
        half_power_beamwidth_rad: PI / 2.0,
    };

    #[test]
    fn directional_pattern_meets_its_datasheet_numbers() {
        assert!(DIR.is_valid());
        assert!((DIR.gain_db(0.0) - 6.0).abs() < 1e-9);
        assert!((DIR.gain_db(PI) - (6.0 - 15.0)).abs() < 1e-9);
        assert!((DIR.gain_db(PI / 4.0) - (6.0 - 3.0103)).abs() < 1e-3);
        assert!((DIR.gain_db(-PI / 4.0) - DIR.gain_db(PI / 4.0)).abs() < 1e-12);
        let mut last = DIR.gain_db(0.0);
        for i in 1..=100 {
            let g = DIR.gain_db(PI * f64::from(i) / 100.0);
            assert!(g < last, "gain falls monotonically off boresight");
            last = g;
        }
    }

    #[test]
    fn table_matches_pattern() {
        let t = GainTable::new(&DIR);
        for i in 0..1000 {
            let a = -7.0 + 14.0 * f64::from(i) / 1000.0;
            assert!((t.gain_db(a) - DIR.gain_db(a)).abs() < 0.05, "angle {a}");
        }
        let omni = AntennaPattern::Omni { gain_dbi: 2.0 };
        assert_eq!(GainTable::new(&omni).gain_db(1.0), 2.0);
        let bad = AntennaPattern::Directional {
            peak_gain_dbi: 6.0,
            front_to_back_db: 2.0,
            half_power_beamwidth_rad: 1.0,
        };
        assert!(!bad.is_valid());
    }
}
