//! SocketCAN behind `hal::can::CanBus`: raw classic frames, receive filters, error frames
//! decoded into `CanFault`s ([`error_frame`]), the controller state they report, and bus-off
//! restart through netlink. A `hal::Device` with the lifecycle: `configure` opens the socket.
//!
//! Frames are read as raw `can_frame`s and error frames decoded by our own pure decoder, so a
//! receive allocates nothing. Restarting an interface after bus-off (netlink `IFLA_CAN_RESTART`,
//! what `ip link set can0 type can restart` does) and setting automatic restart
//! (`restart-ms`) need `CAP_NET_ADMIN`; without it [`SocketCanBus::restart_interface`] says so.
//! Both talk netlink (allocating, blocking): call them from start-up or the safety path's
//! recovery, not every cycle. A vcan interface has no controller: it never goes bus-off and
//! refuses restarts.

pub mod error_frame;

use hal::Nanos;
use hal::can::{BusState, CanController, CanFault, CanFrame};
use socketcan::{CanFilter, CanInterface, CanSocket, ShouldRetry, Socket, SocketOptions};

pub use error_frame::ErrorReport;

/// Why a CAN interface could not be opened or configured.
#[derive(Debug, thiserror::Error)]
#[error("CAN interface {interface}: {reason}")]
pub struct CanOpenError {
    /// The interface name (for example `can0`).
    pub interface: String,
    /// The operating system's reason.
    pub reason: String,
}

/// A receive filter: a frame passes when `id & mask == filter_id & mask` (SocketCAN
/// `can_filter`; the extended-frame flag 0x8000_0000 may be part of both).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Filter {
    /// Identifier to match.
    pub id: u32,
    /// Bits that must match.
    pub mask: u32,
}

const CAN_EFF_FLAG: u32 = 0x8000_0000;
const CAN_RTR_FLAG: u32 = 0x4000_0000;

/// A SocketCAN interface as a `hal` CAN bus.
pub struct SocketCanBus {
    interface: String,
    filters: Vec<Filter>,
    socket: Option<CanSocket>,
    state: BusState,
    last_error: Option<ErrorReport>,
}

impl SocketCanBus {
    /// A bus on `interface` that receives every frame once configured.
    pub fn new(interface: &str) -> Self {
        Self {
            interface: interface.to_string(),
            filters: Vec::new(),
            socket: None,
            state: BusState::ErrorActive,
            last_error: None,
        }
    }

    /// Receives only frames that pass one of `filters` (error frames always pass); applied at
    /// configure, or at once when open.
    pub fn set_filters(&mut self, filters: &[Filter]) -> Result<(), CanOpenError> {
        self.filters = filters.to_vec();
        match &self.socket {
            Some(s) => Self::apply_filters(s, &self.filters).map_err(|e| self.err(e)),
            None => Ok(()),
        }
    }

    fn apply_filters(s: &CanSocket, filters: &[Filter]) -> std::io::Result<()> {
        if filters.is_empty() {
            return s.set_filter_accept_all();
        }
        let f: Vec<CanFilter> = filters
            .iter()
            .map(|f| CanFilter::new(f.id, f.mask))
            .collect();
        s.set_filters(&f)
    }

    fn err(&self, e: impl std::fmt::Display) -> CanOpenError {
        CanOpenError {
            interface: self.interface.clone(),
            reason: e.to_string(),
        }
    }

    /// The interface name.
    pub fn interface(&self) -> &str {
        &self.interface
    }

    /// The last error frame received.
    pub fn last_error(&self) -> Option<ErrorReport> {
        self.last_error
    }

    /// Restarts the interface after bus-off through netlink (needs `CAP_NET_ADMIN`).
    pub fn restart_interface(&self) -> Result<(), CanOpenError> {
        let iface = CanInterface::open(&self.interface).map_err(|e| self.err(e))?;
        iface.restart().map_err(|e| self.privileged(e))
    }

    /// Lets the kernel restart the interface `ms` milliseconds after each bus-off
    /// (`ip link set IFACE type can restart-ms MS`; needs `CAP_NET_ADMIN`; 0 turns it off).
    pub fn set_auto_restart_ms(&self, ms: u32) -> Result<(), CanOpenError> {
        let iface = CanInterface::open(&self.interface).map_err(|e| self.err(e))?;
        iface.set_restart_ms(ms).map_err(|e| self.privileged(e))
    }

    fn privileged(&self, e: socketcan::Error) -> CanOpenError {
        let denied = matches!(&e, socketcan::Error::Nl(nl) if nl.io_kind() == Some(std::io::ErrorKind::PermissionDenied));
        if denied {
            self.err(format!(
                "{e} (needs CAP_NET_ADMIN: run as root or `setcap cap_net_admin+ep`)"
            ))
        } else {
            self.err(e)
        }
    }
}

/// Opens `interface` as a configured, non-blocking bus (error frames on, no filters).
pub fn open(interface: &str) -> Result<SocketCanBus, CanOpenError> {
    let mut bus = SocketCanBus::new(interface);
    hal::Device::configure(&mut bus)?;
    Ok(bus)
}

impl hal::Error for CanOpenError {
    fn kind(&self) -> hal::ErrorKind {
        hal::ErrorKind::Disconnected
    }
}

impl hal::Device for SocketCanBus {
    type Error = CanOpenError;

    /// Opens the raw socket, non-blocking, with every error class and the filters.
    fn configure(&mut self) -> Result<(), CanOpenError> {
        let s = CanSocket::open(&self.interface).map_err(|e| self.err(e))?;
        s.set_nonblocking(true).map_err(|e| self.err(e))?;
        s.set_error_filter_accept_all().map_err(|e| self.err(e))?;
        Self::apply_filters(&s, &self.filters).map_err(|e| self.err(e))?;
        self.socket = Some(s);
        Ok(())
    }

    /// Closes the socket.
    fn deactivate(&mut self, _now: Nanos) -> Result<(), CanOpenError> {
        self.socket = None;
        Ok(())
    }

    /// A bus has no motion of its own to stop: the drives on it have their safe states.
    fn safe_state(&mut self, _now: Nanos) -> Result<(), CanOpenError> {
        Ok(())
    }
}

impl embedded_can::nb::Can for SocketCanBus {
    type Frame = CanFrame;
    type Error = CanFault;

    fn transmit(&mut self, frame: &CanFrame) -> nb::Result<Option<CanFrame>, CanFault> {
        let s = self
            .socket
            .as_ref()
            .ok_or(nb::Error::Other(CanFault::Disconnected))?;
        if self.state == BusState::BusOff {
            return Err(nb::Error::Other(CanFault::BusOff));
        }
        let f: socketcan::CanFrame = frame.to_frame().ok_or(nb::Error::Other(CanFault::Bus(
            hal::can::CanErrorKind::Other,
        )))?;
        match s.write_frame(&f) {
            Ok(()) => Ok(None),
            Err(e) if e.should_retry() || e.raw_os_error() == Some(libc::ENOBUFS) => {
                Err(nb::Error::WouldBlock)
            }
            Err(e) if e.raw_os_error() == Some(libc::ENETDOWN) => {
                Err(nb::Error::Other(CanFault::BusOff))
            }
            Err(_) => Err(nb::Error::Other(CanFault::Disconnected)),
        }
    }

    fn receive(&mut self) -> nb::Result<CanFrame, CanFault> {
        let s = self
            .socket
            .as_ref()
            .ok_or(nb::Error::Other(CanFault::Disconnected))?;
        let raw = match s.read_raw_frame() {
            Ok(f) => f,
            Err(e) if e.should_retry() => return Err(nb::Error::WouldBlock),
            Err(e) if e.raw_os_error() == Some(libc::ENETDOWN) => {
                self.state = BusState::BusOff;
                return Err(nb::Error::Other(CanFault::BusOff));
            }
            Err(_) => return Err(nb::Error::Other(CanFault::Disconnected)),
        };
        if raw.can_id & error_frame::CAN_ERR_FLAG != 0 {
            // Error frames always carry 8 data bytes (CAN_ERR_DLC).
            let r = error_frame::decode(raw.can_id, &raw.data);
            if let Some(st) = r.state {
                self.state = st;
            }
            self.last_error = Some(r);
            return Err(nb::Error::Other(r.fault));
        }
        let extended = raw.can_id & CAN_EFF_FLAG != 0;
        let remote = raw.can_id & CAN_RTR_FLAG != 0;
        let id = raw.can_id & if extended { 0x1FFF_FFFF } else { 0x7FF };
        CanFrame::from_parts(id, extended, remote, raw.can_dlc.min(8), raw.data).ok_or(
            nb::Error::Other(CanFault::Bus(hal::can::CanErrorKind::Form)),
        )
    }
}

impl CanController for SocketCanBus {
    fn bus_state(&self) -> BusState {
        self.state
    }

    /// Restarts the interface through netlink (see [`SocketCanBus::restart_interface`]); the
    /// reason of a refusal is logged.
    fn restart(&mut self) -> Result<(), CanFault> {
        match self.restart_interface() {
            Ok(()) => {
                self.state = BusState::ErrorActive;
                Ok(())
            }
            Err(e) => {
                log::warn!("{e}");
                Err(CanFault::Disconnected)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_is_hal_bus<T: hal::can::CanBus + CanController + hal::Device>() {}

    #[test]
    fn socketcan_is_a_hal_bus_and_missing_interface_is_an_error() {
        assert_is_hal_bus::<SocketCanBus>();
        let e = open("nosuchcan7").err().expect("interface cannot exist");
        assert!(e.to_string().contains("nosuchcan7"), "{e}");
        let mut unopened = SocketCanBus::new("nosuchcan7");
        assert!(matches!(
            embedded_can::nb::Can::receive(&mut unopened),
            Err(nb::Error::Other(CanFault::Disconnected))
        ));
    }
}
