//! SocketCAN, non-blocking, behind the `embedded-can` traits (`hal::can::CanBus`).

use socketcan::{CanSocket, Socket};

/// Why a CAN interface could not be opened.
#[derive(Debug, thiserror::Error)]
#[error("CAN interface {interface}: {reason}")]
pub struct CanOpenError {
    /// The interface name (for example `can0`).
    pub interface: String,
    /// The operating system's reason.
    pub reason: String,
}

/// Opens `interface` as a non-blocking raw CAN socket; it implements `embedded_can::nb::Can`.
pub fn open(interface: &str) -> Result<CanSocket, CanOpenError> {
    let err = |e: std::io::Error| CanOpenError {
        interface: interface.to_string(),
        reason: e.to_string(),
    };
    let socket = CanSocket::open(interface).map_err(err)?;
    socket.set_nonblocking(true).map_err(err)?;
    Ok(socket)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn assert_is_hal_bus<T: hal::can::CanBus>() {}

    #[test]
    fn socketcan_is_a_hal_bus_and_missing_interface_is_an_error() {
        assert_is_hal_bus::<CanSocket>();
        let e = open("nosuchcan7").expect_err("interface cannot exist");
        assert!(e.to_string().contains("nosuchcan7"), "{e}");
    }
}
