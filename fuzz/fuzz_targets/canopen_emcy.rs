//! EMCY, NMT, heartbeat and SYNC frames are outside bytes: decoding must never panic.
#![no_main]

use canopen::emcy::Emcy;
use canopen::{heartbeat, nmt, sync};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    for chunk in data.chunks(8) {
        if let Some(e) = Emcy::decode(chunk) {
            assert_eq!(Emcy::decode(&e.encode()), Some(e));
        }
        let _ = nmt::NmtCommand::decode(chunk);
        let _ = sync::decode(chunk);
        let _ = heartbeat::HeartbeatConsumer::new(1).on_heartbeat(0, chunk);
    }
});
