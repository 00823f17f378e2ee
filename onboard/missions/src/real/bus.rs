//! The CAN bus `onboard run` drives the tracks on, as the robot file chooses it: a SocketCAN
//! interface, or the simulated bus of a world process over iceoryx2 (hardware in the loop).
//! One type for both, so the tracked base is the same code on either.

use drivers::can::SocketCanBus;
use hal::Nanos;
use hal::can::{BusState, CanController, CanFault, CanFrame};
use sim_hal::can::hil::HilCanBus;

/// The bus of `devices.canopen.transport`.
pub enum RealCanBus {
    /// SocketCAN.
    Socket(SocketCanBus),
    /// The simulated bus of another process.
    Hil(HilCanBus),
}

impl embedded_can::nb::Can for RealCanBus {
    type Frame = CanFrame;
    type Error = CanFault;

    fn transmit(&mut self, frame: &CanFrame) -> nb::Result<Option<CanFrame>, CanFault> {
        match self {
            Self::Socket(b) => b.transmit(frame),
            Self::Hil(b) => b.transmit(frame),
        }
    }

    fn receive(&mut self) -> nb::Result<CanFrame, CanFault> {
        match self {
            Self::Socket(b) => b.receive(),
            Self::Hil(b) => b.receive(),
        }
    }
}

impl CanController for RealCanBus {
    fn bus_state(&self) -> BusState {
        match self {
            Self::Socket(b) => b.bus_state(),
            Self::Hil(b) => b.bus_state(),
        }
    }

    fn restart(&mut self) -> Result<(), CanFault> {
        match self {
            Self::Socket(b) => b.restart(),
            Self::Hil(b) => b.restart(),
        }
    }
}

impl hal::Device for RealCanBus {
    type Error = CanFault;

    fn safe_state(&mut self, _now: Nanos) -> Result<(), CanFault> {
        Ok(())
    }
}
