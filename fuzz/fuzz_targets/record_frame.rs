//! Records are outside bytes (a file from another machine, a run cut short): decoding must
//! never panic, and a frame that decodes must re-encode to the same bytes.
#![no_main]

use controller::record::codec::{Frame, decode_frame, decode_outputs, encode_frame};
use controller::record::RecordReader;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok((inputs, at)) = decode_frame(data) {
        let outputs = decode_outputs(&data[at..]).expect("decode_frame checked the outputs");
        let mut buf = Frame::new();
        assert!(encode_frame(&inputs, &outputs, &mut buf));
        assert_eq!(buf.as_slice(), data);
    }
    if let Ok(mut r) = RecordReader::from_bytes(std::path::Path::new("fuzz.bin"), data.to_vec()) {
        while let Ok(Some(_)) = r.next_frame() {}
    }
});
