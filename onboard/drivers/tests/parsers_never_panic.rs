//! nl80211 replies, `/proc/net/wireless` and the MAVLink stream are outside bytes (the kernel's,
//! drivers' and autopilots' we do not control): a seeded mutation loop over the fixtures (a few
//! thousand damaged copies each, on the stable toolchain, as part of `cargo test`; the same
//! checks as the fuzz targets `nl80211_reply`, `proc_net_wireless` and `mavlink_bytes`) never
//! panics a parser and keeps their promises.

use std::path::{Path, PathBuf};

use drivers::wifi::netlink;
use drivers::wifi::nl80211::{self, StationDump};
use drivers::wifi::proc_net;
use drivers::wifi::source::{nl80211_error, nl80211_link, proc_link};
use testkit::Mutator;

fn fixture(name: &str) -> Vec<u8> {
    let p: PathBuf = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name);
    std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The body of the `nl80211_reply` fuzz target.
fn nl80211_checks(data: &[u8]) {
    let seq = match data.get(8..12) {
        Some(&[a, b, c, d]) => u32::from_ne_bytes([a, b, c, d]),
        _ => 0,
    };
    let family = match data.get(4..6) {
        Some(&[a, b]) => u16::from_ne_bytes([a, b]),
        _ => 0x1c,
    };
    for m in netlink::messages(data).flatten() {
        if let Ok(g) = netlink::genl(m.payload) {
            for a in netlink::attrs(g.attrs).flatten() {
                let _ = (a.u8(), a.u16(), a.u32(), a.nested().count());
            }
        }
    }
    let _ = netlink::parse_family_reply(data, seq);
    let mut info = None;
    if let Err(e) = nl80211::parse_interface_reply(data, family, seq, &mut info) {
        let _ = nl80211_error("GET_INTERFACE", e);
    }
    let mut dump = StationDump::default();
    match nl80211::parse_station_reply(data, family, seq, &mut dump) {
        Ok(_) => {
            if let Some(info) = info {
                let _ = nl80211_link(&info, &dump);
            }
            assert!(dump.count == 0 || dump.first.is_some());
        }
        Err(e) => {
            let _ = nl80211_error("GET_STATION", e);
        }
    }
}

/// The body of the `proc_net_wireless` fuzz target.
fn proc_net_checks(data: &[u8]) {
    for e in proc_net::entries(data).flatten() {
        if let Some(l) = e.level_dbm {
            assert!(l.is_finite() && l < 0.0 && l > -256.0, "{l}");
        }
        assert!(!e.interface.is_empty());
        assert!(proc_net::find(data, e.interface).is_some());
    }
    let _ = proc_link(data, "wlan0", None);
    let _ = proc_link(data, "wlan0", Some([2, 0, 0, 0, 0, 1]));
}

#[test]
fn damaged_nl80211_replies_never_panic() {
    let names = [
        "nl80211_error_enodev.nlmsg",
        "nl80211_family_reply.nlmsg",
        "nl80211_interface_ap.nlmsg",
        "nl80211_interface_station.nlmsg",
        "nl80211_station_none.nlmsg",
        "nl80211_station_signal.nlmsg",
        "nl80211_station_truncated.nlmsg",
    ];
    // Netlink's own numbers: lengths, an error code, attribute headers.
    let tokens: &[&[u8]] = &[
        &[0, 0, 0, 0],
        &[0xff, 0xff, 0xff, 0xff],
        &[4, 0],
        &[8, 0, 1, 0],
        &[0xfe, 0xff, 0xff, 0xff],
        &[3, 0, 0x80, 0],
    ];
    let mut m = Mutator(0x2545_f491_4f6c_dd1d);
    let mut n = 0;
    for name in names {
        let seed = fixture(name);
        nl80211_checks(&seed);
        for _ in 0..600 {
            nl80211_checks(&m.mutate(&seed, tokens));
            n += 1;
        }
    }
    // And replies glued together, as a receive buffer holds them.
    let all: Vec<u8> = names.iter().flat_map(|n| fixture(n)).collect();
    for _ in 0..600 {
        nl80211_checks(&m.mutate(&all, tokens));
        n += 1;
    }
    assert!(n >= 4000);
}

#[test]
fn damaged_proc_net_wireless_never_panics() {
    let good =
        b"Inter-| sta-|   Quality        |   Discarded packets               | Missed | WE\n \
        face | tus | link level noise |  nwid  crypt   frag  retry   misc | beacon | 22\n \
        wlan0: 0000   54.  -56.  -256        0      0      0      0      1        0\n \
        wlan1: 0000   70.  -40.  -256        0      0      0      2      3        0\n"
            .to_vec();
    let tokens: &[&[u8]] = &[
        b" ", b":", b".", b"-", b"\n", b"-256", b"1e308", b"nan", b"wlan0:",
    ];
    let mut m = Mutator(0x9e37_79b9_7f4a_7c15);
    let mut levels = 0;
    for seed in [good, fixture("proc_net_wireless_corrupt.txt")] {
        proc_net_checks(&seed);
        for _ in 0..2500 {
            let b = m.mutate(&seed, tokens);
            proc_net_checks(&b);
            levels += proc_net::entries(&b)
                .flatten()
                .filter(|e| e.level_dbm.is_some())
                .count();
        }
    }
    // Most damaged copies keep some good lines: the checks on parsed levels ran.
    assert!(levels > 1000, "{levels}");
}

/// The body of the `mavlink_bytes` fuzz target.
fn mavlink_checks(data: &[u8]) {
    use drivers::mav::parser::{FrameParser, NoSigning, encode};
    let chunk = usize::from(data.first().copied().unwrap_or(1)).max(1);
    let mut p = FrameParser::new();
    let mut got = Vec::new();
    for c in data.chunks(chunk) {
        p.push(c, &mut NoSigning, |h, m| got.push((h, m)));
    }
    assert_eq!(p.stats().frames as usize, got.len());
    assert!(p.stats().garbage_bytes as usize <= data.len());
    let mut raw = mavlink::MAVLinkV2MessageRaw::new();
    for (h, m) in &got {
        let n = encode(*h, m, &mut raw);
        let mut again = FrameParser::new();
        let mut k = 0;
        again.push(&raw.raw_bytes()[..n], &mut NoSigning, |_, _| k += 1);
        assert_eq!(k, 1);
    }
    let mut signed = FrameParser::new();
    let mut signer = drivers::mav::signing::Signer::new([0x42; 32], 0);
    let mut k = 0u32;
    signed.push(data, &mut signer, |_, _| k += 1);
    assert_eq!(k, signed.stats().frames);
}

#[test]
fn damaged_mavlink_streams_never_panic() {
    use mavlink::MavHeader;
    use mavlink::dialects::common::*;
    let h = MavHeader {
        system_id: 1,
        component_id: 1,
        sequence: 7,
    };
    let msgs = [
        MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()),
        MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
            x: 1.0,
            z: -2.0,
            ..LOCAL_POSITION_NED_DATA::default()
        }),
        MavMessage::ATTITUDE(ATTITUDE_DATA {
            yaw: 0.5,
            ..ATTITUDE_DATA::default()
        }),
        MavMessage::EXTENDED_SYS_STATE(EXTENDED_SYS_STATE_DATA::default()),
        MavMessage::COMMAND_ACK(COMMAND_ACK_DATA::default()),
    ];
    let mut stream = Vec::new();
    let mut raw = mavlink::MAVLinkV2MessageRaw::new();
    for m in &msgs {
        let n = drivers::mav::parser::encode(h, m, &mut raw);
        stream.extend_from_slice(&raw.raw_bytes()[..n]);
    }
    let mut signer = drivers::mav::signing::Signer::new([0x42; 32], 0);
    let n = signer.encode(h, &msgs[0], &mut raw, 1);
    stream.extend_from_slice(&raw.raw_bytes()[..n]);
    mavlink_checks(&stream);
    // MAVLink's numbers: STX, v1's STX, the signed flag, lengths.
    let tokens: &[&[u8]] = &[
        &[0xFD],
        &[0xFE],
        &[0xFD, 0xFF, 0x01],
        &[0xFD, 0x00, 0x00],
        &[0xFF; 4],
    ];
    let mut m = Mutator(0x6a09_e667_f3bc_c908);
    for _ in 0..4000 {
        mavlink_checks(&m.mutate(&stream, tokens));
    }
}
