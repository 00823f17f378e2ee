//! Firmware of the EPM pulse-driver board of the MAV gripper (the reference's aerial-picking
//! paper, §III-A and §V-A).
//!
//! The gripper's electro-permanent magnet switches when a short current pulse through the coil
//! around its Alnico magnet flips the Alnico's polarisation: one polarity magnetizes (the
//! gripper holds), the other demagnetizes (it releases). The reference switches "using the MAV's
//! onboard 15 V batteries, a short 2.5 ms current pulse of 80 A ... resulting in consumption of
//! 0.8 mWh per switch". This board fires that pulse through an H-bridge from a capacitor bank
//! that a charger fills from the 15 V supply, and guards it:
//!
//! - [`config`]: pulse width, currents, capacitance and the thresholds, with validation; the
//!   ready voltage from the energy the pulse needs, E = ½CV²;
//! - [`driver`]: the state machine ([`PulseDriver`]): magnet state (on, off, unknown after
//!   power-up), the interlocks (charge, minimum interval, duty), pulse timing, energy
//!   accounting, latched faults;
//! - [`thermal`]: the coil-heating integrator behind the duty limit;
//! - [`message`] and [`frame`]: the command and telemetry protocol (messages of at most 8 bytes,
//!   so that each fits one CAN frame; on the UART framed with COBS and a CRC-16), documented in
//!   `PROTOCOL.md`;
//! - [`board`]: the main loop's step ([`Firmware`]): bytes in, commands to the driver, replies
//!   out;
//! - [`io`]: the peripherals as small traits (H-bridge, capacitor ADC, charger, clock, byte
//!   link), so the same code runs on the host in tests, inside `sim_hal` against a simulated
//!   power stage, and on the Cortex-M board.
//!
//! `no_std`, no allocation, no panics on anything that arrives over the link. Units in names:
//! `_us` microseconds, `_mv` millivolts, `_ma` milliamperes, `_uj` microjoules.
#![no_std]
#![warn(missing_docs)]

pub mod board;
pub mod config;
pub mod driver;
pub mod faults;
pub mod frame;
pub mod io;
pub mod message;
pub mod thermal;

pub use board::Firmware;
pub use config::{Config, ConfigError, Param};
pub use driver::{MagnetState, PulseDriver, PulseOutcome, PulseRecord, Refused, ResetCause};
pub use faults::Faults;
pub use frame::{FrameDecoder, FrameError};
pub use io::{ByteLink, CapacitorAdc, Charger, Clock, HBridge, LinkError, Polarity, PowerStage};
pub use message::{Command, MessageError, Refusal, Reply};

/// Time on the board: microseconds since power-up.
pub type Micros = u64;
