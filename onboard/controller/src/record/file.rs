//! The record file: header and length-prefixed frames.

use std::fs::File;
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::codec::MAX_FRAME;
use crate::ugv::UgvTaskConfig;

const MAGIC: &[u8; 6] = b"ONBREC";
/// 2: frames carry the WiFi readings, the radio samples and the DoA reports.
const VERSION: u16 = 2;
/// Headers beyond this are not ours (a config with 16 goals is a few kB).
const MAX_HEADER: usize = 1 << 20;

/// What a record needs to rebuild the tasks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordHeader {
    /// The mission's name.
    pub mission: String,
    /// The world's seed.
    pub seed: u64,
    /// The task configuration.
    pub tasks: UgvTaskConfig,
}

/// Why a record could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// File-system error.
    #[error("{}: {reason}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// Not a record of ours, or of another version.
    #[error("{}: not an onboard record: {reason}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// A frame does not decode.
    #[error("{}: frame {frame} (byte {offset}): {reason}", path.display())]
    Frame {
        /// The file.
        path: PathBuf,
        /// Frame index.
        frame: u64,
        /// Byte offset of the frame in the file.
        offset: u64,
        /// Why.
        reason: String,
    },
}

/// Writes a record.
pub struct RecordWriter {
    out: BufWriter<File>,
    path: PathBuf,
    frames: u64,
}

impl RecordWriter {
    /// Creates `path` and writes the header.
    pub fn create(path: &Path, header: &RecordHeader) -> Result<Self, RecordError> {
        let io = |e: std::io::Error| RecordError::Io {
            path: path.to_path_buf(),
            reason: e.to_string(),
        };
        let file = File::create(path).map_err(io)?;
        let mut out = BufWriter::with_capacity(1 << 20, file);
        let json = serde_json::to_vec(header).map_err(|e| RecordError::Format {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        out.write_all(MAGIC).map_err(io)?;
        out.write_all(&VERSION.to_le_bytes()).map_err(io)?;
        out.write_all(&(json.len() as u32).to_le_bytes())
            .map_err(io)?;
        out.write_all(&json).map_err(io)?;
        Ok(Self {
            out,
            path: path.to_path_buf(),
            frames: 0,
        })
    }

    /// Appends a frame.
    pub fn write_frame(&mut self, frame: &[u8]) -> Result<(), RecordError> {
        let io = |e: std::io::Error| RecordError::Io {
            path: self.path.clone(),
            reason: e.to_string(),
        };
        self.out
            .write_all(&(frame.len() as u32).to_le_bytes())
            .map_err(io)?;
        self.out.write_all(frame).map_err(io)?;
        self.frames += 1;
        Ok(())
    }

    /// Frames written.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Flushes everything to the file.
    pub fn finish(mut self) -> Result<u64, RecordError> {
        self.out.flush().map_err(|e| RecordError::Io {
            path: self.path.clone(),
            reason: e.to_string(),
        })?;
        Ok(self.frames)
    }
}

/// Reads a record.
pub struct RecordReader {
    /// The header.
    pub header: RecordHeader,
    bytes: Vec<u8>,
    at: usize,
    frame: u64,
    path: PathBuf,
}

impl RecordReader {
    /// Opens `path` and reads its header.
    pub fn open(path: &Path) -> Result<Self, RecordError> {
        let mut bytes = Vec::new();
        File::open(path)
            .and_then(|mut f| f.read_to_end(&mut bytes))
            .map_err(|e| RecordError::Io {
                path: path.to_path_buf(),
                reason: e.to_string(),
            })?;
        Self::from_bytes(path, bytes)
    }

    /// Parses a record held in memory (`path` names it in errors).
    pub fn from_bytes(path: &Path, bytes: Vec<u8>) -> Result<Self, RecordError> {
        let format = |reason: String| RecordError::Format {
            path: path.to_path_buf(),
            reason,
        };
        if bytes.len() < 12 || &bytes[..6] != MAGIC {
            return Err(format("missing ONBREC magic".into()));
        }
        let version = u16::from_le_bytes([bytes[6], bytes[7]]);
        if version != VERSION {
            return Err(format(format!(
                "format version {version}, this build reads {VERSION}"
            )));
        }
        let len = u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize;
        if len > MAX_HEADER || 12 + len > bytes.len() {
            return Err(format(format!("header length {len} does not fit the file")));
        }
        let header: RecordHeader = serde_json::from_slice(&bytes[12..12 + len])
            .map_err(|e| format(format!("header: {e}")))?;
        Ok(Self {
            header,
            bytes,
            at: 12 + len,
            frame: 0,
            path: path.to_path_buf(),
        })
    }

    /// The next frame's bytes; `Ok(None)` at the end; an error for a truncated or oversized frame.
    pub fn next_frame(&mut self) -> Result<Option<&[u8]>, RecordError> {
        if self.at == self.bytes.len() {
            return Ok(None);
        }
        let offset = self.at as u64;
        let err = |reason: &str| RecordError::Frame {
            path: self.path.clone(),
            frame: self.frame,
            offset,
            reason: reason.to_string(),
        };
        let Some(len_bytes) = self.bytes.get(self.at..self.at + 4) else {
            return Err(err("truncated length (the run was cut short)"));
        };
        let len =
            u32::from_le_bytes([len_bytes[0], len_bytes[1], len_bytes[2], len_bytes[3]]) as usize;
        if len > MAX_FRAME {
            return Err(err("frame longer than any encoder writes"));
        }
        let start = self.at + 4;
        if start + len > self.bytes.len() {
            return Err(err("truncated frame (the run was cut short)"));
        }
        self.at = start + len;
        self.frame += 1;
        Ok(Some(&self.bytes[start..start + len]))
    }

    /// Frames read so far.
    pub fn frames_read(&self) -> u64 {
        self.frame
    }
}
