//! Reading a record block by block, checking every checksum.

use std::path::{Path, PathBuf};

use super::format::{
    BLOCK_HEADER_LEN, FILE_HEADER_LEN, MAGIC, MAX_FRAME, MAX_SECTION, SectionHeader, TAG_FRAME,
    TAG_SECTION, VERSION, parse_block_header,
};

/// Why a record cannot be read (beyond its last complete block, which is only a warning).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RecordReadError {
    /// The file cannot be read.
    #[error("{}: cannot read: {reason}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// Not a record, or a record of another format version.
    #[error("{}: not an onboard record: {reason}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// The record reads but holds no complete frame: nothing can be compared.
    #[error("{}: nothing to replay: {reason}", path.display())]
    Empty {
        /// The file.
        path: PathBuf,
        /// Why (no section, no frame, or the first frame cut short).
        reason: String,
    },
    /// A block is corrupt: named by block number, what it holds and its byte offset.
    #[error("{}: block {block} ({what}, byte {offset}): {reason}", path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// Block number from 0 (section headers and frames together).
        block: u64,
        /// Which block it is, as far as the reader got: `frame 1000` (frames counted from 0
        /// over the whole file) or `section header 1`.
        what: String,
        /// Byte offset of the block in the file.
        offset: u64,
        /// Why.
        reason: String,
    },
}

/// One block of a record.
#[derive(Debug, Clone, PartialEq)]
pub enum Block<'a> {
    /// A section starts.
    Section(SectionHeader),
    /// A frame's payload.
    Frame(&'a [u8]),
}

/// A record held in memory, read block by block.
pub struct RecordReader {
    path: PathBuf,
    bytes: Vec<u8>,
    at: usize,
    block: u64,
    frames: u64,
    sections: u64,
    last_offset: u64,
    last_what: String,
    truncated: Option<String>,
}

impl RecordReader {
    /// Reads `path` and checks its file header.
    pub fn open(path: &Path) -> Result<Self, RecordReadError> {
        let bytes = std::fs::read(path).map_err(|e| RecordReadError::Io {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        Self::from_bytes(path, bytes)
    }

    /// A record held in memory (`path` names it in errors).
    pub fn from_bytes(path: &Path, bytes: Vec<u8>) -> Result<Self, RecordReadError> {
        let format = |reason: String| RecordReadError::Format {
            path: path.to_path_buf(),
            reason,
        };
        if bytes.is_empty() {
            return Err(format("the file is empty".into()));
        }
        if bytes.len() < FILE_HEADER_LEN || &bytes[..6] != MAGIC {
            return Err(format("it does not start with ONBREC".into()));
        }
        let version = u16::from_le_bytes([bytes[6], bytes[7]]);
        if version != VERSION {
            let age = if version < VERSION {
                "an older"
            } else {
                "a newer"
            };
            return Err(format(format!(
                "format version {version}, written by {age} build; this build reads only \
                 version {VERSION} (record the run again)"
            )));
        }
        Ok(Self {
            path: path.to_path_buf(),
            bytes,
            at: FILE_HEADER_LEN,
            block: 0,
            frames: 0,
            sections: 0,
            last_offset: 0,
            last_what: String::new(),
            truncated: None,
        })
    }

    /// Why the record ends early, when its last block is cut short (an interrupted recording).
    pub fn truncated(&self) -> Option<&str> {
        self.truncated.as_deref()
    }

    /// Blocks read so far.
    pub fn blocks_read(&self) -> u64 {
        self.block
    }

    /// The file's name in errors.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Frames read so far.
    pub fn frames_read(&self) -> u64 {
        self.frames
    }

    /// The next block; `Ok(None)` at the end (or at a cut-short last block, see
    /// [`Self::truncated`]); an error for a corrupt block anywhere.
    pub fn next_block(&mut self) -> Result<Option<Block<'_>>, RecordReadError> {
        if self.at >= self.bytes.len() || self.truncated.is_some() {
            return Ok(None);
        }
        let offset = self.at as u64;
        let block = self.block;
        let rest = &self.bytes[self.at..];
        let Some(head) = rest.first_chunk::<BLOCK_HEADER_LEN>() else {
            self.truncated = Some(format!(
                "the file ends inside the header of block {block} at byte {offset}, after {} \
                 complete frames (the recording was interrupted)",
                self.frames
            ));
            return Ok(None);
        };
        // Named by what the reader expects next; a damaged header cannot say what it was.
        let (tag, len, crc) = match parse_block_header(head) {
            Some(h) => h,
            None => {
                return Err(self.corrupt(
                    block,
                    offset,
                    format!("the block after {}", self.described_so_far()),
                    "header checksum mismatch: its tag or length changed".into(),
                ));
            }
        };
        let what = match tag {
            TAG_SECTION => format!("section header {}", self.sections),
            TAG_FRAME => format!("frame {}", self.frames),
            t => format!("a block of unknown tag {t}"),
        };
        let max = match tag {
            TAG_SECTION => MAX_SECTION,
            TAG_FRAME => MAX_FRAME,
            t => return Err(self.corrupt(block, offset, what, format!("unknown block tag {t}"))),
        };
        if len > max {
            return Err(self.corrupt(
                block,
                offset,
                what,
                format!("length {len} is over the {max} bytes any writer writes"),
            ));
        }
        let Some(payload) = rest.get(BLOCK_HEADER_LEN..BLOCK_HEADER_LEN + len) else {
            // The header checks out, so the length is the writer's: the file stops inside the
            // block, as it does when the recording is interrupted.
            self.truncated = Some(format!(
                "{what} (block {block} at byte {offset}) is cut short after {} of its {len} \
                 bytes, after {} complete frames (the recording was interrupted)",
                rest.len() - BLOCK_HEADER_LEN,
                self.frames
            ));
            return Ok(None);
        };
        if crc32fast::hash(payload) != crc {
            return Err(self.corrupt(
                block,
                offset,
                what,
                "checksum mismatch: the block's bytes changed".into(),
            ));
        }
        self.at += BLOCK_HEADER_LEN + len;
        self.block += 1;
        self.last_offset = offset;
        self.last_what = what;
        match tag {
            TAG_SECTION => {
                self.sections += 1;
                let payload = &self.bytes[self.at - len..self.at];
                let h: SectionHeader = serde_json::from_slice(payload)
                    .map_err(|e| self.corrupt_last(format!("section header: {e}")))?;
                Ok(Some(Block::Section(h)))
            }
            _ => {
                self.frames += 1;
                let start = self.at - len;
                Ok(Some(Block::Frame(&self.bytes[start..self.at])))
            }
        }
    }

    fn described_so_far(&self) -> String {
        if self.block == 0 {
            "the file header".into()
        } else {
            self.last_what.clone()
        }
    }

    fn corrupt(&self, block: u64, offset: u64, what: String, reason: String) -> RecordReadError {
        RecordReadError::Corrupt {
            path: self.path.clone(),
            block,
            what,
            offset,
            reason,
        }
    }

    /// The error for a frame that checks out but does not decode, naming the block just read.
    pub fn corrupt_last(&self, reason: String) -> RecordReadError {
        self.corrupt(
            self.block.saturating_sub(1),
            self.last_offset,
            self.last_what.clone(),
            reason,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::GraphDescription;
    use crate::record::format::{FrameEncoder, block_header, file_header};

    const FRAMES: usize = 50;

    /// A record of one section and [`FRAMES`] frames, and each frame's byte offset.
    fn record() -> (Vec<u8>, Vec<usize>) {
        let header = SectionHeader {
            mission: "m".into(),
            run: "r".into(),
            seed: 1,
            robot: "ugv1".into(),
            graph: GraphDescription {
                period_ns: 10_000_000,
                tasks: Vec::new(),
                sources: Vec::new(),
                sinks: Vec::new(),
            },
        };
        let mut out = file_header().to_vec();
        let json = serde_json::to_vec(&header).expect("json");
        out.extend_from_slice(&block_header(TAG_SECTION, &json));
        out.extend_from_slice(&json);
        let mut offsets = Vec::new();
        let mut e = FrameEncoder::default();
        for k in 0..FRAMES as u64 {
            e.begin(k, k * 10_000_000);
            e.value(true, |b| {
                b[..4].copy_from_slice(&(k as u32).to_le_bytes());
                Some(4)
            });
            offsets.push(out.len());
            out.extend_from_slice(e.finish().expect("fits"));
        }
        (out, offsets)
    }

    /// Reads every block: the frames read, or the error.
    fn read_all(bytes: Vec<u8>) -> (Result<u64, RecordReadError>, Option<String>) {
        let mut r = match RecordReader::from_bytes(Path::new("rec.bin"), bytes) {
            Ok(r) => r,
            Err(e) => return (Err(e), None),
        };
        loop {
            match r.next_block() {
                Ok(Some(_)) => {}
                Ok(None) => return (Ok(r.frames_read()), r.truncated().map(str::to_string)),
                Err(e) => return (Err(e), r.truncated().map(str::to_string)),
            }
        }
    }

    fn corrupt_at(bytes: Vec<u8>) -> (String, String, u64) {
        match read_all(bytes).0 {
            Err(RecordReadError::Corrupt {
                what,
                offset,
                reason,
                ..
            }) => (what, reason, offset),
            other => panic!("not corruption: {other:?}"),
        }
    }

    #[test]
    fn a_whole_record_reads_every_frame() {
        assert_eq!(read_all(record().0), (Ok(FRAMES as u64), None));
    }

    #[test]
    fn a_bad_length_anywhere_is_corruption_naming_frame_and_offset() {
        let (good, at) = record();
        // Lengths that run past the end of the file, inside it, and over the limit; in the
        // middle and in the last frame (version 3 took the first and last for a cut-off tail).
        for k in [0, 20, FRAMES - 2, FRAMES - 1] {
            for len in [100_000u32, 60_000, 7, u32::MAX] {
                let mut b = good.clone();
                b[at[k] + 1..at[k] + 5].copy_from_slice(&len.to_le_bytes());
                let (what, reason, offset) = corrupt_at(b);
                let before = match k {
                    0 => "section header 0".to_string(),
                    k => format!("frame {}", k - 1),
                };
                assert_eq!(what, format!("the block after {before}"));
                assert!(reason.contains("header checksum"), "{reason}");
                assert_eq!(offset, at[k] as u64);
            }
        }
    }

    #[test]
    fn a_flipped_bit_inside_a_frame_is_found_by_its_checksum() {
        let (good, at) = record();
        for k in [0, 17, FRAMES - 1] {
            for byte in [at[k] + BLOCK_HEADER_LEN, at[k] + BLOCK_HEADER_LEN + 20] {
                let mut b = good.clone();
                b[byte] ^= 0x08;
                let (what, reason, offset) = corrupt_at(b);
                assert_eq!(what, format!("frame {k}"));
                assert!(reason.contains("checksum mismatch"), "{reason}");
                assert_eq!(offset, at[k] as u64);
            }
        }
        // A flipped bit in a header's checksum field itself is found too.
        let mut b = good.clone();
        b[at[5] + 12] ^= 0x80;
        assert!(corrupt_at(b).1.contains("header checksum"));
    }

    #[test]
    fn a_cut_off_tail_is_a_warning_with_the_frames_before_it() {
        let (good, at) = record();
        let last = at[FRAMES - 1];
        for cut in [
            good.len() - 1,
            last + BLOCK_HEADER_LEN + 3,
            last + 5,
            last + 1,
        ] {
            let (frames, tail) = read_all(good[..cut].to_vec());
            assert_eq!(frames, Ok(FRAMES as u64 - 1), "cut at {cut}");
            let tail = tail.expect("a warning");
            assert!(
                tail.contains(&format!("byte {last}")) && tail.contains("49 complete frames"),
                "{tail}"
            );
        }
        // Cut exactly between two blocks: a shorter record, nothing to warn about.
        assert_eq!(
            read_all(good[..last].to_vec()),
            (Ok(FRAMES as u64 - 1), None)
        );
    }

    #[test]
    fn a_bad_file_header_and_an_empty_file_are_refused_clearly() {
        let (good, _) = record();
        let format_reason = |b: Vec<u8>| match read_all(b).0 {
            Err(RecordReadError::Format { reason, .. }) => reason,
            other => panic!("not a format error: {other:?}"),
        };
        assert!(format_reason(Vec::new()).contains("empty"));
        let mut magic = good.clone();
        magic[0] = b'X';
        assert!(format_reason(magic).contains("ONBREC"));
        let mut old = good.clone();
        old[6..8].copy_from_slice(&3u16.to_le_bytes());
        let r = format_reason(old);
        assert!(
            r.contains("version 3") && r.contains("older") && r.contains("version 4"),
            "{r}"
        );
        assert!(format_reason(good[..5].to_vec()).contains("ONBREC"));
        // A damaged section header is corruption of block 0.
        let mut sec = good;
        sec[FILE_HEADER_LEN + BLOCK_HEADER_LEN + 2] ^= 1;
        let (what, reason, offset) = corrupt_at(sec);
        assert_eq!((what.as_str(), offset), ("section header 0", 8));
        assert!(reason.contains("checksum"), "{reason}");
    }
}
