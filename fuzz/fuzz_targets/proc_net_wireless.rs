//! `/proc/net/wireless` is outside text (a kernel and a driver we do not control): any bytes give
//! entries or line errors, never a panic, and every level that parses is a dBm value below 0.
#![no_main]

use drivers::wifi::proc_net;
use drivers::wifi::source::proc_link;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    for e in proc_net::entries(data).flatten() {
        if let Some(l) = e.level_dbm {
            assert!(l.is_finite() && l < 0.0 && l > -256.0, "{l}");
        }
        assert!(!e.interface.is_empty());
        let found = proc_net::find(data, e.interface);
        assert!(found.is_some());
    }
    let _ = proc_link(data, "wlan0", None);
    let _ = proc_link(data, "wlan0", Some([2, 0, 0, 0, 0, 1]));
});
