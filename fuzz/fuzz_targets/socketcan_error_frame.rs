//! SocketCAN error frames come from the kernel and the controller: decoding must never panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if data.len() >= 4 {
        let id = u32::from_le_bytes([data[0], data[1], data[2], data[3]]);
        let _ = drivers::can::error_frame::decode(id, &data[4..]);
    }
});
