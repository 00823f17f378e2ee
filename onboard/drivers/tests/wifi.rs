//! The real WiFi driver on fixtures (see tests/fixtures/README.md: constructed, not captured)
//! and on this machine's interfaces, which have no wireless hardware.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::collections::HashMap;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use drivers::wifi::netlink::{self, NetlinkError, Progress, ReplyError};
use drivers::wifi::nl80211::{self, InterfaceInfo, StationDump};
use drivers::wifi::source::{
    self, Nl80211Source, ProcSource, nl80211_error, nl80211_link, proc_link,
};
use drivers::wifi::{AdapterSpec, Link, LinuxWifi, Sampler, SourceError, WifiSource, proc_net};
use hal::clock::Clock;
use hal::wifi::{AdapterPlacement, Bssid, LinkState, WifiAdapters, WifiReadings};
use hal::{ErrorKind, Nanos, Status};

// ---------------------------------------------------------------------------------------------
// Allocations per thread, so a test can show that `read_all` allocates nothing.

struct Counting;

thread_local! {
    static ALLOCS: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator; the counter is a thread-local `Cell` with a const
// initialiser, which needs no allocation of its own.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|n| n.set(n.get() + 1));
        // SAFETY: same contract as ours.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as ours.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    ALLOCS.with(Cell::get)
}

// ---------------------------------------------------------------------------------------------
// A logger that keeps the messages, to count how often a failure is logged.

struct Keep(Mutex<Vec<(log::Level, String)>>);

impl log::Log for Keep {
    fn enabled(&self, _: &log::Metadata<'_>) -> bool {
        true
    }
    fn log(&self, record: &log::Record<'_>) {
        if let Ok(mut v) = self.0.lock() {
            v.push((record.level(), record.args().to_string()));
        }
    }
    fn flush(&self) {}
}

static LOGGER: Keep = Keep(Mutex::new(Vec::new()));

fn logged_about(interface: &str) -> Vec<(log::Level, String)> {
    let _ = log::set_logger(&LOGGER);
    log::set_max_level(log::LevelFilter::Info);
    LOGGER
        .0
        .lock()
        .map(|v| {
            v.iter()
                .filter(|(_, m)| m.starts_with(&format!("wifi {interface} ")))
                .cloned()
                .collect()
        })
        .unwrap_or_default()
}

// ---------------------------------------------------------------------------------------------
// Fixtures.

macro_rules! fixture {
    ($name:literal) => {
        include_bytes!(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/fixtures/",
            $name
        ))
        .as_slice()
    };
}

const MAC80211: &[u8] = fixture!("proc_net_wireless_mac80211.txt");
const UNSIGNED: &[u8] = fixture!("proc_net_wireless_unsigned.txt");
const NO_MARKS: &[u8] = fixture!("proc_net_wireless_no_marks.txt");
const MISSING: &[u8] = fixture!("proc_net_wireless_missing.txt");
const CORRUPT: &[u8] = fixture!("proc_net_wireless_corrupt.txt");
const FAMILY: &[u8] = fixture!("nl80211_family_reply.nlmsg");
const IF_STATION: &[u8] = fixture!("nl80211_interface_station.nlmsg");
const IF_AP: &[u8] = fixture!("nl80211_interface_ap.nlmsg");
const STA_SIGNAL: &[u8] = fixture!("nl80211_station_signal.nlmsg");
const STA_NONE: &[u8] = fixture!("nl80211_station_none.nlmsg");
const ENODEV: &[u8] = fixture!("nl80211_error_enodev.nlmsg");
const STA_TRUNCATED: &[u8] = fixture!("nl80211_station_truncated.nlmsg");

const NL80211_ID: u16 = 0x1c;
const AP: Bssid = Bssid([0x02, 0x11, 0x22, 0x33, 0x44, 0x55]);

fn interface(buf: &[u8]) -> Result<InterfaceInfo, ReplyError> {
    let mut info = None;
    assert_eq!(
        nl80211::parse_interface_reply(buf, NL80211_ID, 2, &mut info)?,
        Progress::Done
    );
    info.ok_or(ReplyError::Unexpected("no interface"))
}

fn stations(buf: &[u8]) -> Result<(Progress, StationDump), ReplyError> {
    let mut d = StationDump::default();
    let p = nl80211::parse_station_reply(buf, NL80211_ID, 3, &mut d)?;
    Ok((p, d))
}

// ---------------------------------------------------------------------------------------------
// /proc/net/wireless.

#[test]
fn proc_tables_of_several_drivers_parse() {
    let all: Vec<_> = proc_net::entries(MAC80211)
        .map(|e| e.expect("valid line"))
        .collect();
    assert_eq!(all.len(), 5);
    let levels: Vec<_> = all.iter().map(|e| e.level_dbm).collect();
    assert_eq!(
        levels,
        [-56.0, -40.0, -77.0, -89.0, -47.0].map(Some).to_vec()
    );
    assert!(all.iter().all(|e| e.noise_dbm.is_none() && e.level_updated));
    assert_eq!(all[0].link_quality, 54.0);

    let e = proc_net::find(UNSIGNED, "eth1")
        .expect("present")
        .expect("valid");
    assert_eq!((e.level_dbm, e.noise_dbm), (Some(-61.0), Some(-95.0)));

    let e = proc_net::find(NO_MARKS, "wlan0")
        .expect("present")
        .expect("valid");
    assert_eq!(
        (e.status, e.level_dbm, e.noise_dbm),
        (1, Some(-50.0), Some(-95.0))
    );
    assert!(!e.level_updated);
}

#[test]
fn proc_missing_and_corrupt_interfaces_are_errors_of_their_own() {
    let e = proc_link(MISSING, "wlan0", Some(AP.0)).expect_err("absent");
    assert_eq!(e.kind, ErrorKind::NotSupported);
    assert!(proc_link(MISSING, "wlan1", Some(AP.0)).is_ok());

    for name in ["wlan0", "wlan2", "wlan3"] {
        let e = proc_link(CORRUPT, name, Some(AP.0)).expect_err(name);
        assert_eq!(e.kind, ErrorKind::InvalidData, "{name}: {e}");
    }
    let l = proc_link(CORRUPT, "wlan1", Some(AP.0)).expect("wlan1 is fine");
    assert_eq!(l.signal_dbm, Some(-40.0));
}

#[test]
fn proc_association_comes_from_siocgiwap() {
    let l = proc_link(MAC80211, "wlan0", Some(AP.0)).expect("valid");
    assert_eq!(
        l,
        Link {
            associated: true,
            bssid: AP,
            signal_dbm: Some(-56.0)
        }
    );
    for none in [[0; 6], [0xff; 6], [0x44; 6]] {
        let l = proc_link(MAC80211, "wlan0", Some(none)).expect("valid");
        assert!(!l.associated, "{none:?}");
    }
    // Without the ioctl, a link quality above 0 counts as associated, BSSID unknown.
    let l = proc_link(MAC80211, "wlan0", None).expect("valid");
    assert_eq!((l.associated, l.bssid), (true, Bssid([0; 6])));
}

// ---------------------------------------------------------------------------------------------
// nl80211.

#[test]
fn nl80211_family_and_interface_replies() {
    assert_eq!(netlink::parse_family_reply(FAMILY, 1), Ok(Some(NL80211_ID)));
    assert_eq!(
        netlink::parse_family_reply(FAMILY, 9),
        Ok(None),
        "other seq"
    );

    let info = interface(IF_STATION).expect("valid");
    assert_eq!((info.ifindex, info.is_station()), (Some(3), true));
    let ap = interface(IF_AP).expect("valid");
    assert!(!ap.is_station());
    let e = nl80211_link(&ap, &StationDump::default()).expect_err("AP mode");
    assert_eq!(e.kind, ErrorKind::NotSupported);
}

#[test]
fn nl80211_station_with_signal_unassociated_error_and_truncated() {
    let info = interface(IF_STATION).expect("valid");

    let (p, d) = stations(STA_SIGNAL).expect("valid");
    assert_eq!((p, d.count), (Progress::Done, 1));
    let s = d.first.expect("the AP");
    assert_eq!(
        (s.mac, s.signal_dbm, s.signal_avg_dbm),
        (AP, Some(-58), Some(-60))
    );
    assert_eq!(
        nl80211_link(&info, &d),
        Ok(Link {
            associated: true,
            bssid: AP,
            signal_dbm: Some(-58.0)
        })
    );

    let (p, d) = stations(STA_NONE).expect("valid");
    assert_eq!((p, d.count), (Progress::Done, 0));
    assert!(!nl80211_link(&info, &d).expect("a link").associated);

    let mut none = None;
    let e = nl80211::parse_interface_reply(ENODEV, NL80211_ID, 2, &mut none).expect_err("error");
    assert_eq!(e, ReplyError::Kernel(libc::ENODEV));
    assert_eq!(
        nl80211_error("GET_INTERFACE", e).kind,
        ErrorKind::NotSupported
    );

    let e = stations(STA_TRUNCATED).expect_err("truncated");
    assert_eq!(e, ReplyError::Netlink(NetlinkError::Truncated));
    assert_eq!(nl80211_error("GET_STATION", e).kind, ErrorKind::InvalidData);
}

#[test]
fn nl80211_dump_split_across_buffers() {
    // The station message in one recv, NLMSG_DONE in the next.
    let split = STA_SIGNAL.len() - 20;
    let mut d = StationDump::default();
    assert_eq!(
        nl80211::parse_station_reply(&STA_SIGNAL[..split], NL80211_ID, 3, &mut d),
        Ok(Progress::More)
    );
    assert_eq!(
        nl80211::parse_station_reply(&STA_SIGNAL[split..], NL80211_ID, 3, &mut d),
        Ok(Progress::Done)
    );
    assert_eq!((d.count, d.first.map(|s| s.mac)), (1, Some(AP)));
}

#[test]
fn every_prefix_and_bit_flip_of_every_fixture_parses_without_panic() {
    let all = [
        FAMILY, IF_STATION, IF_AP, STA_SIGNAL, STA_NONE, ENODEV, MAC80211, UNSIGNED, CORRUPT,
    ];
    for f in all {
        for n in 0..=f.len() {
            let b = &f[..n];
            let _ = netlink::parse_family_reply(b, 1);
            let _ = nl80211::parse_interface_reply(b, NL80211_ID, 2, &mut None);
            let _ = stations(b);
            let _ = proc_net::entries(b).count();
        }
        let mut b = f.to_vec();
        for i in 0..b.len() * 8 {
            b[i / 8] ^= 1 << (i % 8);
            let _ = netlink::parse_family_reply(&b, 1);
            let _ = nl80211::parse_interface_reply(&b, NL80211_ID, 2, &mut None);
            let _ = stations(&b);
            let _ = proc_link(&b, "wlan0", None);
            b[i / 8] ^= 1 << (i % 8);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The driver over a fixture source.

/// Answers each interface with a scripted link, as parsed from the fixtures.
#[derive(Default)]
struct FixtureSource {
    links: HashMap<String, Result<Link, SourceError>>,
    samples: u64,
}

impl FixtureSource {
    fn set(&mut self, interface: &str, link: Result<Link, SourceError>) {
        self.links.insert(interface.to_string(), link);
    }
}

impl WifiSource for FixtureSource {
    fn name(&self) -> &'static str {
        "fixture"
    }
    fn begin_sample(&mut self) {
        self.samples += 1;
    }
    fn poll(&mut self, interface: &str) -> Result<Link, SourceError> {
        self.links.get(interface).cloned().unwrap_or_else(|| {
            Err(SourceError::new(
                ErrorKind::Disconnected,
                "no such interface",
            ))
        })
    }
}

/// A clock the test sets.
#[derive(Clone, Default)]
struct TestClock(Arc<AtomicU64>);

impl Clock for TestClock {
    fn now(&self) -> Nanos {
        self.0.load(Ordering::Acquire)
    }
    fn sleep_until(&mut self, deadline: Nanos) {
        self.0.fetch_max(deadline, Ordering::AcqRel);
    }
}

fn spec(interface: &str, placement: AdapterPlacement) -> AdapterSpec {
    AdapterSpec {
        interface: interface.into(),
        placement,
    }
}

/// Five adapters: nl80211 fixtures for wlan0 (associated) and wlan1 (unassociated), proc
/// fixtures for wlan2 (good) and wlan3 (corrupt), and wlan4 missing.
fn fixture_robot() -> (FixtureSource, Vec<AdapterSpec>) {
    let info = interface(IF_STATION).expect("valid");
    let mut src = FixtureSource::default();
    src.set(
        "wlan0",
        nl80211_link(&info, &stations(STA_SIGNAL).expect("valid").1),
    );
    src.set(
        "wlan1",
        nl80211_link(&info, &stations(STA_NONE).expect("valid").1),
    );
    src.set("wlan2", proc_link(MAC80211, "wlan2", Some(AP.0)));
    src.set("wlan3", proc_link(CORRUPT, "wlan3", Some(AP.0)));
    let adapters = vec![
        spec("wlan0", AdapterPlacement::FrontRight),
        spec("wlan1", AdapterPlacement::FrontLeft),
        spec("wlan2", AdapterPlacement::BackRight),
        spec("wlan3", AdapterPlacement::BackLeft),
        spec("wlan4", AdapterPlacement::Centre),
    ];
    (src, adapters)
}

#[test]
fn sampler_maps_links_to_readings() {
    let (src, adapters) = fixture_robot();
    let clock = TestClock::default();
    clock.0.store(5_000, Ordering::Release);
    let mut s = Sampler::new(src, adapters);
    let r = s.sample(&clock);
    assert_eq!(r.count, 5);
    let a = r.as_slice();
    assert_eq!((a[0].status, a[0].stamp_ns), (Status::Fresh, 5_000));
    assert_eq!(
        (a[0].value.rss_dbm, a[0].value.link, a[0].value.bssid),
        (-58.0, LinkState::Connected, AP)
    );
    assert_eq!(a[1].status, Status::Failed(ErrorKind::Disconnected));
    assert_eq!(a[1].value.link, LinkState::Disconnected);
    assert_eq!((a[2].status, a[2].value.rss_dbm), (Status::Fresh, -77.0));
    assert_eq!(a[3].status, Status::Failed(ErrorKind::InvalidData));
    assert_eq!(a[4].status, Status::Failed(ErrorKind::Disconnected));

    // wlan0 loses its AP: failed, link down, the last good RSS and BSSID kept.
    s.source_mut().set(
        "wlan0",
        Ok(Link {
            associated: false,
            bssid: Bssid([0; 6]),
            signal_dbm: None,
        }),
    );
    let r = s.sample(&clock);
    let a = r.as_slice()[0];
    assert_eq!(a.status, Status::Failed(ErrorKind::Disconnected));
    assert_eq!(
        (a.value.rss_dbm, a.value.bssid, a.value.link),
        (-58.0, AP, LinkState::Disconnected)
    );
}

#[test]
fn a_failure_is_logged_once_and_the_recovery_once() {
    // Its own interface names, since the logger is shared by the tests of this binary.
    let mut src = FixtureSource::default();
    let up = Ok(Link {
        associated: true,
        bssid: AP,
        signal_dbm: Some(-60.0),
    });
    src.set("wlog0", up.clone());
    let mut s = Sampler::new(src, vec![spec("wlog0", AdapterPlacement::Centre)]);
    let clock = TestClock::default();
    let _ = logged_about("wlog0");
    for _ in 0..3 {
        s.sample(&clock);
    }
    s.source_mut().set(
        "wlog0",
        Err(SourceError::new(
            ErrorKind::Disconnected,
            "interface is down",
        )),
    );
    for _ in 0..50 {
        s.sample(&clock);
    }
    s.source_mut().set("wlog0", up);
    for _ in 0..3 {
        s.sample(&clock);
    }
    let log = logged_about("wlog0");
    let levels: Vec<_> = log.iter().map(|(l, _)| *l).collect();
    assert_eq!(
        levels,
        [log::Level::Info, log::Level::Warn, log::Level::Info],
        "{log:?}"
    );
    assert!(log[1].1.contains("interface is down"), "{log:?}");
}

fn wait_for(w: &mut LinuxWifi, now: Nanos, ok: impl Fn(&WifiReadings) -> bool) -> WifiReadings {
    let start = Instant::now();
    let mut r = WifiReadings::default();
    while start.elapsed() < Duration::from_secs(5) {
        w.read_all(now, &mut r);
        if ok(&r) {
            return r;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    panic!("no such reading within 5 s: {r:?}");
}

#[test]
fn linux_wifi_hands_samples_to_the_loop_and_ages_them() {
    let (src, adapters) = fixture_robot();
    let clock = TestClock::default();
    clock.0.store(1_000_000, Ordering::Release);
    let max_age = 100_000_000;
    let mut w = LinuxWifi::spawn(
        adapters,
        src,
        clock.clone(),
        Duration::from_millis(2),
        max_age,
    )
    .expect("starts");
    assert_eq!(w.adapter_count(), 5);
    assert_eq!(w.placement(0), AdapterPlacement::FrontRight);
    assert_eq!(w.placement(4), AdapterPlacement::Centre);
    assert_eq!(w.source_name(), "fixture");

    let r = wait_for(&mut w, 1_000_000, |r| r.adapters[0].is_fresh());
    assert_eq!(r.count, 5);
    assert_eq!(r.adapters[0].value.bssid, AP);
    assert_eq!(
        r.adapters[4].status,
        Status::Failed(ErrorKind::Disconnected)
    );

    // The loop's time runs on while the reader's stamps stay at 1 ms: older than the max age.
    let mut r = WifiReadings::default();
    w.read_all(1_000_000 + max_age + 1, &mut r);
    assert_eq!(r.adapters[0].status, Status::Stale);
    assert_eq!(r.adapters[2].status, Status::Stale);
    assert_eq!(r.adapters[3].status, Status::Failed(ErrorKind::InvalidData));

    // In the loop: no allocation, whatever the reader thread does meanwhile.
    let before = allocations();
    for i in 0..10_000u64 {
        w.read_all(1_000_000 + i, &mut r);
    }
    assert_eq!(allocations() - before, 0, "read_all allocated");
    drop(w);
}

#[test]
fn before_the_first_sample_every_adapter_has_timed_out() {
    struct Slow;
    impl WifiSource for Slow {
        fn name(&self) -> &'static str {
            "slow"
        }
        fn poll(&mut self, _: &str) -> Result<Link, SourceError> {
            std::thread::sleep(Duration::from_millis(300));
            Err(SourceError::new(ErrorKind::Timeout, "slow"))
        }
    }
    let mut w = LinuxWifi::spawn(
        vec![spec("wslow0", AdapterPlacement::Centre)],
        Slow,
        TestClock::default(),
        Duration::from_millis(10),
        1,
    )
    .expect("starts");
    let mut r = WifiReadings::default();
    w.read_all(0, &mut r);
    assert_eq!(r.count, 1);
    assert_eq!(r.adapters[0].status, Status::Failed(ErrorKind::Timeout));
    assert!(r.adapters[0].value.rss_dbm.is_nan());
}

// ---------------------------------------------------------------------------------------------
// This machine (no wireless hardware at all).

#[test]
fn a_missing_interface_reads_failed_and_nothing_panics() {
    for src in [
        Box::new(Nl80211Source::new()) as Box<dyn WifiSource>,
        Box::new(ProcSource::new()),
    ] {
        let mut src = src;
        src.begin_sample();
        let e = src.poll("nosuchwlan7").expect_err("cannot exist");
        assert_eq!(e.kind, ErrorKind::Disconnected, "{}: {e}", src.name());
        // Loopback is there and up, but not wireless.
        let e = src.poll("lo").expect_err("not wireless");
        assert_eq!(e.kind, ErrorKind::NotSupported, "{}: {e}", src.name());
        // Names the kernel could never have.
        for bad in ["", "a/b", "wlan\0x", "much_too_long_interface_name"] {
            assert!(src.poll(bad).is_err(), "{bad:?}");
        }
    }

    let devices: settings::robot::Devices = settings::parse_toml(
        Path::new("devices.toml"),
        "wifi = [{ interface = \"nosuchwlan7\", placement = \"centre\" }]\n[wifi_reader]\nsample_rate_hz = 50.0\n",
    )
    .expect("valid devices");
    let mut w = LinuxWifi::open(&devices).expect("starts without the interface");
    let clock = drivers::MonotonicClock;
    let r = wait_for(&mut w, clock.now(), |r| {
        r.adapters[0].status != Status::Failed(ErrorKind::Timeout)
    });
    assert_eq!(
        r.adapters[0].status,
        Status::Failed(ErrorKind::Disconnected)
    );
    assert_eq!(r.adapters[0].value.link, LinkState::Disconnected);
}

#[test]
fn generic_netlink_round_trips_with_this_kernel() {
    // The controller family is always there (id 0x10): the request framing, sequence numbers and
    // reply parsing work against the real kernel, not only against constructed fixtures.
    let mut nl = Nl80211Source::new();
    assert_eq!(nl.family_id(b"nlctrl\0"), Ok(Some(netlink::GENL_ID_CTRL)));
    assert_eq!(
        nl.family_id(b"no_such_family\0"),
        Err(ReplyError::Kernel(libc::ENOENT))
    );
    // Twice, so a second request on the same socket finds its own reply.
    assert_eq!(nl.family_id(b"nlctrl\0"), Ok(Some(netlink::GENL_ID_CTRL)));
    if nl.available() {
        eprintln!("this kernel has nl80211");
    }
}

#[test]
fn a_down_interface_reads_disconnected() {
    // Any interface of this machine that is down (here: the ifb devices), if there is one.
    let Some(down) = std::fs::read_dir("/sys/class/net")
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| e.file_name().into_string().ok())
        .find(|name| {
            std::fs::read_to_string(format!("/sys/class/net/{name}/flags"))
                .ok()
                .and_then(|f| u32::from_str_radix(f.trim().trim_start_matches("0x"), 16).ok())
                .is_some_and(|f| f & 1 == 0)
        })
    else {
        eprintln!("no down interface here; nothing to check");
        return;
    };
    let e = source::interface_up(&down).expect_err("down");
    assert_eq!(e.kind, ErrorKind::Disconnected);
    assert!(e.reason.contains("down"), "{e}");
}
