//! nl80211 replies are outside bytes (the kernel's, and a truncated or mixed-up receive buffer):
//! every parser gives a value or an error, never a panic or an endless loop. The fixtures in
//! onboard/drivers/tests/fixtures/*.nlmsg are good seeds.
#![no_main]

use drivers::wifi::netlink;
use drivers::wifi::nl80211::{self, StationDump};
use drivers::wifi::source::{nl80211_error, nl80211_link};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // The parsers skip messages of other requests: look for the first message's sequence number.
    let seq = match data.get(8..12) {
        Some(&[a, b, c, d]) => u32::from_ne_bytes([a, b, c, d]),
        _ => 0,
    };
    let buf = data;
    // And take the first message's type as the nl80211 family id (assigned at boot anyway).
    let family = match data.get(4..6) {
        Some(&[a, b]) => u16::from_ne_bytes([a, b]),
        _ => 0x1c,
    };
    for m in netlink::messages(buf).flatten() {
        if let Ok(g) = netlink::genl(m.payload) {
            for a in netlink::attrs(g.attrs).flatten() {
                let _ = (a.u8(), a.u16(), a.u32(), a.nested().count());
            }
        }
    }
    let _ = netlink::parse_family_reply(buf, seq);
    let mut info = None;
    if let Err(e) = nl80211::parse_interface_reply(buf, family, seq, &mut info) {
        let _ = nl80211_error("GET_INTERFACE", e);
    }
    let mut dump = StationDump::default();
    match nl80211::parse_station_reply(buf, family, seq, &mut dump) {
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
});
