//! The record file's bytes.
//!
//! ```text
//! file    = magic "ONBREC" · version u16 · block*
//! block   = tag u8 · length u32 · crc32 u32 (of the payload) · crc32 u32 (of the 9 bytes
//!           before it) · payload
//! tag 1   = section header: JSON of `SectionHeader` (a run or phase: its graph)
//! tag 2   = frame: cycle u64 · now_ns u64 · value* (the section's sources, then its sinks)
//! value   = written u8 · length u32 · postcard bytes
//! ```
//!
//! Little-endian throughout. Every block carries a CRC-32 of its payload, so a flipped bit is
//! found and named by block and byte offset, and a CRC-32 of its own header, so a damaged length
//! is found before it is believed: only a block whose header checks out and whose payload runs
//! into the end of the file is an interrupted recording (a warning); anything else wrong is
//! corruption (an error).

use serde::{Deserialize, Serialize};

use crate::graph::GraphDescription;

/// The file's first bytes.
pub const MAGIC: &[u8; 6] = b"ONBREC";

/// 4: sections of any task graph, blocks with checksummed payloads and headers (3 had no header
/// checksum: a damaged length near the end passed for a cut-off tail).
pub const VERSION: u16 = 4;

/// Bytes before the first block.
pub const FILE_HEADER_LEN: usize = 8;

/// Bytes of a block's tag, length and two checksums.
pub const BLOCK_HEADER_LEN: usize = 13;

/// Bytes of a block header covered by its own checksum (tag, length, payload checksum).
const CHECKED_HEADER_LEN: usize = 9;

/// The largest frame payload: every source and sink of a cycle (a full plan is 8 kB).
pub const MAX_FRAME: usize = 64 * 1024;

/// The largest section header (a graph's JSON is a few kB).
pub const MAX_SECTION: usize = 1 << 20;

/// A section header block.
pub const TAG_SECTION: u8 = 1;

/// A frame block.
pub const TAG_FRAME: u8 = 2;

/// What one section (a run, or a phase of one) recorded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SectionHeader {
    /// The mission's name.
    pub mission: String,
    /// Which run or phase (`rcamp/survey`, `doa_reference`...).
    pub run: String,
    /// The world's seed.
    pub seed: u64,
    /// The robot's name.
    pub robot: String,
    /// The graph.
    pub graph: GraphDescription,
}

/// The 8 bytes that start a record file.
pub fn file_header() -> [u8; FILE_HEADER_LEN] {
    let mut h = [0u8; FILE_HEADER_LEN];
    h[..6].copy_from_slice(MAGIC);
    h[6..].copy_from_slice(&VERSION.to_le_bytes());
    h
}

/// A block's header for `payload`.
pub fn block_header(tag: u8, payload: &[u8]) -> [u8; BLOCK_HEADER_LEN] {
    let mut h = [0u8; BLOCK_HEADER_LEN];
    h[0] = tag;
    h[1..5].copy_from_slice(&(payload.len() as u32).to_le_bytes());
    h[5..9].copy_from_slice(&crc32fast::hash(payload).to_le_bytes());
    seal_header(&mut h);
    h
}

/// Writes the checksum of a block header's first bytes into its last four.
fn seal_header(h: &mut [u8]) {
    let crc = crc32fast::hash(&h[..CHECKED_HEADER_LEN]);
    h[CHECKED_HEADER_LEN..BLOCK_HEADER_LEN].copy_from_slice(&crc.to_le_bytes());
}

/// A block header's fields, when its own checksum holds: (tag, payload length, payload CRC).
pub fn parse_block_header(h: &[u8; BLOCK_HEADER_LEN]) -> Option<(u8, usize, u32)> {
    let want = u32::from_le_bytes([h[9], h[10], h[11], h[12]]);
    if crc32fast::hash(&h[..CHECKED_HEADER_LEN]) != want {
        return None;
    }
    let len = u32::from_le_bytes([h[1], h[2], h[3], h[4]]) as usize;
    Some((h[0], len, u32::from_le_bytes([h[5], h[6], h[7], h[8]])))
}

/// Recomputes the checksums of every block of a record file in place (tests and fuzzing use it
/// to reach the decoding behind the checksums); a cut-short tail gets its header's only.
pub fn reseal(file: &mut [u8]) {
    let mut at = FILE_HEADER_LEN;
    while at + BLOCK_HEADER_LEN <= file.len() {
        let len =
            u32::from_le_bytes([file[at + 1], file[at + 2], file[at + 3], file[at + 4]]) as usize;
        let start = at + BLOCK_HEADER_LEN;
        let Some(end) = start.checked_add(len).filter(|&e| e <= file.len()) else {
            // Cut short: its header still checks out, so the fuzzer reaches the tail's handling.
            seal_header(&mut file[at..start]);
            return;
        };
        let crc = crc32fast::hash(&file[start..end]);
        file[at + 5..at + 9].copy_from_slice(&crc.to_le_bytes());
        seal_header(&mut file[at..start]);
        at = end;
    }
}

/// Encodes frames into a buffer allocated once: no allocation per cycle.
pub struct FrameEncoder {
    buf: Box<[u8]>,
    len: usize,
    overflow: bool,
}

impl Default for FrameEncoder {
    fn default() -> Self {
        Self {
            buf: vec![0u8; BLOCK_HEADER_LEN + MAX_FRAME].into_boxed_slice(),
            len: 0,
            overflow: false,
        }
    }
}

impl FrameEncoder {
    /// Starts the frame of cycle `cycle` at `now_ns`.
    pub fn begin(&mut self, cycle: u64, now_ns: u64) {
        self.len = BLOCK_HEADER_LEN;
        self.overflow = false;
        self.put(&cycle.to_le_bytes());
        self.put(&now_ns.to_le_bytes());
    }

    fn put(&mut self, bytes: &[u8]) {
        match self.buf.get_mut(self.len..self.len + bytes.len()) {
            Some(dst) => {
                dst.copy_from_slice(bytes);
                self.len += bytes.len();
            }
            None => self.overflow = true,
        }
    }

    /// Appends one value: `encode` writes its bytes into the slice it is given and returns how
    /// many it used, or `None` when they do not fit.
    pub fn value(&mut self, written: bool, encode: impl FnOnce(&mut [u8]) -> Option<usize>) {
        let at = self.len;
        self.put(&[u8::from(written)]);
        self.put(&0u32.to_le_bytes());
        if self.overflow {
            return;
        }
        let start = self.len;
        match encode(&mut self.buf[start..]) {
            Some(n) => {
                self.buf[at + 1..at + 5].copy_from_slice(&(n as u32).to_le_bytes());
                self.len += n;
            }
            None => self.overflow = true,
        }
    }

    /// Ends the frame: the whole block (header and payload), or `None` when a value did not fit
    /// in [`MAX_FRAME`].
    pub fn finish(&mut self) -> Option<&[u8]> {
        if self.overflow {
            return None;
        }
        let header = block_header(TAG_FRAME, &self.buf[BLOCK_HEADER_LEN..self.len]);
        self.buf[..BLOCK_HEADER_LEN].copy_from_slice(&header);
        Some(&self.buf[..self.len])
    }
}

/// One value of a decoded frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Value<'a> {
    /// Whether its slot was written in that cycle.
    pub written: bool,
    /// Its postcard bytes.
    pub bytes: &'a [u8],
}

/// A frame's cycle, time and values.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FrameView<'a> {
    /// Cycle number.
    pub cycle: u64,
    /// Controller time, ns.
    pub now_ns: u64,
    rest: &'a [u8],
}

impl<'a> FrameView<'a> {
    /// Parses a frame payload; `None` when its first 16 bytes are missing.
    pub fn parse(payload: &'a [u8]) -> Option<Self> {
        let cycle = u64::from_le_bytes(payload.get(0..8)?.try_into().ok()?);
        let now_ns = u64::from_le_bytes(payload.get(8..16)?.try_into().ok()?);
        Some(Self {
            cycle,
            now_ns,
            rest: &payload[16..],
        })
    }

    /// The next value; `Err` when the bytes end inside one.
    pub fn next_value(&mut self) -> Result<Option<Value<'a>>, &'static str> {
        if self.rest.is_empty() {
            return Ok(None);
        }
        let head = self.rest.get(..5).ok_or("a value's header is cut short")?;
        let written = match head[0] {
            0 => false,
            1 => true,
            _ => return Err("a value's written flag is neither 0 nor 1"),
        };
        let n = u32::from_le_bytes([head[1], head[2], head[3], head[4]]) as usize;
        let bytes = self
            .rest
            .get(5..5 + n)
            .ok_or("a value runs past its frame")?;
        self.rest = &self.rest[5 + n..];
        Ok(Some(Value { written, bytes }))
    }

    /// True when every value was read.
    pub fn at_end(&self) -> bool {
        self.rest.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_frame_round_trips_and_its_checksum_covers_the_payload() {
        let mut e = FrameEncoder::default();
        e.begin(42, 7_000);
        e.value(true, |b| {
            b[..3].copy_from_slice(&[1, 2, 3]);
            Some(3)
        });
        e.value(false, |_| Some(0));
        let block = e.finish().expect("fits").to_vec();
        assert_eq!(block[0], TAG_FRAME);
        let payload = &block[BLOCK_HEADER_LEN..];
        assert_eq!(block_header(TAG_FRAME, payload), block[..BLOCK_HEADER_LEN]);
        let mut f = FrameView::parse(payload).expect("parses");
        assert_eq!((f.cycle, f.now_ns), (42, 7_000));
        assert_eq!(
            f.next_value(),
            Ok(Some(Value {
                written: true,
                bytes: &[1, 2, 3]
            }))
        );
        assert_eq!(
            f.next_value().map(|v| v.map(|v| v.written)),
            Ok(Some(false))
        );
        assert!(f.at_end());
        let mut flipped = payload.to_vec();
        flipped[17] ^= 1;
        assert_ne!(block_header(TAG_FRAME, &flipped), block[..BLOCK_HEADER_LEN]);
    }

    #[test]
    fn a_value_too_large_for_a_frame_is_refused_not_truncated() {
        let mut e = FrameEncoder::default();
        e.begin(0, 0);
        e.value(true, |b| (b.len() > MAX_FRAME).then_some(MAX_FRAME + 1));
        assert!(e.finish().is_none());
        let mut v = FrameView::parse(&[0u8; 16]).expect("parses");
        assert_eq!(v.next_value(), Ok(None));
        let mut cut = FrameView::parse(&[0u8; 19]).expect("parses");
        assert!(cut.next_value().is_err());
    }
}
