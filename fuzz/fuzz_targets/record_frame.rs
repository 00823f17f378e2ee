//! Records are outside bytes (a file from another machine, a run cut short): reading and
//! replaying one must never panic. The first byte chooses whether the checksums are recomputed
//! first, so the fuzzer also reaches the section headers and frames behind them.
#![no_main]

use libfuzzer_sys::fuzz_target;
use runtime::record::{RecordReader, format::reseal, replay};

fuzz_target!(|data: &[u8]| {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    let mut bytes = rest.to_vec();
    if mode & 1 == 1 {
        reseal(&mut bytes);
    }
    if let Ok(mut r) = RecordReader::from_bytes(std::path::Path::new("fuzz.rec"), bytes) {
        let _ = replay::<tasks::AnyTask>(&mut r);
    }
});
