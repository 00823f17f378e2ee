//! The coil-heating integrator behind the duty limit.
//!
//! Every pulse's energy ends up as heat in the coil and the bridge; the integrator adds it and
//! sheds heat at a constant cooling power (a leaky bucket). A pulse is refused when the heat it
//! would add does not fit under the capacity. So bursts of `capacity / E_pulse` pulses pass, and
//! the sustained rate is `cooling / E_pulse`. A constant cooling power is ours: it is
//! conservative against Newton cooling (which sheds more when hotter), needs no coil temperature
//! sensor, and is exact in integers. Heat is kept in nanojoules so that the cooling of a 1 µs
//! step (0.5 µJ at the default 500 mW) is not lost to rounding.

use crate::Micros;

/// Heat in the coil, nJ, and when it was last cooled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Heat {
    heat_nj: u64,
    last_us: Option<Micros>,
}

impl Heat {
    /// Sheds `cooling_mw` from the last update until `now`.
    pub fn cool(&mut self, now: Micros, cooling_mw: u32) {
        if let Some(last) = self.last_us {
            // mW · µs = nJ.
            let shed = now
                .saturating_sub(last)
                .saturating_mul(u64::from(cooling_mw));
            self.heat_nj = self.heat_nj.saturating_sub(shed);
        }
        self.last_us = Some(self.last_us.map_or(now, |l| l.max(now)));
    }

    /// Adds a pulse's energy, µJ.
    pub fn add_uj(&mut self, energy_uj: u64) {
        self.heat_nj = self.heat_nj.saturating_add(energy_uj.saturating_mul(1_000));
    }

    /// True when `energy_uj` more would not fit under `capacity_mj`.
    pub fn would_exceed(&self, energy_uj: u64, capacity_mj: u32) -> bool {
        self.heat_nj.saturating_add(energy_uj.saturating_mul(1_000))
            > u64::from(capacity_mj).saturating_mul(1_000_000)
    }

    /// The heat as a fraction of `capacity_mj`, in thousandths (saturating at 65 535).
    pub fn permille(&self, capacity_mj: u32) -> u16 {
        let cap_nj = u64::from(capacity_mj.max(1)) * 1_000_000;
        u16::try_from(self.heat_nj.saturating_mul(1_000) / cap_nj).unwrap_or(u16::MAX)
    }

    /// The heat, µJ.
    pub fn heat_uj(&self) -> u64 {
        self.heat_nj / 1_000
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn burst_then_sustained_rate() {
        let mut h = Heat::default();
        h.cool(0, 500);
        // Ten 3 J pulses fill a 30 J capacity; the eleventh does not fit.
        for _ in 0..10 {
            assert!(!h.would_exceed(3_000_000, 30_000));
            h.add_uj(3_000_000);
        }
        assert!(h.would_exceed(3_000_000, 30_000));
        assert_eq!(h.permille(30_000), 1_000);
        // 500 mW sheds 3 J in 6 s.
        h.cool(5_999_999, 500);
        assert!(h.would_exceed(3_000_000, 30_000));
        h.cool(6_000_000, 500);
        assert!(!h.would_exceed(3_000_000, 30_000));
    }

    #[test]
    fn one_microsecond_steps_cool_like_one_big_step() {
        let mut a = Heat::default();
        let mut b = Heat::default();
        for h in [&mut a, &mut b] {
            h.cool(0, 500);
            h.add_uj(1_000_000);
        }
        for t in 1..=100_000 {
            a.cool(t, 500);
        }
        b.cool(100_000, 500);
        assert_eq!(a, b);
        assert_eq!(a.heat_uj(), 1_000_000 - 50_000);
        // Time going backwards does not heat.
        a.cool(10, 500);
        assert_eq!(a.heat_uj(), 950_000);
    }
}
