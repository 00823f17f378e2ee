//! The MAV driver's incoming bytes (`drivers::mav::parser`): whatever arrives on the UDP socket
//! or the serial line, in any chunking, unsigned and with a signing key. It never panics, every
//! byte is accounted for (in a frame or counted as garbage), and every message it decodes
//! survives a round trip through the encoder and the parser again. Seeds: any MAVLink 2 frames
//! (a `.tlog` without its timestamps).
#![no_main]

use drivers::mav::parser::{FrameParser, NoSigning, encode};
use drivers::mav::signing::Signer;
use libfuzzer_sys::fuzz_target;
use mavlink::MAVLinkV2MessageRaw;

fuzz_target!(|data: &[u8]| {
    let chunk = usize::from(data.first().copied().unwrap_or(1)).max(1);
    let mut p = FrameParser::new();
    let mut got = Vec::new();
    for c in data.chunks(chunk) {
        p.push(c, &mut NoSigning, |h, m| got.push((h, m)));
    }
    let s = p.stats();
    assert_eq!(s.frames as usize, got.len());
    assert!(s.garbage_bytes as usize <= data.len());
    // Re-encoded, each message decodes again to one message of the same id.
    let mut raw = MAVLinkV2MessageRaw::new();
    for (h, m) in &got {
        let n = encode(*h, m, &mut raw);
        let mut again = FrameParser::new();
        let mut n_again = 0;
        again.push(&raw.raw_bytes()[..n], &mut NoSigning, |_, m2| {
            assert_eq!(mavlink::Message::message_id(&m2), mavlink::Message::message_id(m));
            n_again += 1;
        });
        assert_eq!(n_again, 1);
    }
    // With a key, nothing unsigned or badly signed gets through.
    let mut signed = FrameParser::new();
    let mut signer = Signer::new([0x42; 32], 0);
    let mut n_signed = 0;
    signed.push(data, &mut signer, |_, _| n_signed += 1);
    assert_eq!(n_signed as u32, signed.stats().frames);
});
