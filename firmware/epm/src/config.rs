//! The pulse driver's configuration: defaults, validation, and the charge the pulse needs.
//!
//! The reference gives the pulse (§V-A: "a short 2.5 ms current pulse of 80 A" from "the MAV's
//! onboard 15 V batteries", "0.8 mWh per switch"); everything else here is ours and says why.
//!
//! The charge interlock follows E = ½CV²: the capacitor must hold the energy the pulse takes,
//! E_pulse = V_supply · I_nominal · t_pulse (3 J = 0.83 mWh with the reference's numbers, its
//! "about 0.8 mWh per switch"), on top of what is left at the floor voltage below which the coil
//! current V/R falls too low to switch the Alnico:
//!
//! ½ C V_ready² = E_pulse + ½ C V_floor²  ⇒  V_ready = √(V_floor² + 2 E_pulse / C).
//!
//! With the defaults (C = 100 mF, V_floor = 12 V) that is 14.28 V, reachable from the 15 V
//! supply. The model is conservative: a capacitor discharging through the coil's resistance
//! delivers less than V_supply · I_nominal · t (its current falls as its voltage does), so a pulse
//! from V_ready ends above V_floor.

/// Every configurable value, in the board's integer units.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Config {
    /// Pulse width, µs. Default 2 500: the reference's "short 2.5 ms current pulse".
    pub pulse_width_us: u32,
    /// Nominal peak coil current, mA. Default 80 000: the reference's "current pulse of 80 A".
    pub nominal_current_ma: u32,
    /// Over-current trip, mA. Default 100 000 (ours: 1.25 × nominal, above the nominal peak with
    /// the tolerances of the capacitor and the coil, far below a shorted coil's current).
    pub trip_current_ma: u32,
    /// Supply voltage the charger charges towards, mV. Default 15 000: the reference's "MAV's
    /// onboard 15 V batteries".
    pub supply_mv: u32,
    /// Pulse capacitance, µF. Default 100 000 (ours: 100 mF keeps the voltage sag of an 80 A,
    /// 2.5 ms pulse near 13 %, so the current stays above 64 A, and the battery never sees the
    /// 80 A spike, only the charger's current).
    pub capacitance_uf: u32,
    /// Lowest capacitor voltage a pulse may end at, mV. Default 12 000 (ours: 80 % of the supply,
    /// so the coil current stays at 80 % of nominal to the end of the pulse; the reference does
    /// not give the Alnico's switching current).
    pub floor_mv: u32,
    /// Minimum time from the end of one pulse to the start of the next, ms. Default 1 000 (ours:
    /// the picking state machine switches seconds apart; this stops a repeated command from
    /// chattering the magnet).
    pub min_interval_ms: u32,
    /// Time the charger may take to reach the ready voltage while enabled, ms. Default 5 000
    /// (ours: three times the 1.5 s our 0.5 s RC charger takes from empty).
    pub charge_timeout_ms: u32,
    /// Coil heat the duty limit allows, mJ. Default 30 000 (ours: a burst of ten 3 J pulses).
    pub heat_capacity_mj: u32,
    /// Heat the coil sheds, mW. Default 500 (ours: a sustained rate of one 3 J pulse per 6 s).
    pub cooling_mw: u32,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            pulse_width_us: 2_500,
            nominal_current_ma: 80_000,
            trip_current_ma: 100_000,
            supply_mv: 15_000,
            capacitance_uf: 100_000,
            floor_mv: 12_000,
            min_interval_ms: 1_000,
            charge_timeout_ms: 5_000,
            heat_capacity_mj: 30_000,
            cooling_mw: 500,
        }
    }
}

/// A configurable value, by its protocol id (`PROTOCOL.md`, "SetParam").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Param {
    /// [`Config::pulse_width_us`].
    PulseWidthUs = 1,
    /// [`Config::nominal_current_ma`].
    NominalCurrentMa = 2,
    /// [`Config::trip_current_ma`].
    TripCurrentMa = 3,
    /// [`Config::supply_mv`].
    SupplyMv = 4,
    /// [`Config::capacitance_uf`].
    CapacitanceUf = 5,
    /// [`Config::floor_mv`].
    FloorMv = 6,
    /// [`Config::min_interval_ms`].
    MinIntervalMs = 7,
    /// [`Config::charge_timeout_ms`].
    ChargeTimeoutMs = 8,
    /// [`Config::heat_capacity_mj`].
    HeatCapacityMj = 9,
    /// [`Config::cooling_mw`].
    CoolingMw = 10,
    /// The ready voltage derived from the others, mV; read-only.
    ReadyMv = 11,
}

impl Param {
    /// Every parameter, in id order.
    pub const ALL: [Param; 11] = [
        Param::PulseWidthUs,
        Param::NominalCurrentMa,
        Param::TripCurrentMa,
        Param::SupplyMv,
        Param::CapacitanceUf,
        Param::FloorMv,
        Param::MinIntervalMs,
        Param::ChargeTimeoutMs,
        Param::HeatCapacityMj,
        Param::CoolingMw,
        Param::ReadyMv,
    ];

    /// The parameter of a protocol id.
    pub fn from_u8(id: u8) -> Option<Self> {
        Self::ALL.iter().copied().find(|p| *p as u8 == id)
    }

    /// The range a value must lie in (ours: wide enough for other coils and capacitors, narrow
    /// enough that a typo cannot ask for a 1 s pulse or a 1 kA trip).
    pub const fn range(self) -> (u32, u32) {
        match self {
            Param::PulseWidthUs => (100, 20_000),
            Param::NominalCurrentMa => (1_000, 150_000),
            Param::TripCurrentMa => (1_000, 200_000),
            Param::SupplyMv => (5_000, 30_000),
            Param::CapacitanceUf => (1_000, 1_000_000),
            Param::FloorMv => (1_000, 30_000),
            Param::MinIntervalMs => (0, 60_000),
            Param::ChargeTimeoutMs => (10, 600_000),
            Param::HeatCapacityMj => (100, 1_000_000),
            Param::CoolingMw => (1, 100_000),
            Param::ReadyMv => (0, 0),
        }
    }
}

/// Why a configuration is refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ConfigError {
    /// A value outside [`Param::range`].
    OutOfRange(Param),
    /// The parameter cannot be written ([`Param::ReadyMv`] is derived).
    ReadOnly(Param),
    /// The over-current trip is not above the nominal current.
    TripNotAboveNominal,
    /// The floor voltage is not below the supply.
    FloorNotBelowSupply,
    /// The ready voltage lies above 97 % of the supply: an RC charger would take more than 3.5
    /// time constants to reach it (ours), or never.
    ReadyUnreachable,
    /// The duty limit does not allow even one pulse.
    HeatBelowOnePulse,
}

impl ConfigError {
    /// The parameter the error is about, for the protocol's refusal detail byte (0 for the
    /// relations between parameters).
    pub const fn param_id(self) -> u8 {
        match self {
            Self::OutOfRange(p) | Self::ReadOnly(p) => p as u8,
            Self::TripNotAboveNominal => Param::TripCurrentMa as u8,
            Self::FloorNotBelowSupply => Param::FloorMv as u8,
            Self::ReadyUnreachable => Param::ReadyMv as u8,
            Self::HeatBelowOnePulse => Param::HeatCapacityMj as u8,
        }
    }
}

impl Config {
    /// The value of `param`.
    pub fn get(&self, param: Param) -> u32 {
        match param {
            Param::PulseWidthUs => self.pulse_width_us,
            Param::NominalCurrentMa => self.nominal_current_ma,
            Param::TripCurrentMa => self.trip_current_ma,
            Param::SupplyMv => self.supply_mv,
            Param::CapacitanceUf => self.capacitance_uf,
            Param::FloorMv => self.floor_mv,
            Param::MinIntervalMs => self.min_interval_ms,
            Param::ChargeTimeoutMs => self.charge_timeout_ms,
            Param::HeatCapacityMj => self.heat_capacity_mj,
            Param::CoolingMw => self.cooling_mw,
            Param::ReadyMv => self.ready_mv(),
        }
    }

    /// A copy with `param` set to `value`, validated as a whole.
    pub fn with(&self, param: Param, value: u32) -> Result<Config, ConfigError> {
        let mut c = *self;
        let field = match param {
            Param::PulseWidthUs => &mut c.pulse_width_us,
            Param::NominalCurrentMa => &mut c.nominal_current_ma,
            Param::TripCurrentMa => &mut c.trip_current_ma,
            Param::SupplyMv => &mut c.supply_mv,
            Param::CapacitanceUf => &mut c.capacitance_uf,
            Param::FloorMv => &mut c.floor_mv,
            Param::MinIntervalMs => &mut c.min_interval_ms,
            Param::ChargeTimeoutMs => &mut c.charge_timeout_ms,
            Param::HeatCapacityMj => &mut c.heat_capacity_mj,
            Param::CoolingMw => &mut c.cooling_mw,
            Param::ReadyMv => return Err(ConfigError::ReadOnly(param)),
        };
        *field = value;
        c.validate()?;
        Ok(c)
    }

    /// Checks every value against its range and the relations between them.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for p in Param::ALL {
            let (lo, hi) = p.range();
            if p != Param::ReadyMv && !(lo..=hi).contains(&self.get(p)) {
                return Err(ConfigError::OutOfRange(p));
            }
        }
        if self.trip_current_ma <= self.nominal_current_ma {
            return Err(ConfigError::TripNotAboveNominal);
        }
        if self.floor_mv >= self.supply_mv {
            return Err(ConfigError::FloorNotBelowSupply);
        }
        if u64::from(self.ready_mv()) * 100 > u64::from(self.supply_mv) * 97 {
            return Err(ConfigError::ReadyUnreachable);
        }
        if u64::from(self.heat_capacity_mj) * 1_000 < self.pulse_energy_uj() {
            return Err(ConfigError::HeatBelowOnePulse);
        }
        Ok(())
    }

    /// The energy a pulse takes, µJ: V_supply · I_nominal · t_pulse (mV · mA · µs = 10⁻¹² J).
    pub fn pulse_energy_uj(&self) -> u64 {
        u64::from(self.supply_mv)
            * u64::from(self.nominal_current_ma)
            * u64::from(self.pulse_width_us)
            / 1_000_000
    }

    /// The capacitor voltage below which a pulse is refused, mV: √(V_floor² + 2 E_pulse / C).
    pub fn ready_mv(&self) -> u32 {
        // ½ C V² in µJ is ½ · C[µF] · V[mV]² · 10⁻⁶, so V[mV]² = 2 · E[µJ] · 10⁶ / C[µF].
        let headroom =
            2 * self.pulse_energy_uj() * 1_000_000 / u64::from(self.capacitance_uf.max(1));
        let v2 = u64::from(self.floor_mv) * u64::from(self.floor_mv) + headroom;
        u32::try_from(v2.isqrt()).unwrap_or(u32::MAX)
    }

    /// The energy a capacitor of this capacitance gives up from `from_mv` to `to_mv`, µJ:
    /// ½ C (V₀² − V₁²); zero when it gained charge.
    pub fn capacitor_energy_uj(&self, from_mv: u32, to_mv: u32) -> u64 {
        let (a, b) = (u64::from(from_mv), u64::from(to_mv));
        (a * a).saturating_sub(b * b) * u64::from(self.capacitance_uf) / 2_000_000
    }

    /// [`Config::min_interval_ms`] in µs.
    pub fn min_interval_us(&self) -> u64 {
        u64::from(self.min_interval_ms) * 1_000
    }

    /// [`Config::charge_timeout_ms`] in µs.
    pub fn charge_timeout_us(&self) -> u64 {
        u64::from(self.charge_timeout_ms) * 1_000
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_match_the_reference_pulse() {
        let c = Config::default();
        assert_eq!(c.validate(), Ok(()));
        // 15 V · 80 A · 2.5 ms = 3 J = 0.83 mWh, the reference's "about 0.8 mWh per switch".
        assert_eq!(c.pulse_energy_uj(), 3_000_000);
        assert_eq!(c.ready_mv(), 14_282);
        // A full 15 V capacitor of 100 mF holds 11.25 J.
        assert_eq!(c.capacitor_energy_uj(15_000, 0), 11_250_000);
        assert_eq!(c.capacitor_energy_uj(0, 15_000), 0);
    }

    #[test]
    fn every_parameter_reads_back_what_was_written() {
        let c = Config::default();
        for p in Param::ALL {
            assert_eq!(Param::from_u8(p as u8), Some(p));
            if p == Param::ReadyMv {
                assert_eq!(c.with(p, 1), Err(ConfigError::ReadOnly(p)));
                continue;
            }
            let v = c.get(p);
            assert_eq!(c.with(p, v).map(|n| n.get(p)), Ok(v), "{p:?}");
        }
        assert_eq!(Param::from_u8(0), None);
        assert_eq!(Param::from_u8(12), None);
    }

    #[test]
    fn validation_names_what_is_wrong() {
        let c = Config::default();
        assert_eq!(
            c.with(Param::PulseWidthUs, 50),
            Err(ConfigError::OutOfRange(Param::PulseWidthUs))
        );
        assert_eq!(
            c.with(Param::TripCurrentMa, 80_000),
            Err(ConfigError::TripNotAboveNominal)
        );
        assert_eq!(
            c.with(Param::FloorMv, 15_000),
            Err(ConfigError::FloorNotBelowSupply)
        );
        // A 5 ms pulse needs 6 J: √(12² + 2·6/0.1) = 16.2 V, above the 15 V supply.
        assert_eq!(
            c.with(Param::PulseWidthUs, 5_000),
            Err(ConfigError::ReadyUnreachable)
        );
        assert_eq!(
            c.with(Param::HeatCapacityMj, 2_000),
            Err(ConfigError::HeatBelowOnePulse)
        );
        assert_eq!(ConfigError::TripNotAboveNominal.param_id(), 3);
    }
}
