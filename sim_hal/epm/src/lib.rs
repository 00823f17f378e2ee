//! The simulated power stage of the EPM pulse-driver board: what the firmware drives and
//! measures, as a small circuit model.
//!
//! - The pulse capacitor C is filled by an RC charger from the supply:
//!   dV/dt = (V_s − V) / (R_c C), solved exactly between events.
//! - While the H-bridge is on, the capacitor drives the coil (resistance R, inductance L) in the
//!   bridge's polarity s = ±1: L di/dt = s V − R i, C dV/dt = −s i.
//! - When the bridge turns off, the coil's current flows on through the bridge's diodes back
//!   into the capacitor until it reaches zero: L di/dt = −sgn(i) (V + 2 V_diode) − R i.
//! - The Alnico flips to the pulse's polarity once the coil current has stayed above the
//!   switching current for the switching time in that direction; the true state is kept apart
//!   from what the firmware believes, so tests compare the two.
//! - The ADC quantises the capacitor voltage to 12 bits over 0-20 V; the current sense reads the
//!   coil current. Faults can be injected: a charger that does not charge, a shorted coil, the
//!   gate driver's fault pin.
//!
//! Numbers: the supply (15 V) and the 80 A peak come from the reference (§V-A: "using the MAV's
//! onboard 15 V batteries, a short 2.5 ms current pulse of 80 A"), so R = 15 V / 80 A; the
//! capacitance matches the firmware's default (`epm_firmware::Config`); the rest is ours and
//! says why at its field. `no_std` and `f32` (the Cortex-M4F's FPU) so that the QEMU board image
//! runs the same model as `sim_hal`.
#![no_std]
#![warn(missing_docs)]

use epm_firmware::{CapacitorAdc, Charger, HBridge, MagnetState, Micros, Polarity};

/// The circuit's values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantParams {
    /// Supply the charger charges towards, V (reference: 15 V).
    pub supply_v: f32,
    /// Pulse capacitance, F (the firmware's default, 100 mF).
    pub capacitance_f: f32,
    /// Charger series resistance, Ω (ours: 5 Ω gives a 0.5 s time constant and 3 A from empty,
    /// a current the MAV's battery does not notice).
    pub charge_resistance_ohm: f32,
    /// Coil and bridge resistance, Ω (reference: 15 V / 80 A = 0.1875 Ω).
    pub coil_resistance_ohm: f32,
    /// Coil inductance, H (ours: 20 µH, so the current rises in L/R ≈ 0.1 ms, short against the
    /// 2.5 ms pulse).
    pub coil_inductance_h: f32,
    /// Forward voltage of one bridge diode, V (ours: a typical MOSFET body diode).
    pub diode_v: f32,
    /// Current that flips the Alnico, A (ours: 60 A, 75 % of the reference's 80 A pulse).
    pub switch_current_a: f32,
    /// How long the current must stay above it, µs (ours: 1 ms).
    pub switch_time_us: u32,
    /// ADC full scale, V, and resolution, bits (ours: 12 bits over 0-20 V, 4.9 mV).
    pub adc_full_scale_v: f32,
    /// ADC resolution, bits.
    pub adc_bits: u32,
}

impl Default for PlantParams {
    fn default() -> Self {
        Self {
            supply_v: 15.0,
            capacitance_f: 0.1,
            charge_resistance_ohm: 5.0,
            coil_resistance_ohm: 15.0 / 80.0,
            coil_inductance_h: 20e-6,
            diode_v: 0.7,
            switch_current_a: 60.0,
            switch_time_us: 1_000,
            adc_full_scale_v: 20.0,
            adc_bits: 12,
        }
    }
}

/// Faults the simulation can inject.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PlantFaults {
    /// The charger gives no current.
    pub charger_dead: bool,
    /// The coil is shorted: a tenth of its resistance.
    pub coil_shorted: bool,
    /// The gate driver asserts its fault pin.
    pub bridge_fault_pin: bool,
}

/// The true state and history of the power stage, for tests and mission metrics.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlantTruth {
    /// The Alnico's actual state.
    pub magnet: MagnetState,
    /// When the bridge last turned on, µs.
    pub last_on_us: Micros,
    /// How long it stayed on, µs (0 while on).
    pub last_width_us: Micros,
    /// Peak |coil current| of the last pulse, A.
    pub last_peak_a: f32,
    /// Bridge-on events since the start.
    pub pulses: u32,
}

/// The simulated power stage: implements the firmware's H-bridge, ADC and charger traits.
#[derive(Debug, Clone)]
pub struct SimPowerStage {
    params: PlantParams,
    /// Injected faults.
    pub faults: PlantFaults,
    now_us: Micros,
    v: f32,
    i: f32,
    bridge: Option<Polarity>,
    charger_on: bool,
    above_switch_us: f32,
    truth: PlantTruth,
}

/// The integration step while current flows, s (ours: 1 µs, a hundredth of the coil's shortest
/// time constant L/R = 107 µs and of the 2.5 ms pulse's 1/2500, so explicit Euler steps are
/// accurate; cheap enough for the QEMU image to run in step with its clock).
const FINE_STEP_S: f32 = 1e-6;

impl SimPowerStage {
    /// A power stage at time 0 with the capacitor at `v0` volts and the Alnico in `magnet`.
    pub fn new(params: PlantParams, v0: f32, magnet: MagnetState) -> Self {
        Self {
            params,
            faults: PlantFaults::default(),
            now_us: 0,
            v: v0,
            i: 0.0,
            bridge: None,
            charger_on: false,
            above_switch_us: 0.0,
            truth: PlantTruth {
                magnet,
                ..PlantTruth::default()
            },
        }
    }

    /// Advances the circuit to `now_us` (earlier times are ignored).
    pub fn advance_to(&mut self, now_us: Micros) {
        while self.now_us < now_us {
            if self.bridge.is_none() && self.i == 0.0 {
                self.charge_for(now_us - self.now_us);
                self.now_us = now_us;
                return;
            }
            // Current flows: Euler steps of one microsecond.
            self.fine_step(FINE_STEP_S);
            self.now_us += 1;
        }
    }

    fn charge_for(&mut self, dt_us: Micros) {
        if !self.charger_on || self.faults.charger_dead {
            return;
        }
        let p = &self.params;
        let tau_s = p.charge_resistance_ohm * p.capacitance_f;
        let dt_s = dt_us as f32 * 1e-6;
        self.v = p.supply_v - (p.supply_v - self.v) * libm::expf(-dt_s / tau_s);
    }

    fn fine_step(&mut self, dt: f32) {
        let p = self.params;
        let r = if self.faults.coil_shorted {
            p.coil_resistance_ohm / 10.0
        } else {
            p.coil_resistance_ohm
        };
        let (di, dv) = match self.bridge {
            Some(pol) => {
                let s = sign(pol);
                (
                    (s * self.v - r * self.i) / p.coil_inductance_h,
                    -s * self.i / p.capacitance_f,
                )
            }
            None => {
                let back = -self.i.signum() * (self.v + 2.0 * p.diode_v);
                (
                    (back - r * self.i) / p.coil_inductance_h,
                    self.i.abs() / p.capacitance_f,
                )
            }
        };
        let before = self.i;
        self.i += di * dt;
        self.v = (self.v + dv * dt).max(0.0);
        if self.bridge.is_none() && (before.signum() != self.i.signum() || self.i == 0.0) {
            // The diodes stop conducting when the current reaches zero.
            self.i = 0.0;
        }
        if self.charger_on && !self.faults.charger_dead {
            self.v += (p.supply_v - self.v) / (p.charge_resistance_ohm * p.capacitance_f) * dt;
        }
        self.truth.last_peak_a = self.truth.last_peak_a.max(self.i.abs());
        if let Some(pol) = self.bridge {
            if sign(pol) * self.i >= p.switch_current_a {
                self.above_switch_us += dt * 1e6;
            }
            if self.above_switch_us >= p.switch_time_us as f32 {
                self.truth.magnet = match pol {
                    Polarity::Magnetize => MagnetState::On,
                    Polarity::Demagnetize => MagnetState::Off,
                };
            }
        }
    }

    /// The capacitor voltage, V (exact, not quantised).
    pub fn capacitor_v(&self) -> f32 {
        self.v
    }

    /// The coil current, A.
    pub fn coil_current_a(&self) -> f32 {
        self.i
    }

    /// True while the bridge is on.
    pub fn bridge_on(&self) -> bool {
        self.bridge.is_some()
    }

    /// True while the charger is enabled.
    pub fn charger_on(&self) -> bool {
        self.charger_on
    }

    /// The true state and the last pulse's measurements.
    pub fn truth(&self) -> PlantTruth {
        self.truth
    }

    /// The model time, µs.
    pub fn now_us(&self) -> Micros {
        self.now_us
    }

    /// The circuit's values.
    pub fn params(&self) -> &PlantParams {
        &self.params
    }
}

fn sign(p: Polarity) -> f32 {
    match p {
        Polarity::Magnetize => 1.0,
        Polarity::Demagnetize => -1.0,
    }
}

impl HBridge for SimPowerStage {
    fn drive(&mut self, polarity: Polarity) {
        if self.bridge.is_none() {
            self.truth.last_on_us = self.now_us;
            self.truth.last_width_us = 0;
            self.truth.last_peak_a = 0.0;
            self.truth.pulses += 1;
        }
        self.above_switch_us = 0.0;
        self.bridge = Some(polarity);
    }

    fn off(&mut self) {
        if self.bridge.take().is_some() {
            self.truth.last_width_us = self.now_us - self.truth.last_on_us;
        }
    }

    fn coil_current_ma(&mut self) -> i32 {
        (self.i * 1_000.0) as i32
    }

    fn fault(&mut self) -> bool {
        self.faults.bridge_fault_pin
    }
}

impl CapacitorAdc for SimPowerStage {
    fn capacitor_mv(&mut self) -> u32 {
        let p = &self.params;
        let codes = ((1u32 << p.adc_bits) - 1) as f32;
        let code = libm::roundf(self.v.clamp(0.0, p.adc_full_scale_v) / p.adc_full_scale_v * codes);
        libm::roundf(code / codes * p.adc_full_scale_v * 1_000.0) as u32
    }
}

impl Charger for SimPowerStage {
    fn set_enabled(&mut self, on: bool) {
        self.charger_on = on;
    }
}

#[cfg(test)]
mod tests;
