//! The board's peripherals as small traits, one per role (after `embedded-hal`).
//!
//! The pulse driver needs an H-bridge with current sense and a fault pin, an ADC channel on the
//! capacitor, and the charger's enable; the main loop needs a clock and a byte link (the UART, or
//! an in-memory pipe in simulation). A real board composes its three power-stage peripherals with
//! [`Split`]; a simulated power stage implements all three on one model.

use crate::Micros;

/// The direction of the coil current, and so of the Alnico's polarisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Polarity {
    /// The Alnico is polarised with the Neodymium: the assembly holds.
    Magnetize,
    /// The Alnico is polarised against the Neodymium: the flux closes inside, it releases.
    Demagnetize,
}

/// The H-bridge that drives the coil, with its current sense and fault pin.
pub trait HBridge {
    /// Connects the capacitor across the coil in `polarity`.
    fn drive(&mut self, polarity: Polarity);
    /// Disconnects the coil (all switches off; the coil's current decays through the diodes).
    fn off(&mut self);
    /// The coil current, mA; positive in the magnetizing direction.
    fn coil_current_ma(&mut self) -> i32;
    /// True while the gate driver asserts its fault pin (over-temperature, under-voltage,
    /// shoot-through).
    fn fault(&mut self) -> bool;
}

/// The ADC channel that measures the pulse capacitor.
pub trait CapacitorAdc {
    /// The capacitor voltage, mV.
    fn capacitor_mv(&mut self) -> u32;
}

/// The charger that fills the capacitor from the supply.
pub trait Charger {
    /// Switches the charger on or off.
    fn set_enabled(&mut self, on: bool);
}

/// The board's monotonic clock.
pub trait Clock {
    /// Microseconds since power-up.
    fn now_us(&mut self) -> Micros;
}

/// Why a byte link failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkError {
    /// The other end is gone (cable, device node or process).
    Disconnected,
    /// The receiver lost bytes (hardware overrun); the framing recovers at the next delimiter.
    Overrun,
    /// Anything else the backend reports.
    Other,
}

/// A byte stream that never blocks: a UART, a serial port, a pipe.
pub trait ByteLink {
    /// Copies bytes that have arrived into `buf` without waiting; 0 when none have.
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, LinkError>;
    /// Queues bytes for sending without waiting; returns how many were taken.
    fn write(&mut self, bytes: &[u8]) -> Result<usize, LinkError>;
}

impl<L: ByteLink + ?Sized> ByteLink for &mut L {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, LinkError> {
        (**self).read(buf)
    }
    fn write(&mut self, bytes: &[u8]) -> Result<usize, LinkError> {
        (**self).write(bytes)
    }
}

/// The three power-stage roles the pulse driver owns.
pub trait PowerStage: HBridge + CapacitorAdc + Charger {}

impl<T: HBridge + CapacitorAdc + Charger> PowerStage for T {}

/// A power stage made of three separate peripherals, as a real board has them.
#[derive(Debug)]
pub struct Split<B, A, C> {
    /// The H-bridge.
    pub bridge: B,
    /// The capacitor's ADC channel.
    pub adc: A,
    /// The charger's enable.
    pub charger: C,
}

impl<B: HBridge, A, C> HBridge for Split<B, A, C> {
    fn drive(&mut self, polarity: Polarity) {
        self.bridge.drive(polarity);
    }
    fn off(&mut self) {
        self.bridge.off();
    }
    fn coil_current_ma(&mut self) -> i32 {
        self.bridge.coil_current_ma()
    }
    fn fault(&mut self) -> bool {
        self.bridge.fault()
    }
}

impl<B, A: CapacitorAdc, C> CapacitorAdc for Split<B, A, C> {
    fn capacitor_mv(&mut self) -> u32 {
        self.adc.capacitor_mv()
    }
}

impl<B, A, C: Charger> Charger for Split<B, A, C> {
    fn set_enabled(&mut self, on: bool) {
        self.charger.set_enabled(on);
    }
}
