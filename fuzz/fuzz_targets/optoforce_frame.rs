//! The force sensor's frames and its layout are outside bytes (the bus, the robot file): a
//! layout made of any bytes is either refused by `validate` or decodes any frame without
//! panicking, and what it encodes it decodes back.
#![no_main]

use hal::can::CanFrame;
use hal::force_frame::{Endian, FieldSpec, FrameLayout, Sample};
use libfuzzer_sys::fuzz_target;

fn field(b: &[u8]) -> FieldSpec {
    FieldSpec::new(
        b[0] % 10,
        b[1] % 6,
        if b[2] & 1 == 0 { Endian::Big } else { Endian::Little },
        b[2] & 2 != 0,
    )
}

fuzz_target!(|data: &[u8]| {
    if data.len() < 26 {
        return;
    }
    let (head, rest) = data.split_at(17);
    let layout = FrameLayout {
        can_id: u32::from(u16::from_le_bytes([head[0], head[1]])),
        extended: false,
        dlc: head[2] % 10,
        counter: field(&head[3..6]),
        status: field(&head[6..9]),
        force: [field(&head[9..12]), field(&head[12..15]), field(&head[14..17])],
    };
    let dlc = rest[0] % 9;
    let mut d = [0u8; 8];
    d.copy_from_slice(&rest[1..9]);
    if let Some(f) = CanFrame::from_parts(layout.can_id, false, false, dlc, d) {
        let _ = layout.decode(&f);
    }
    if layout.validate().is_ok() {
        let s = Sample {
            counter: u32::from(rest[1]) % (layout.counter_modulus() as u32).max(1),
            status: 0,
            counts: [i32::from(rest[2] as i8), i32::from(rest[3] as i8), 0],
        };
        if let Some(f) = layout.encode(&s) {
            assert_eq!(layout.decode(&f).map(|x| x.counts), Some(s.counts));
        }
    }
});
