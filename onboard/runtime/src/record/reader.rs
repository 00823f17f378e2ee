//! Reading a record block by block, checking every checksum.

use std::path::{Path, PathBuf};

use super::format::{
    BLOCK_HEADER_LEN, FILE_HEADER_LEN, MAGIC, MAX_FRAME, MAX_SECTION, SectionHeader, TAG_FRAME,
    TAG_SECTION, VERSION,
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
    /// A block is corrupt: named by block number and byte offset.
    #[error("{}: block {block} (byte {offset}): {reason}", path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// Block number from 0 (section headers and frames together).
        block: u64,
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
    last_offset: u64,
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
        if bytes.len() < FILE_HEADER_LEN || &bytes[..6] != MAGIC {
            return Err(format("it does not start with ONBREC".into()));
        }
        let version = u16::from_le_bytes([bytes[6], bytes[7]]);
        if version != VERSION {
            return Err(format(format!(
                "format version {version}; this build reads version {VERSION}"
            )));
        }
        Ok(Self {
            path: path.to_path_buf(),
            bytes,
            at: FILE_HEADER_LEN,
            block: 0,
            last_offset: 0,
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

    /// The next block; `Ok(None)` at the end (or at a cut-short last block, see
    /// [`Self::truncated`]); an error for a corrupt block anywhere.
    pub fn next_block(&mut self) -> Result<Option<Block<'_>>, RecordReadError> {
        if self.at >= self.bytes.len() || self.truncated.is_some() {
            return Ok(None);
        }
        let offset = self.at as u64;
        let block = self.block;
        let corrupt = |reason: String| RecordReadError::Corrupt {
            path: self.path.clone(),
            block,
            offset,
            reason,
        };
        let rest = &self.bytes[self.at..];
        if rest.len() < BLOCK_HEADER_LEN {
            self.truncated = Some(format!(
                "block {block} (byte {offset}): its header is cut short (the recording was interrupted)"
            ));
            return Ok(None);
        }
        let tag = rest[0];
        let len = u32::from_le_bytes([rest[1], rest[2], rest[3], rest[4]]) as usize;
        let crc = u32::from_le_bytes([rest[5], rest[6], rest[7], rest[8]]);
        let max = match tag {
            TAG_SECTION => MAX_SECTION,
            TAG_FRAME => MAX_FRAME,
            t => return Err(corrupt(format!("unknown block tag {t}"))),
        };
        if len > max {
            return Err(corrupt(format!(
                "length {len} is over the {max} bytes any writer writes"
            )));
        }
        let Some(payload) = rest.get(BLOCK_HEADER_LEN..BLOCK_HEADER_LEN + len) else {
            self.truncated = Some(format!(
                "block {block} (byte {offset}): cut short after {} of {len} bytes (the recording was interrupted)",
                rest.len() - BLOCK_HEADER_LEN
            ));
            return Ok(None);
        };
        if crc32fast::hash(payload) != crc {
            return Err(corrupt(
                "checksum mismatch: the block's bytes changed".into(),
            ));
        }
        self.at += BLOCK_HEADER_LEN + len;
        self.block += 1;
        self.last_offset = offset;
        match tag {
            TAG_SECTION => {
                let h: SectionHeader = serde_json::from_slice(payload)
                    .map_err(|e| corrupt(format!("section header: {e}")))?;
                Ok(Some(Block::Section(h)))
            }
            _ => {
                let start = self.at - len;
                Ok(Some(Block::Frame(&self.bytes[start..self.at])))
            }
        }
    }

    /// The error for a frame that checks out but does not decode, naming the block just read.
    pub fn corrupt_last(&self, reason: String) -> RecordReadError {
        RecordReadError::Corrupt {
            path: self.path.clone(),
            block: self.block.saturating_sub(1),
            offset: self.last_offset,
            reason,
        }
    }
}
