//! One generic error kind that every backend maps its own errors to.

/// What went wrong with a device, in terms generic code can react to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[repr(u8)]
pub enum ErrorKind {
    /// The device or its link is not there (unplugged, interface down, process gone).
    Disconnected = 1,
    /// The device did not answer within its deadline.
    Timeout = 2,
    /// The device answered with bytes that do not decode or values out of their range.
    InvalidData = 3,
    /// The device cannot do what was asked (wrong mode, unsupported command).
    NotSupported = 4,
    /// The device is busy with an earlier request (for example an EPM pulse in progress).
    Busy = 5,
    /// The device reports a fault of its own.
    DeviceFault = 6,
    /// Anything else; the backend's log says more.
    Other = 7,
}

impl ErrorKind {
    /// A short, stable, lower-case name for logs and JSON.
    pub const fn as_str(self) -> &'static str {
        match self {
            Self::Disconnected => "disconnected",
            Self::Timeout => "timeout",
            Self::InvalidData => "invalid_data",
            Self::NotSupported => "not_supported",
            Self::Busy => "busy",
            Self::DeviceFault => "device_fault",
            Self::Other => "other",
        }
    }

    /// The inverse of the `repr(u8)` value, for decoding records and wire messages.
    pub const fn from_u8(v: u8) -> Option<Self> {
        Some(match v {
            1 => Self::Disconnected,
            2 => Self::Timeout,
            3 => Self::InvalidData,
            4 => Self::NotSupported,
            5 => Self::Busy,
            6 => Self::DeviceFault,
            7 => Self::Other,
            _ => return None,
        })
    }
}

impl core::fmt::Display for ErrorKind {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A backend's error type: anything that can say which [`ErrorKind`] it is.
pub trait Error: core::fmt::Debug {
    /// The generic kind of this error.
    fn kind(&self) -> ErrorKind;
}

impl Error for ErrorKind {
    fn kind(&self) -> ErrorKind {
        *self
    }
}
