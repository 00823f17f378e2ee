//! `onboard replay` on damaged copies of a real record (the demo mission's): corruption anywhere
//! is exit 2 naming the block, the frame and the byte offset; a cut-off tail (an interrupted
//! recording) is a warning and the complete frames are replayed; a record with nothing to
//! compare is never reported identical (issue 9, part 4).

use std::path::{Path, PathBuf};
use std::process::Output;

use mission_tests::{last_json, run, scratch, stderr};

/// Bytes before the first block, and of a block header (format version 4).
const FILE_HEADER: usize = 8;
const BLOCK_HEADER: usize = 13;

/// The byte offset and tag of every block.
fn blocks(rec: &[u8]) -> Vec<(usize, u8)> {
    let mut at = FILE_HEADER;
    let mut out = Vec::new();
    while at + BLOCK_HEADER <= rec.len() {
        let len = u32::from_le_bytes(rec[at + 1..at + 5].try_into().expect("4")) as usize;
        out.push((at, rec[at]));
        at += BLOCK_HEADER + len;
    }
    assert_eq!(at, rec.len(), "the record ends at a block boundary");
    out
}

fn replay(path: &Path, bytes: &[u8]) -> (Option<i32>, String, Output) {
    std::fs::write(path, bytes).expect("write");
    let out = run(&["replay", path.to_str().expect("utf-8"), "--json"]);
    (out.status.code(), stderr(&out), out)
}

fn demo_record() -> (PathBuf, Vec<u8>) {
    let path = scratch("corrupt-src.rec");
    let out = run(&[
        "sim",
        "config/missions/demo.toml",
        "--json",
        "--record",
        path.to_str().expect("utf-8"),
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let bytes = std::fs::read(&path).expect("record");
    (path, bytes)
}

#[test]
fn corrupt_records_exit_2_naming_frame_and_offset_and_a_cut_tail_is_a_warning() {
    let (src, rec) = demo_record();
    let all = blocks(&rec);
    let frames: Vec<usize> = all.iter().filter(|b| b.1 == 2).map(|b| b.0).collect();
    assert_eq!(all[0], (FILE_HEADER, 1), "a section header first");
    assert!(frames.len() > 2000, "{} frames", frames.len());
    let n = frames.len();
    let path = scratch("corrupt.rec");

    let (code, err, out) = replay(&path, &rec);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(last_json(&out)["cycles"], n as u64);

    // A bad length at frame 1000, and one in the last frame running past the end of the file
    // (which version 3 replayed as a cut-off tail, exit 0): the header checksum finds both.
    for k in [1000, n - 1] {
        let mut b = rec.clone();
        let at = frames[k];
        b[at + 1..at + 5].copy_from_slice(&60_000u32.to_le_bytes());
        let (code, err, _) = replay(&path, &b);
        assert_eq!(code, Some(2), "{err}");
        let want = format!(
            "block {} (the block after frame {}, byte {at})",
            k + 1,
            k - 1
        );
        assert!(
            err.contains(&want) && err.contains("header checksum"),
            "{err}"
        );
    }

    // A flipped bit inside frame 1000: its checksum names it.
    let mut b = rec.clone();
    let at = frames[1000];
    b[at + BLOCK_HEADER + 40] ^= 0x04;
    let (code, err, _) = replay(&path, &b);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains(&format!("frame 1000, byte {at}")) && err.contains("checksum mismatch"),
        "{err}"
    );

    // An interrupted recording: the last frame cut short. A warning with its offset; the
    // complete frames replayed and compared.
    let last = frames[n - 1];
    let (code, err, out) = replay(&path, &rec[..last + BLOCK_HEADER + 5]);
    assert_eq!(code, Some(0), "{err}");
    assert!(
        err.contains("warning")
            && err.contains(&format!("byte {last}"))
            && err.contains("cut short"),
        "{err}"
    );
    let v = last_json(&out);
    assert_eq!(
        (v["cycles"].as_u64(), v["identical"].as_bool()),
        (Some(n as u64 - 1), Some(true))
    );

    // Not a record, an old format, an empty file: exit 2, said plainly.
    let mut b = rec.clone();
    b[..6].copy_from_slice(b"ONBRAC");
    let (code, err, _) = replay(&path, &b);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("not an onboard record") && err.contains("ONBREC"),
        "{err}"
    );
    let mut b = rec.clone();
    b[6..8].copy_from_slice(&3u16.to_le_bytes());
    let (code, err, _) = replay(&path, &b);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("format version 3") && err.contains("older"),
        "{err}"
    );
    let (code, err, _) = replay(&path, b"");
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("empty"), "{err}");

    // Nothing to compare (the first frame cut short, or no frame) is never "bit-identical".
    for cut in [frames[0] + 7, frames[0]] {
        let (code, err, _) = replay(&path, &rec[..cut]);
        assert_eq!(code, Some(2), "{err}");
        assert!(
            err.contains("nothing to replay") && !err.contains("identical"),
            "{err}"
        );
    }
    for p in [src, path] {
        let _ = std::fs::remove_file(p);
    }
}
