//! Where the reader thread gets each interface's link: nl80211 over generic netlink, or
//! `/proc/net/wireless` with `SIOCGIWAP`; behind [`WifiSource`] so tests can feed fixtures.
//!
//! Both sources first look the interface up (`if_nametoindex`) and check that it is up
//! (`SIOCGIFFLAGS`): a missing or down interface is `ErrorKind::Disconnected`, the kind the `hal`
//! gives to "the device or its link is not there", as is an interface that is up but not
//! associated. An interface that is there but is not a managed wireless one is
//! `ErrorKind::NotSupported`; bytes that do not decode are `ErrorKind::InvalidData`.

use std::ffi::CString;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::time::{Duration, Instant};

use hal::ErrorKind;
use hal::wifi::Bssid;

use super::netlink::{
    self, CTRL_ATTR_FAMILY_NAME, CTRL_CMD_GETFAMILY, GENL_ID_CTRL, NLM_F_DUMP, Progress, ReplyError,
};
use super::nl80211::{self, InterfaceInfo, StationDump};
use super::proc_net::{self, ProcLineError};

/// What one poll of one interface found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Link {
    /// Whether the interface is associated with an AP.
    pub associated: bool,
    /// The AP's BSSID (zero when unknown).
    pub bssid: Bssid,
    /// Signal of the associated AP, dBm; `None` when the driver gives none.
    pub signal_dbm: Option<f32>,
}

/// Why an interface has no reading.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SourceError {
    /// The generic kind the reading fails with.
    pub kind: ErrorKind,
    /// What happened, for the log.
    pub reason: String,
}

impl SourceError {
    /// An error of `kind` because of `reason`.
    pub fn new(kind: ErrorKind, reason: impl Into<String>) -> Self {
        Self {
            kind,
            reason: reason.into(),
        }
    }
}

impl core::fmt::Display for SourceError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{} ({})", self.reason, self.kind)
    }
}

/// A source of per-interface links, polled by the reader thread (never by the control loop, so
/// it may block briefly and allocate).
pub trait WifiSource: Send {
    /// A short name for logs ("nl80211", "proc_net_wireless").
    fn name(&self) -> &'static str;

    /// Called once per sample before the interfaces are polled (a table source reads its file).
    fn begin_sample(&mut self) {}

    /// The link of `interface` now.
    fn poll(&mut self, interface: &str) -> Result<Link, SourceError>;
}

// ---------------------------------------------------------------------------------------------
// The interface itself.

/// The interface's index, when it exists and is up.
pub fn interface_up(interface: &str) -> Result<u32, SourceError> {
    let name = CString::new(interface)
        .map_err(|_| SourceError::new(ErrorKind::Disconnected, "no such interface"))?;
    // SAFETY: `name` is a valid NUL-terminated string for the duration of the call.
    let index = unsafe { libc::if_nametoindex(name.as_ptr()) };
    if index == 0 {
        return Err(SourceError::new(
            ErrorKind::Disconnected,
            "no such interface",
        ));
    }
    let sock =
        dgram_socket().map_err(|e| SourceError::new(ErrorKind::Other, format!("socket: {e}")))?;
    let mut req = ifreq(interface);
    // SAFETY: SIOCGIFFLAGS reads an `ifreq` whose name is set; `req` lives across the call.
    let r = unsafe {
        libc::ioctl(
            sock.as_raw_fd(),
            libc::SIOCGIFFLAGS as libc::Ioctl,
            &mut req,
        )
    };
    if r < 0 {
        let e = std::io::Error::last_os_error();
        return Err(SourceError::new(
            ErrorKind::Disconnected,
            format!("SIOCGIFFLAGS: {e}"),
        ));
    }
    // SAFETY: after a successful SIOCGIFFLAGS the union holds the flags.
    let flags = unsafe { req.ifr_ifru.ifru_flags };
    if flags as libc::c_int & libc::IFF_UP == 0 {
        return Err(SourceError::new(
            ErrorKind::Disconnected,
            "interface is down",
        ));
    }
    Ok(index)
}

fn dgram_socket() -> std::io::Result<OwnedFd> {
    // SAFETY: plain socket(2); the result is checked and owned at once.
    let fd = unsafe { libc::socket(libc::AF_INET, libc::SOCK_DGRAM | libc::SOCK_CLOEXEC, 0) };
    if fd < 0 {
        return Err(std::io::Error::last_os_error());
    }
    // SAFETY: `fd` is a fresh descriptor nobody else owns.
    Ok(unsafe { OwnedFd::from_raw_fd(fd) })
}

fn ifreq(interface: &str) -> libc::ifreq {
    // SAFETY: `ifreq` is plain old data; all zeroes is a valid value.
    let mut req: libc::ifreq = unsafe { core::mem::zeroed() };
    for (d, s) in req
        .ifr_name
        .iter_mut()
        .zip(interface.bytes().take(libc::IFNAMSIZ - 1))
    {
        *d = s as libc::c_char;
    }
    req
}

// ---------------------------------------------------------------------------------------------
// /proc/net/wireless.

/// `SIOCGIWAP` (include/uapi/linux/wireless.h): the associated AP's address.
const SIOCGIWAP: libc::Ioctl = 0x8B15;

/// Whether a `SIOCGIWAP` address means "associated": the kernel and drivers report all zeroes,
/// all ones or 44:44:44:44:44:44 when there is no AP.
pub fn associated_bssid(ap: [u8; 6]) -> Option<Bssid> {
    let none = ap == [0; 6] || ap == [0xff; 6] || ap == [0x44; 6];
    (!none).then_some(Bssid(ap))
}

/// The link of `interface` from the text of `/proc/net/wireless` and the interface's `SIOCGIWAP`
/// answer (`None` when that ioctl failed: then the link counts as associated when its quality is
/// above 0, with an unknown BSSID).
pub fn proc_link(text: &[u8], interface: &str, ap: Option<[u8; 6]>) -> Result<Link, SourceError> {
    let entry = match proc_net::find(text, interface) {
        None => {
            return Err(SourceError::new(
                ErrorKind::NotSupported,
                "not a wireless interface (absent from /proc/net/wireless)",
            ));
        }
        Some(Err(e @ (ProcLineError::NotUtf8 { .. } | ProcLineError::BadField { .. }))) => {
            return Err(SourceError::new(
                ErrorKind::InvalidData,
                format!("/proc/net/wireless {e}"),
            ));
        }
        Some(Ok(e)) => e,
    };
    let (associated, bssid) = match ap {
        Some(ap) => match associated_bssid(ap) {
            Some(b) => (true, b),
            None => (false, Bssid([0; 6])),
        },
        None => (entry.link_quality > 0.0, Bssid([0; 6])),
    };
    Ok(Link {
        associated,
        bssid,
        signal_dbm: entry.level_dbm,
    })
}

/// `/proc/net/wireless` (read once per sample) plus `SIOCGIWAP` per interface.
#[derive(Debug)]
pub struct ProcSource {
    path: std::path::PathBuf,
    text: Vec<u8>,
    read_error: Option<String>,
}

impl ProcSource {
    /// The kernel's table.
    pub fn new() -> Self {
        Self::with_path("/proc/net/wireless")
    }

    /// A table at another path (tests).
    pub fn with_path(path: impl Into<std::path::PathBuf>) -> Self {
        Self {
            path: path.into(),
            text: Vec::with_capacity(4096),
            read_error: None,
        }
    }

    /// Whether the kernel offers the table at all.
    pub fn available() -> bool {
        std::path::Path::new("/proc/net/wireless").exists()
    }
}

impl Default for ProcSource {
    fn default() -> Self {
        Self::new()
    }
}

fn siocgiwap(interface: &str) -> Option<[u8; 6]> {
    let sock = dgram_socket().ok()?;
    // `struct iwreq` is an `ifreq`-sized name plus a 16-byte union whose `ap_addr` is a
    // `struct sockaddr` (u16 family, then the address).
    let mut req = [0u8; 32];
    for (d, s) in req
        .iter_mut()
        .zip(interface.bytes().take(libc::IFNAMSIZ - 1))
    {
        *d = s;
    }
    // SAFETY: SIOCGIWAP writes at most `sizeof(struct iwreq)` (32) bytes into `req`.
    let r = unsafe { libc::ioctl(sock.as_raw_fd(), SIOCGIWAP, req.as_mut_ptr()) };
    if r < 0 {
        return None;
    }
    req[18..24].try_into().ok()
}

impl WifiSource for ProcSource {
    fn name(&self) -> &'static str {
        "proc_net_wireless"
    }

    fn begin_sample(&mut self) {
        self.text.clear();
        self.read_error = match std::fs::File::open(&self.path)
            .and_then(|mut f| std::io::Read::read_to_end(&mut f, &mut self.text))
        {
            Ok(_) => None,
            Err(e) => Some(format!("{}: {e}", self.path.display())),
        };
    }

    fn poll(&mut self, interface: &str) -> Result<Link, SourceError> {
        interface_up(interface)?;
        if let Some(e) = &self.read_error {
            return Err(SourceError::new(ErrorKind::NotSupported, e.clone()));
        }
        proc_link(&self.text, interface, siocgiwap(interface))
    }
}

// ---------------------------------------------------------------------------------------------
// nl80211.

/// The link from a `GET_INTERFACE` answer and a complete station dump.
pub fn nl80211_link(info: &InterfaceInfo, dump: &StationDump) -> Result<Link, SourceError> {
    if !info.is_station() {
        return Err(SourceError::new(
            ErrorKind::NotSupported,
            format!(
                "not a managed interface (nl80211 iftype {})",
                info.iftype.map_or("missing".to_string(), |t| t.to_string())
            ),
        ));
    }
    Ok(match dump.first {
        None => Link {
            associated: false,
            bssid: Bssid([0; 6]),
            signal_dbm: None,
        },
        Some(s) => Link {
            associated: true,
            bssid: s.mac,
            signal_dbm: s.best_signal_dbm().map(f32::from),
        },
    })
}

/// The `SourceError` of a failed nl80211 exchange.
pub fn nl80211_error(what: &str, e: ReplyError) -> SourceError {
    let kind = match e {
        ReplyError::Kernel(libc::ENODEV) | ReplyError::Kernel(libc::EOPNOTSUPP) => {
            ErrorKind::NotSupported
        }
        ReplyError::Kernel(libc::ENETDOWN) | ReplyError::Kernel(libc::ENOLINK) => {
            ErrorKind::Disconnected
        }
        ReplyError::Kernel(libc::EAGAIN) => ErrorKind::Timeout,
        ReplyError::Kernel(_) => ErrorKind::Other,
        ReplyError::Netlink(_) | ReplyError::Unexpected(_) | ReplyError::Overrun => {
            ErrorKind::InvalidData
        }
    };
    let reason = match e {
        ReplyError::Kernel(errno) => format!(
            "nl80211 {what}: {}",
            std::io::Error::from_raw_os_error(errno)
        ),
        e => format!("nl80211 {what}: {e}"),
    };
    SourceError::new(kind, reason)
}

/// How long one reply may take before the poll gives up (the reader thread's bound, not the
/// loop's: the loop never waits on this).
const REPLY_TIMEOUT: Duration = Duration::from_millis(200);
/// Buffers one reply may span at most.
const MAX_REPLY_BUFFERS: usize = 64;
/// How often a missing nl80211 family is looked up again (cfg80211 may load with the adapter).
const FAMILY_RETRY: Duration = Duration::from_secs(5);

/// A generic-netlink socket that asks nl80211.
#[derive(Debug)]
pub struct Nl80211Source {
    fd: Option<OwnedFd>,
    family: Option<u16>,
    last_family_try: Option<Instant>,
    family_error: Option<SourceError>,
    seq: u32,
    req: Vec<u8>,
    buf: Vec<u8>,
}

impl Nl80211Source {
    /// Opens the socket and resolves the family; failures are kept and retried on later polls.
    pub fn new() -> Self {
        let mut s = Self {
            fd: None,
            family: None,
            last_family_try: None,
            family_error: None,
            seq: 1,
            req: Vec::with_capacity(64),
            // Larger than one page: the kernel sizes dump messages to the reader's buffer.
            buf: vec![0; 32 * 1024],
        };
        s.resolve();
        s
    }

    /// Whether the nl80211 family was resolved.
    pub fn available(&self) -> bool {
        self.family.is_some()
    }

    fn open_socket() -> std::io::Result<OwnedFd> {
        // SAFETY: plain socket(2); checked and owned at once.
        let fd = unsafe {
            libc::socket(
                libc::AF_NETLINK,
                libc::SOCK_RAW | libc::SOCK_CLOEXEC,
                libc::NETLINK_GENERIC,
            )
        };
        if fd < 0 {
            return Err(std::io::Error::last_os_error());
        }
        // SAFETY: `fd` is fresh and ours.
        let fd = unsafe { OwnedFd::from_raw_fd(fd) };
        let tv = libc::timeval {
            tv_sec: 0,
            tv_usec: REPLY_TIMEOUT.as_micros() as libc::suseconds_t,
        };
        // SAFETY: SO_RCVTIMEO takes a `timeval` of the given size.
        let r = unsafe {
            libc::setsockopt(
                fd.as_raw_fd(),
                libc::SOL_SOCKET,
                libc::SO_RCVTIMEO,
                (&tv as *const libc::timeval).cast(),
                core::mem::size_of::<libc::timeval>() as libc::socklen_t,
            )
        };
        if r < 0 {
            return Err(std::io::Error::last_os_error());
        }
        // SAFETY: `sockaddr_nl` is plain old data; zero pid lets the kernel assign one.
        let mut addr: libc::sockaddr_nl = unsafe { core::mem::zeroed() };
        addr.nl_family = libc::AF_NETLINK as libc::sa_family_t;
        // SAFETY: bind(2) with a `sockaddr_nl` of its size.
        let r = unsafe {
            libc::bind(
                fd.as_raw_fd(),
                (&addr as *const libc::sockaddr_nl).cast(),
                core::mem::size_of::<libc::sockaddr_nl>() as libc::socklen_t,
            )
        };
        if r < 0 {
            return Err(std::io::Error::last_os_error());
        }
        Ok(fd)
    }

    fn resolve(&mut self) {
        self.last_family_try = Some(Instant::now());
        if self.fd.is_none() {
            match Self::open_socket() {
                Ok(fd) => self.fd = Some(fd),
                Err(e) => {
                    self.family_error = Some(SourceError::new(
                        ErrorKind::NotSupported,
                        format!("generic netlink socket: {e}"),
                    ));
                    return;
                }
            }
        }
        match self.family_id(nl80211::FAMILY_NAME) {
            Ok(Some(id)) => {
                self.family = Some(id);
                self.family_error = None;
            }
            Ok(None) => {
                self.family_error = Some(SourceError::new(
                    ErrorKind::NotSupported,
                    "nl80211 family: no id in the reply",
                ));
            }
            Err(ReplyError::Kernel(libc::ENOENT)) => {
                self.family_error = Some(SourceError::new(
                    ErrorKind::NotSupported,
                    "the kernel has no nl80211 (cfg80211 not loaded)",
                ));
            }
            Err(e) => self.family_error = Some(nl80211_error("family", e)),
        }
    }

    /// Asks the generic-netlink controller for the id of family `name` (NUL-terminated); the
    /// kernel answers `ENOENT` for a family it does not have.
    pub fn family_id(&mut self, name: &[u8]) -> Result<Option<u16>, ReplyError> {
        self.exchange(
            GENL_ID_CTRL,
            0,
            CTRL_CMD_GETFAMILY,
            &[(CTRL_ATTR_FAMILY_NAME, name)],
            |buf, seq, id: &mut Option<u16>| {
                let found = netlink::parse_family_reply(buf, seq)?;
                *id = found;
                Ok(if found.is_some() {
                    Progress::Done
                } else {
                    Progress::More
                })
            },
        )
    }

    /// Sends one request and reads its reply into `acc` with `parse` until it is complete.
    fn exchange<T: Default>(
        &mut self,
        family: u16,
        flags: u16,
        cmd: u8,
        attrs: &[(u16, &[u8])],
        mut parse: impl FnMut(&[u8], u32, &mut T) -> Result<Progress, ReplyError>,
    ) -> Result<T, ReplyError> {
        let Some(fd) = &self.fd else {
            return Err(ReplyError::Kernel(libc::EBADF));
        };
        self.seq = self.seq.wrapping_add(1).max(1);
        let seq = self.seq;
        netlink::build_request(&mut self.req, family, flags, seq, cmd, 1, attrs);
        // SAFETY: `req` is a valid buffer of the given length.
        let n = unsafe { libc::send(fd.as_raw_fd(), self.req.as_ptr().cast(), self.req.len(), 0) };
        if n < 0 {
            let errno = std::io::Error::last_os_error()
                .raw_os_error()
                .unwrap_or(libc::EIO);
            return Err(ReplyError::Kernel(errno));
        }
        let mut acc = T::default();
        let deadline = Instant::now() + REPLY_TIMEOUT;
        for _ in 0..MAX_REPLY_BUFFERS {
            // SAFETY: `buf` is a valid writable buffer of the given length.
            let n = unsafe {
                libc::recv(
                    fd.as_raw_fd(),
                    self.buf.as_mut_ptr().cast(),
                    self.buf.len(),
                    0,
                )
            };
            if n < 0 {
                let e = std::io::Error::last_os_error();
                if e.kind() == std::io::ErrorKind::Interrupted && Instant::now() < deadline {
                    continue;
                }
                return Err(ReplyError::Kernel(e.raw_os_error().unwrap_or(libc::EIO)));
            }
            let n = (n as usize).min(self.buf.len());
            if parse(&self.buf[..n], seq, &mut acc)? == Progress::Done {
                return Ok(acc);
            }
            if Instant::now() >= deadline {
                break;
            }
        }
        Err(ReplyError::Kernel(libc::EAGAIN))
    }
}

impl Default for Nl80211Source {
    fn default() -> Self {
        Self::new()
    }
}

impl WifiSource for Nl80211Source {
    fn name(&self) -> &'static str {
        "nl80211"
    }

    fn begin_sample(&mut self) {
        if self.family.is_none()
            && self
                .last_family_try
                .is_none_or(|t| t.elapsed() >= FAMILY_RETRY)
        {
            self.resolve();
        }
    }

    fn poll(&mut self, interface: &str) -> Result<Link, SourceError> {
        let index = interface_up(interface)?;
        let Some(family) = self.family else {
            return Err(self.family_error.clone().unwrap_or_else(|| {
                SourceError::new(ErrorKind::NotSupported, "nl80211 family not resolved")
            }));
        };
        let idx = index.to_ne_bytes();
        let info = self
            .exchange(
                family,
                0,
                nl80211::CMD_GET_INTERFACE,
                &[(nl80211::ATTR_IFINDEX, &idx)],
                |buf, seq, acc: &mut Option<InterfaceInfo>| {
                    nl80211::parse_interface_reply(buf, family, seq, acc)
                },
            )
            .map_err(|e| nl80211_error("GET_INTERFACE", e))?
            .ok_or_else(|| {
                SourceError::new(ErrorKind::InvalidData, "nl80211 GET_INTERFACE: empty reply")
            })?;
        let dump = self
            .exchange(
                family,
                NLM_F_DUMP,
                nl80211::CMD_GET_STATION,
                &[(nl80211::ATTR_IFINDEX, &idx)],
                |buf, seq, acc: &mut StationDump| {
                    nl80211::parse_station_reply(buf, family, seq, acc)
                },
            )
            .map_err(|e| nl80211_error("GET_STATION", e))?;
        nl80211_link(&info, &dump)
    }
}

/// The source for `kind`: `Auto` takes nl80211 when the kernel has the family, else
/// `/proc/net/wireless` when it exists, else nl80211 (which keeps looking for the family, so an
/// adapter whose driver loads later is still read).
pub fn choose(kind: settings::wifi_devices::WifiSourceKind) -> Box<dyn WifiSource> {
    use settings::wifi_devices::WifiSourceKind as K;
    match kind {
        K::Nl80211 => Box::new(Nl80211Source::new()),
        K::ProcNetWireless => Box::new(ProcSource::new()),
        K::Auto => {
            let nl = Nl80211Source::new();
            if nl.available() || !ProcSource::available() {
                Box::new(nl)
            } else {
                Box::new(ProcSource::new())
            }
        }
    }
}

impl WifiSource for Box<dyn WifiSource> {
    fn name(&self) -> &'static str {
        (**self).name()
    }

    fn begin_sample(&mut self) {
        (**self).begin_sample();
    }

    fn poll(&mut self, interface: &str) -> Result<Link, SourceError> {
        (**self).poll(interface)
    }
}
