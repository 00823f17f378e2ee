//! Mission files are outside text: parsing and validation must never panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(m) = settings::parse_toml::<settings::MissionConfig>(std::path::Path::new("m.toml"), text) {
            let _ = m.validate();
        }
    }
});
