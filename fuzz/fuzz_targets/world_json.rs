//! World files (`onboard formation plan --world`) are outside text: any bytes give a world or an
//! error naming the file, never a panic, and every world that loads survives a write and a
//! second read unchanged.
#![no_main]

use std::path::Path;

use formation::world::World;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = Path::new("FUZZ.json");
    match World::from_json(text, path) {
        Ok(w) => {
            let again = World::from_json(&w.to_json(), path).expect("a written world reads back");
            assert_eq!(again, w);
        }
        Err(e) => assert!(e.to_string().contains("FUZZ.json"), "{e}"),
    }
});
