//! The real WiFi adapters: `hal::wifi::WifiAdapters` over the Linux wireless stack.
//!
//! Per adapter the driver reports the associated AP's signal (dBm), the link state and the
//! BSSID. It reads them from nl80211 over generic netlink ([`nl80211`], [`netlink`]) or, on
//! kernels that offer only the wireless extensions, from `/proc/net/wireless` ([`proc_net`]).
//! `devices.wifi_reader.source` picks one; `auto` (the default) takes nl80211 when the kernel has
//! the family and falls back to `/proc/net/wireless` ([`source::choose`]).
//!
//! `read_all` runs inside the control cycle, where nothing may block or allocate, but netlink
//! round trips and file reads do both. So a reader thread polls the source at
//! `devices.wifi_reader.sample_rate_hz` and publishes each sample whole through a triple buffer
//! ([`handoff`]); `read_all` takes the newest sample (one atomic swap, a copy) and ages it.
//!
//! Semantics, matching `sim_hal`'s simulated adapters where they overlap:
//!
//! - associated, with a signal: `Fresh`, `LinkState::Connected`, the AP's BSSID;
//! - a fresh reading older than `max_age_s` when the loop reads it: `Stale` (the reader thread is
//!   late or stuck);
//! - missing interface, interface down, or up but not associated: `Failed(Disconnected)` with
//!   `LinkState::Disconnected` (the value keeps the last good RSS and BSSID);
//! - an interface that is not a managed wireless one: `Failed(NotSupported)`; associated but
//!   without a signal, or bytes that do not decode: `Failed(InvalidData)`; a reply that does not
//!   come: `Failed(Timeout)`, which is also every adapter's reading until the first sample.
//!
//! Each failure is logged once when it starts (and once when the adapter reads again), from the
//! reader thread, never per cycle. Nothing here panics on what the kernel says.

pub mod handoff;
pub mod netlink;
pub mod nl80211;
pub mod proc_net;
pub mod source;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use hal::clock::{Clock, secs_to_nanos};
use hal::wifi::{
    AdapterPlacement, Bssid, LinkState, MAX_ADAPTERS, RssSample, WifiAdapters, WifiReadings,
};
use hal::{ErrorKind, Nanos, Reading};
use settings::robot::Devices;

pub use source::{Link, SourceError, WifiSource};

/// One adapter: its Linux interface and where it sits.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AdapterSpec {
    /// Linux interface name.
    pub interface: String,
    /// Placement on the robot.
    pub placement: AdapterPlacement,
}

/// Why the WiFi driver cannot start.
#[derive(Debug, thiserror::Error)]
pub enum WifiError {
    /// More adapters than `hal` carries.
    #[error("devices.wifi: at most {MAX_ADAPTERS} adapters, got {0}")]
    TooMany(usize),
    /// An adapter has no placement.
    #[error("devices.wifi[{0}]: no placement")]
    NoPlacement(usize),
    /// The reader thread could not start.
    #[error("WiFi reader thread: {0}")]
    Thread(std::io::Error),
}

/// The adapters of a robot file's `[devices]`, in order.
pub fn adapters_from(devices: &Devices) -> Result<Vec<AdapterSpec>, WifiError> {
    if devices.wifi.len() > MAX_ADAPTERS {
        return Err(WifiError::TooMany(devices.wifi.len()));
    }
    devices
        .wifi
        .iter()
        .enumerate()
        .map(|(i, a)| {
            Ok(AdapterSpec {
                interface: a.interface.clone(),
                placement: a.placement_at(i).ok_or(WifiError::NoPlacement(i))?,
            })
        })
        .collect()
}

const NO_SAMPLE: RssSample = RssSample {
    rss_dbm: f32::NAN,
    link: LinkState::Disconnected,
    bssid: Bssid([0; 6]),
};

/// Every adapter's reading before the first sample: nothing has answered yet.
fn initial_readings(count: usize) -> WifiReadings {
    let mut r = WifiReadings {
        count: count.min(MAX_ADAPTERS) as u8,
        ..WifiReadings::default()
    };
    for a in r.adapters.iter_mut() {
        *a = Reading::failed(NO_SAMPLE, ErrorKind::Timeout, 0);
    }
    r
}

/// What was last logged about an adapter, so a failure is logged once, not every sample.
#[derive(Debug, Clone, PartialEq)]
enum Logged {
    Nothing,
    Reading(Bssid),
    Failing(SourceError),
}

/// One sample of every adapter from a source: the reader thread's work, usable without the
/// thread (tests feed it fixture sources).
pub struct Sampler<S> {
    source: S,
    adapters: Vec<AdapterSpec>,
    last: WifiReadings,
    logged: Vec<Logged>,
}

impl<S: WifiSource> Sampler<S> {
    /// A sampler of `adapters` (at most [`MAX_ADAPTERS`]; more are ignored) over `source`.
    pub fn new(source: S, mut adapters: Vec<AdapterSpec>) -> Self {
        adapters.truncate(MAX_ADAPTERS);
        Self {
            last: initial_readings(adapters.len()),
            logged: vec![Logged::Nothing; adapters.len()],
            source,
            adapters,
        }
    }

    /// The source.
    pub fn source(&self) -> &S {
        &self.source
    }

    /// The source, to change what a fixture source answers.
    pub fn source_mut(&mut self) -> &mut S {
        &mut self.source
    }

    /// Polls every adapter once, stamping each reading with `clock.now()` after its poll.
    pub fn sample(&mut self, clock: &impl Clock) -> WifiReadings {
        self.source.begin_sample();
        for (j, a) in self.adapters.iter().enumerate() {
            let result = self.source.poll(&a.interface);
            let now = clock.now();
            let last = self.last.adapters[j].value;
            let kept = RssSample {
                link: LinkState::Disconnected,
                ..last
            };
            let (reading, log) = match result {
                Ok(Link {
                    associated: true,
                    bssid,
                    signal_dbm: Some(rss),
                }) if rss.is_finite() => (
                    Reading::fresh(
                        RssSample {
                            rss_dbm: rss,
                            link: LinkState::Connected,
                            bssid,
                        },
                        now,
                    ),
                    Logged::Reading(bssid),
                ),
                Ok(Link {
                    associated: true,
                    bssid,
                    ..
                }) => (
                    Reading::failed(
                        RssSample {
                            link: LinkState::Connected,
                            bssid,
                            ..last
                        },
                        ErrorKind::InvalidData,
                        now,
                    ),
                    Logged::Failing(SourceError::new(
                        ErrorKind::InvalidData,
                        "associated, but the driver reports no signal",
                    )),
                ),
                Ok(Link {
                    associated: false, ..
                }) => (
                    Reading::failed(kept, ErrorKind::Disconnected, now),
                    Logged::Failing(SourceError::new(ErrorKind::Disconnected, "not associated")),
                ),
                Err(e) => (Reading::failed(kept, e.kind, now), Logged::Failing(e)),
            };
            self.last.adapters[j] = reading;
            if self.logged[j] != log {
                match &log {
                    Logged::Failing(e) => log::warn!(
                        "wifi {} ({:?}, {}): {e}; its readings fail until it recovers",
                        a.interface,
                        a.placement,
                        self.source.name()
                    ),
                    Logged::Reading(b) => log::info!(
                        "wifi {} ({:?}, {}): associated with {}, {:.0} dBm",
                        a.interface,
                        a.placement,
                        self.source.name(),
                        bssid_text(b),
                        reading.value.rss_dbm
                    ),
                    Logged::Nothing => {}
                }
                self.logged[j] = log;
            }
        }
        self.last
    }
}

/// `aa:bb:cc:dd:ee:ff`.
pub fn bssid_text(b: &Bssid) -> String {
    let [a, b2, c, d, e, f] = b.0;
    format!("{a:02x}:{b2:02x}:{c:02x}:{d:02x}:{e:02x}:{f:02x}")
}

/// The sample rate to use for a configured one: validated files give 0.1 to 1000 Hz; anything
/// else (a `Devices` built by hand) is clamped, NaN gives the default 10 Hz.
fn sample_rate_hz(configured: f64) -> f64 {
    if configured.is_nan() {
        10.0
    } else {
        configured.clamp(0.1, 1000.0)
    }
}

/// The WiFi adapters of the real robot: a reader thread and the loop's end of its handoff.
pub struct LinuxWifi {
    count: usize,
    placements: [AdapterPlacement; MAX_ADAPTERS],
    reader: handoff::Reader<WifiReadings>,
    max_age_ns: Nanos,
    source_name: &'static str,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl LinuxWifi {
    /// Starts the driver for the robot file's `[devices]`: the source its `wifi_reader` names,
    /// the Linux monotonic clock (the loop's clock on the real robot).
    pub fn open(devices: &Devices) -> Result<Self, WifiError> {
        let adapters = adapters_from(devices)?;
        let r = &devices.wifi_reader;
        let source = source::choose(r.source);
        log::info!(
            "wifi: {} adapters read through {} at {} Hz (devices.wifi_reader.source = {})",
            adapters.len(),
            source.name(),
            r.sample_rate_hz,
            r.source.as_str()
        );
        Self::spawn(
            adapters,
            source,
            crate::MonotonicClock,
            Duration::from_secs_f64(1.0 / sample_rate_hz(r.sample_rate_hz)),
            secs_to_nanos(r.max_age_s),
        )
    }

    /// Starts a reader thread that samples `adapters` from `source` every `period`, stamping
    /// readings with `clock` (which must be the loop's clock); readings older than `max_age_ns`
    /// when the loop reads them are stale.
    pub fn spawn<S, C>(
        adapters: Vec<AdapterSpec>,
        source: S,
        clock: C,
        period: Duration,
        max_age_ns: Nanos,
    ) -> Result<Self, WifiError>
    where
        S: WifiSource + 'static,
        C: Clock + Send + 'static,
    {
        if adapters.len() > MAX_ADAPTERS {
            return Err(WifiError::TooMany(adapters.len()));
        }
        let count = adapters.len();
        let mut placements = [AdapterPlacement::Centre; MAX_ADAPTERS];
        for (p, a) in placements.iter_mut().zip(&adapters) {
            *p = a.placement;
        }
        let source_name = source.name();
        let (mut writer, reader) = handoff::triple_buffer(initial_readings(count));
        let stop = Arc::new(AtomicBool::new(false));
        let stop2 = stop.clone();
        let mut sampler = Sampler::new(source, adapters);
        let thread = std::thread::Builder::new()
            .name("wifi-reader".into())
            .spawn(move || {
                while !stop2.load(Ordering::Acquire) {
                    let start = Instant::now();
                    writer.write(sampler.sample(&clock));
                    // Sleep out the period; `unpark` from `drop` ends it early.
                    let deadline = start + period;
                    loop {
                        let now = Instant::now();
                        if now >= deadline || stop2.load(Ordering::Acquire) {
                            break;
                        }
                        std::thread::park_timeout(deadline - now);
                    }
                }
            })
            .map_err(WifiError::Thread)?;
        Ok(Self {
            count,
            placements,
            reader,
            max_age_ns,
            source_name,
            stop,
            thread: Some(thread),
        })
    }

    /// The source the reader thread polls ("nl80211" or "proc_net_wireless").
    pub fn source_name(&self) -> &'static str {
        self.source_name
    }
}

impl hal::Device for LinuxWifi {
    type Error = ErrorKind;

    /// Adapters only listen: nothing to make safe.
    fn safe_state(&mut self, _now: Nanos) -> Result<(), ErrorKind> {
        Ok(())
    }
}

impl WifiAdapters for LinuxWifi {
    fn adapter_count(&self) -> usize {
        self.count
    }

    fn placement(&self, index: usize) -> AdapterPlacement {
        if index < self.count {
            self.placements[index]
        } else {
            AdapterPlacement::default()
        }
    }

    /// The newest sample, aged against `now`: wait-free, no allocation, no system call.
    fn read_all(&mut self, now: Nanos, out: &mut WifiReadings) {
        let latest = self.reader.read();
        out.count = self.count as u8;
        for (o, r) in out.adapters.iter_mut().zip(latest.adapters.iter()) {
            *o = r.aged(now, self.max_age_ns);
        }
    }
}

impl Drop for LinuxWifi {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            t.thread().unpark();
            let _ = t.join();
        }
    }
}
