//! The pulse driver's state machine: magnet state, interlocks, pulse timing, energy, faults.
//!
//! [`PulseDriver::poll`] runs every pass of the main loop: it ends a pulse when its width has
//! passed, trips on over-current, a bridge fault or a stalled loop, cools the coil-heating
//! integrator, and runs the charger. The commands ([`PulseDriver::pulse`] and the others) either
//! act at once or are refused with a [`Refused`] that says why, in this order:
//!
//! 1. a pulse is in progress ([`Refusal::Busy`]);
//! 2. a fault is latched ([`Refusal::Faulted`]);
//! 3. the capacitor is below the ready voltage ([`Refusal::NotCharged`], see [`crate::config`]);
//! 4. the minimum interval since the last pulse has not passed ([`Refusal::TooSoon`]);
//! 5. the pulse's energy would not fit under the duty limit ([`Refusal::Duty`]).
//!
//! Faults latch: a latched fault ends any pulse at once (bridge off), turns the charger off and
//! drops the host's charge request, and stays until [`PulseDriver::clear_faults`], which is
//! refused while its cause is still present. After a fault the host enables charging again
//! explicitly. The magnet's state is `Unknown` after power-up and after any pulse that did not
//! end normally; only a completed pulse whose peak current reached half the nominal current
//! (ours: below that, the coil or the capacitor is not what the configuration says) sets it.

use crate::Micros;
use crate::config::{Config, ConfigError, Param};
use crate::faults::Faults;
use crate::io::{Polarity, PowerStage};
use crate::message::Refusal;
use crate::thermal::Heat;

/// How far past its width a pulse may run before the loop counts as stalled, µs (ours: 20 % of
/// the default width; a loop that late lets the coil take more energy than it was sized for).
pub const STALL_MARGIN_US: u64 = 500;

/// The magnet's state as the board knows it (the protocol's byte values).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[repr(u8)]
pub enum MagnetState {
    /// Not known: after power-up, or after a pulse that did not end normally.
    #[default]
    Unknown = 0,
    /// Magnetized: the gripper holds.
    On = 1,
    /// Demagnetized: the gripper releases.
    Off = 2,
}

impl MagnetState {
    /// The state of a protocol byte.
    pub const fn from_u8(v: u8) -> Option<Self> {
        match v {
            0 => Some(Self::Unknown),
            1 => Some(Self::On),
            2 => Some(Self::Off),
            _ => None,
        }
    }
}

/// What started the firmware.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ResetCause {
    /// Power-up or a requested reset.
    PowerOn,
    /// The hardware watchdog: latched as [`Faults::WATCHDOG`].
    Watchdog,
}

/// How a pulse ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PulseOutcome {
    /// No pulse since power-up.
    #[default]
    None,
    /// Its width passed.
    Completed,
    /// Cut short by a fault (the fault bits say which).
    Aborted,
}

/// The last pulse.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PulseRecord {
    /// Which way it drove the coil (`None` before the first pulse).
    pub polarity: Option<Polarity>,
    /// When the bridge turned on, µs.
    pub start_us: Micros,
    /// How long the bridge was on, µs.
    pub width_us: u64,
    /// Peak coil current seen, mA.
    pub peak_ma: u32,
    /// Energy the capacitor gave up, µJ: ½C(V_before² − V_after²).
    pub energy_uj: u64,
    /// How it ended.
    pub outcome: PulseOutcome,
}

/// A refusal and its detail byte (see [`Refusal`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Refused {
    /// Why.
    pub reason: Refusal,
    /// More about why.
    pub detail: u8,
}

const fn refused(reason: Refusal, detail: u8) -> Refused {
    Refused { reason, detail }
}

fn sat_u8(v: u64) -> u8 {
    u8::try_from(v).unwrap_or(u8::MAX)
}

#[derive(Debug, Clone, Copy)]
struct Active {
    polarity: Polarity,
    start_us: Micros,
    v_before_mv: u32,
    peak_ma: u32,
}

/// The pulse driver: owns the power stage and everything the board knows.
#[derive(Debug)]
pub struct PulseDriver<P> {
    power: P,
    config: Config,
    ready_mv: u32,
    magnet: MagnetState,
    active: Option<Active>,
    faults: Faults,
    charge_requested: bool,
    charging_since_us: Option<Micros>,
    last_end_us: Option<Micros>,
    heat: Heat,
    energy_uj: u64,
    pulses: u32,
    last: PulseRecord,
    last_refusal: Option<Refusal>,
    capacitor_mv: u32,
}

impl<P: PowerStage> PulseDriver<P> {
    /// A driver that starts with the bridge off, the charger off and the magnet unknown.
    /// `config` must be valid ([`Config::validate`]); an invalid one is replaced by the default.
    pub fn new(config: Config, mut power: P, reset: ResetCause) -> Self {
        power.off();
        power.set_enabled(false);
        let config = if config.validate().is_ok() {
            config
        } else {
            Config::default()
        };
        let capacitor_mv = power.capacitor_mv();
        let mut faults = Faults::NONE;
        if reset == ResetCause::Watchdog {
            faults.insert(Faults::WATCHDOG);
        }
        Self {
            power,
            ready_mv: config.ready_mv(),
            config,
            magnet: MagnetState::Unknown,
            active: None,
            faults,
            charge_requested: false,
            charging_since_us: None,
            last_end_us: None,
            heat: Heat::default(),
            energy_uj: 0,
            pulses: 0,
            last: PulseRecord::default(),
            last_refusal: None,
            capacitor_mv,
        }
    }

    /// One pass of the main loop at `now`: pulse timing, fault trips, cooling, the charger.
    pub fn poll(&mut self, now: Micros) {
        self.heat.cool(now, self.config.cooling_mw);
        self.capacitor_mv = self.power.capacitor_mv();
        if self.power.fault() {
            self.latch(Faults::BRIDGE, now);
        }
        if let Some(mut a) = self.active {
            a.peak_ma = a.peak_ma.max(self.power.coil_current_ma().unsigned_abs());
            self.active = Some(a);
            let elapsed = now.saturating_sub(a.start_us);
            let width = u64::from(self.config.pulse_width_us);
            if a.peak_ma > self.config.trip_current_ma {
                self.latch(Faults::OVER_CURRENT, now);
            } else if elapsed > width + STALL_MARGIN_US {
                self.latch(Faults::WATCHDOG, now);
            } else if elapsed >= width {
                self.end_pulse(now, PulseOutcome::Completed);
            }
        }
        self.run_charger(now);
    }

    /// Fires a pulse in `polarity` at `now`, or says why not.
    pub fn pulse(&mut self, polarity: Polarity, now: Micros) -> Result<(), Refused> {
        self.heat.cool(now, self.config.cooling_mw);
        let r = self.check_pulse(now);
        if let Err(e) = r {
            self.last_refusal = Some(e.reason);
            return Err(e);
        }
        // The charger stays off while the bridge is on: it must not feed the coil.
        self.power.set_enabled(false);
        self.capacitor_mv = self.power.capacitor_mv();
        self.power.drive(polarity);
        self.active = Some(Active {
            polarity,
            start_us: now,
            v_before_mv: self.capacitor_mv,
            peak_ma: 0,
        });
        Ok(())
    }

    fn check_pulse(&mut self, now: Micros) -> Result<(), Refused> {
        if self.active.is_some() {
            return Err(refused(Refusal::Busy, 0));
        }
        if !self.faults.is_empty() {
            return Err(refused(Refusal::Faulted, self.faults.0));
        }
        self.capacitor_mv = self.power.capacitor_mv();
        if self.capacitor_mv < self.ready_mv {
            // Detail: the capacitor voltage in units of 100 mV.
            return Err(refused(
                Refusal::NotCharged,
                sat_u8(u64::from(self.capacitor_mv / 100)),
            ));
        }
        if let Some(end) = self.last_end_us {
            let ready_at = end.saturating_add(self.config.min_interval_us());
            if now < ready_at {
                // Detail: the time still to wait in units of 10 ms, rounded up.
                return Err(refused(
                    Refusal::TooSoon,
                    sat_u8((ready_at - now).div_ceil(10_000)),
                ));
            }
        }
        if self
            .heat
            .would_exceed(self.config.pulse_energy_uj(), self.config.heat_capacity_mj)
        {
            let pct = self.heat.permille(self.config.heat_capacity_mj) / 10;
            return Err(refused(Refusal::Duty, sat_u8(u64::from(pct))));
        }
        Ok(())
    }

    /// Enables or disables charging; enabling is refused while a fault is latched.
    pub fn set_charging(&mut self, on: bool, now: Micros) -> Result<(), Refused> {
        if on && !self.faults.is_empty() {
            self.last_refusal = Some(Refusal::Faulted);
            return Err(refused(Refusal::Faulted, self.faults.0));
        }
        self.charge_requested = on;
        self.run_charger(now);
        Ok(())
    }

    /// Clears every latched fault, unless a cause is still present (the bridge's fault pin, a
    /// coil current above the trip) or a pulse is in progress. Charging stays off until the
    /// host enables it again.
    pub fn clear_faults(&mut self, now: Micros) -> Result<(), Refused> {
        let result = if self.active.is_some() {
            Err(refused(Refusal::Busy, 0))
        } else if self.power.fault() {
            Err(refused(Refusal::Unsafe, Faults::BRIDGE.0))
        } else if self.power.coil_current_ma().unsigned_abs() > self.config.trip_current_ma {
            Err(refused(Refusal::Unsafe, Faults::OVER_CURRENT.0))
        } else {
            self.faults = Faults::NONE;
            self.charging_since_us = None;
            self.run_charger(now);
            Ok(())
        };
        if let Err(e) = result {
            self.last_refusal = Some(e.reason);
        }
        result
    }

    /// Sets parameter `id` to `value` when the whole configuration stays valid.
    pub fn set_param(&mut self, id: u8, value: u32) -> Result<(), Refused> {
        let result = if self.active.is_some() {
            Err(refused(Refusal::Busy, 0))
        } else {
            match Param::from_u8(id).map(|p| self.config.with(p, value)) {
                None | Some(Err(ConfigError::ReadOnly(_))) => Err(refused(Refusal::BadParam, id)),
                Some(Err(e)) => Err(refused(Refusal::BadValue, e.param_id())),
                Some(Ok(c)) => {
                    self.config = c;
                    self.ready_mv = c.ready_mv();
                    Ok(())
                }
            }
        };
        if let Err(e) = result {
            self.last_refusal = Some(e.reason);
        }
        result
    }

    /// The value of parameter `id`.
    pub fn get_param(&self, id: u8) -> Result<u32, Refused> {
        Param::from_u8(id)
            .map(|p| self.config.get(p))
            .ok_or(refused(Refusal::BadParam, id))
    }

    /// Latches `fault`: ends any pulse, turns the charger off and drops the charge request.
    fn latch(&mut self, fault: Faults, now: Micros) {
        self.faults.insert(fault);
        if self.active.is_some() {
            self.end_pulse(now, PulseOutcome::Aborted);
        }
        self.charge_requested = false;
        self.power.set_enabled(false);
    }

    fn end_pulse(&mut self, now: Micros, outcome: PulseOutcome) {
        self.power.off();
        let Some(a) = self.active.take() else {
            return;
        };
        self.capacitor_mv = self.power.capacitor_mv();
        let energy_uj = self
            .config
            .capacitor_energy_uj(a.v_before_mv, self.capacitor_mv);
        self.energy_uj = self.energy_uj.saturating_add(energy_uj);
        self.heat.add_uj(energy_uj);
        self.pulses = self.pulses.wrapping_add(1);
        self.last_end_us = Some(now);
        self.last = PulseRecord {
            polarity: Some(a.polarity),
            start_us: a.start_us,
            width_us: now.saturating_sub(a.start_us),
            peak_ma: a.peak_ma,
            energy_uj,
            outcome,
        };
        let strong = a.peak_ma >= self.config.nominal_current_ma / 2;
        self.magnet = match (outcome, a.polarity) {
            (PulseOutcome::Completed, Polarity::Magnetize) if strong => MagnetState::On,
            (PulseOutcome::Completed, Polarity::Demagnetize) if strong => MagnetState::Off,
            _ => MagnetState::Unknown,
        };
    }

    /// The charger is on when the host asked, no fault is latched and no pulse is on; it must
    /// bring the capacitor to the ready voltage within the charge timeout.
    fn run_charger(&mut self, now: Micros) {
        let on = self.charge_requested && self.faults.is_empty() && self.active.is_none();
        self.power.set_enabled(on);
        if !on || self.capacitor_mv >= self.ready_mv {
            self.charging_since_us = None;
            return;
        }
        let since = *self.charging_since_us.get_or_insert(now);
        if now.saturating_sub(since) > self.config.charge_timeout_us() {
            self.latch(Faults::NOT_CHARGING, now);
            self.charging_since_us = None;
        }
    }

    /// The magnet's state.
    pub fn magnet(&self) -> MagnetState {
        self.magnet
    }

    /// The latched faults.
    pub fn faults(&self) -> Faults {
        self.faults
    }

    /// True while the bridge is on.
    pub fn is_pulsing(&self) -> bool {
        self.active.is_some()
    }

    /// True when the host has asked for charging (and no fault has dropped the request).
    pub fn charge_requested(&self) -> bool {
        self.charge_requested
    }

    /// True when the charger is on now.
    pub fn charger_on(&self) -> bool {
        self.charge_requested && self.faults.is_empty() && self.active.is_none()
    }

    /// True when the capacitor is at or above the ready voltage.
    pub fn is_ready(&self) -> bool {
        self.capacitor_mv >= self.ready_mv
    }

    /// The capacitor voltage at the last poll or command, mV.
    pub fn capacitor_mv(&self) -> u32 {
        self.capacitor_mv
    }

    /// Pulses fired since power-up (completed or cut short).
    pub fn pulse_count(&self) -> u32 {
        self.pulses
    }

    /// Energy of every pulse since power-up, µJ.
    pub fn energy_uj(&self) -> u64 {
        self.energy_uj
    }

    /// The last pulse.
    pub fn last_pulse(&self) -> PulseRecord {
        self.last
    }

    /// The coil heat as thousandths of the duty limit.
    pub fn heat_permille(&self) -> u16 {
        self.heat.permille(self.config.heat_capacity_mj)
    }

    /// The last refusal's reason since power-up.
    pub fn last_refusal(&self) -> Option<Refusal> {
        self.last_refusal
    }

    /// The configuration in force.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The power stage (simulations inspect their model through it).
    pub fn power(&self) -> &P {
        &self.power
    }

    /// The power stage, mutable (simulations inject faults through it).
    pub fn power_mut(&mut self) -> &mut P {
        &mut self.power
    }
}
