//! The Optoforce 3-axis force sensor on CAN (the wrist sensor of §1.3.2), written once for the
//! real sensor and the simulated one: the frame layout comes from the robot file
//! (`hal::force_frame`, a hardware description the settings read), whose
//! [`FrameLayout::decode`] and [`FrameLayout::encode`] are the only code that touches the bytes, and [`driver::Optoforce`] is the `hal::force::ForceSensor` on any
//! `hal::can::CanBus` (SocketCAN or the simulated bus): tare, stale and fault detection, counter
//! gaps, allocation-free.
//!
//! A frame carries a sample counter, a status and Fx, Fy, Fz as signed counts; the calibration
//! sheet gives each axis's sensitivity in counts per newton.
#![no_std]
#![warn(missing_docs)]

pub mod driver;

pub use driver::{Optoforce, OptoforceConfig};
pub use hal::force_frame::{Endian, FieldSpec, FrameLayout, LayoutError, Sample};
