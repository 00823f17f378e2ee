//! Robot files are outside text: parsing and validation must never panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(r) = settings::parse_toml::<settings::RobotConfig>(std::path::Path::new("r.toml"), text) {
            let _ = r.validate();
        }
    }
});
