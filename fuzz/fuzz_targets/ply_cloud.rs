//! PLY point clouds (`onboard register --source/--target`) come from other robots' mapping
//! pipelines: any bytes give a cloud or an error naming the file, never a panic; every cloud read
//! is finite and survives a binary write and a second read unchanged.
#![no_main]

use std::io::Cursor;
use std::path::Path;

use libfuzzer_sys::fuzz_target;
use registration::ply;

fuzz_target!(|data: &[u8]| {
    let path = Path::new("FUZZ.ply");
    match ply::read_from(&mut Cursor::new(data), path) {
        Ok(cloud) => {
            assert!(cloud.is_finite());
            let mut bytes = Vec::new();
            ply::write_to(&mut bytes, &cloud).expect("in memory");
            let again = ply::read_from(&mut Cursor::new(&bytes), path).expect("a written cloud reads back");
            assert_eq!(again, cloud);
        }
        Err(e) => assert!(e.to_string().starts_with("FUZZ.ply: "), "{e}"),
    }
});
