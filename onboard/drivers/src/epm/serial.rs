//! A serial port in raw mode, non-blocking, through termios: the EPM board's UART.
//!
//! Plain `libc` termios rather than the `serialport` crate: the driver needs to open one
//! device node, set raw 8N1 at one rate and read and write without blocking, which is a few
//! calls; `serialport` adds port enumeration through libudev (a C library to build against on
//! Linux) that nothing here uses. Reads and writes are `O_NONBLOCK` system calls that return at
//! once (`EAGAIN` is "nothing now"), so they are safe inside the control cycle: no thread, no
//! handoff, no allocation.

use std::ffi::CString;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};

use epm_firmware::{ByteLink, LinkError};

/// Why a serial port could not be opened.
#[derive(Debug, thiserror::Error)]
#[error("serial port {path}: {reason}")]
pub struct SerialError {
    /// The device node.
    pub path: String,
    /// What failed.
    pub reason: String,
}

/// A serial port opened raw and non-blocking.
#[derive(Debug)]
pub struct SerialPort {
    fd: OwnedFd,
    path: String,
}

fn speed(baud: u32) -> Option<libc::speed_t> {
    Some(match baud {
        9_600 => libc::B9600,
        19_200 => libc::B19200,
        38_400 => libc::B38400,
        57_600 => libc::B57600,
        115_200 => libc::B115200,
        230_400 => libc::B230400,
        460_800 => libc::B460800,
        921_600 => libc::B921600,
        1_000_000 => libc::B1000000,
        _ => return None,
    })
}

impl SerialPort {
    /// Opens `path` at `baud`, 8N1, raw (no echo, no line discipline, no flow control), and
    /// drops whatever was waiting in its buffers.
    pub fn open(path: &str, baud: u32) -> Result<Self, SerialError> {
        let err = |reason: String| SerialError {
            path: path.to_string(),
            reason,
        };
        let os = || std::io::Error::last_os_error().to_string();
        let speed = speed(baud).ok_or_else(|| err(format!("unsupported rate {baud} baud")))?;
        let c_path = CString::new(path).map_err(|_| err("path holds a NUL byte".into()))?;
        let flags = libc::O_RDWR | libc::O_NOCTTY | libc::O_NONBLOCK | libc::O_CLOEXEC;
        // SAFETY: `c_path` is a valid C string; `open` has no other preconditions.
        let raw = unsafe { libc::open(c_path.as_ptr(), flags) };
        if raw < 0 {
            return Err(err(os()));
        }
        // SAFETY: `raw` is an open descriptor that nothing else owns.
        let fd = unsafe { OwnedFd::from_raw_fd(raw) };
        // SAFETY: termios is plain data; `tcgetattr` fills it for the open descriptor.
        let mut t: libc::termios = unsafe { std::mem::zeroed() };
        // SAFETY: as above; every call gets the open descriptor and a valid termios.
        unsafe {
            if libc::tcgetattr(fd.as_raw_fd(), &mut t) != 0 {
                return Err(err(format!("not a terminal: {}", os())));
            }
            libc::cfmakeraw(&mut t);
            t.c_cflag |= libc::CLOCAL | libc::CREAD;
            t.c_cflag &= !(libc::CRTSCTS | libc::CSTOPB | libc::PARENB);
            // Reads return what is there at once, even nothing.
            t.c_cc[libc::VMIN] = 0;
            t.c_cc[libc::VTIME] = 0;
            if libc::cfsetispeed(&mut t, speed) != 0 || libc::cfsetospeed(&mut t, speed) != 0 {
                return Err(err(format!("rate {baud}: {}", os())));
            }
            if libc::tcsetattr(fd.as_raw_fd(), libc::TCSANOW, &t) != 0 {
                return Err(err(format!("tcsetattr: {}", os())));
            }
            libc::tcflush(fd.as_raw_fd(), libc::TCIOFLUSH);
        }
        Ok(Self {
            fd,
            path: path.to_string(),
        })
    }

    /// The device node.
    pub fn path(&self) -> &str {
        &self.path
    }
}

/// `EAGAIN` is "nothing now"; a vanished device (`EIO`, `ENXIO`, `ENODEV`, `EBADF`) is
/// disconnected; anything else is another failure.
fn io_result(n: isize) -> Result<usize, LinkError> {
    if n >= 0 {
        return Ok(n as usize);
    }
    match std::io::Error::last_os_error().raw_os_error() {
        Some(libc::EAGAIN | libc::EINTR) => Ok(0),
        Some(libc::EIO | libc::ENXIO | libc::ENODEV | libc::EBADF) => Err(LinkError::Disconnected),
        _ => Err(LinkError::Other),
    }
}

impl ByteLink for SerialPort {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, LinkError> {
        // SAFETY: `buf` is valid for `buf.len()` bytes; the descriptor is open.
        let n = unsafe { libc::read(self.fd.as_raw_fd(), buf.as_mut_ptr().cast(), buf.len()) };
        io_result(n)
    }

    fn write(&mut self, bytes: &[u8]) -> Result<usize, LinkError> {
        // SAFETY: `bytes` is valid for `bytes.len()` bytes; the descriptor is open.
        let n = unsafe { libc::write(self.fd.as_raw_fd(), bytes.as_ptr().cast(), bytes.len()) };
        io_result(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_device_and_odd_rates_are_errors_that_name_the_port() {
        let e = SerialPort::open("/dev/nosuchtty7", 115_200).expect_err("no such device");
        assert!(e.to_string().contains("/dev/nosuchtty7"), "{e}");
        let e = SerialPort::open("/dev/null", 12_345).expect_err("rate");
        assert!(e.to_string().contains("12345"), "{e}");
        let e = SerialPort::open("/dev/null", 115_200).expect_err("not a tty");
        assert!(e.to_string().contains("not a terminal"), "{e}");
    }
}
