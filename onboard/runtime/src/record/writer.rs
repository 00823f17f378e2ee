//! Writing a record: blocks go through a byte ring to a writer thread, so the loop never touches
//! the file system. Section headers are written between runs (they may allocate); frames are
//! pushed by the loop without blocking or allocating, and a full ring drops the frame and counts
//! it (lock-step runners wait for room instead, so they lose none).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use rtrb::{Consumer, Producer, RingBuffer};

use super::format::{
    BLOCK_HEADER_LEN, MAX_FRAME, MAX_SECTION, SectionHeader, TAG_SECTION, block_header, file_header,
};
use ipc::helper::{Helper, Step, StopRequest};

/// Bytes in flight to the writer: 4 MB, about 4 s of 1 kHz cycles of the UGV graph (plans are
/// rare), several seconds of a lock-step run between the writer's wake-ups.
const RING_BYTES: usize = 4 << 20;

/// Why a record could not be written.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{}: {reason}", path.display())]
pub struct RecordWriteError {
    /// The file.
    pub path: PathBuf,
    /// Why.
    pub reason: String,
}

/// What was written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RecordSummary {
    /// Frames written.
    pub frames: u64,
    /// Frames dropped because the writer fell behind (0 in lock-step).
    pub dropped: u64,
    /// Sections written.
    pub sections: u64,
}

/// A record being written.
pub struct RecordSink {
    path: PathBuf,
    ring: Producer<u8>,
    helper: Helper,
    error: Arc<Mutex<Option<String>>>,
    frames: u64,
    dropped: u64,
    sections: u64,
}

impl RecordSink {
    /// Creates `path` (refusing to start when it cannot be created) and starts the writer.
    pub fn create(path: &Path) -> Result<Self, RecordWriteError> {
        let err = |reason: String| RecordWriteError {
            path: path.to_path_buf(),
            reason,
        };
        let file = File::create(path).map_err(|e| err(format!("cannot create: {e}")))?;
        let mut out = BufWriter::with_capacity(1 << 20, file);
        out.write_all(&file_header())
            .map_err(|e| err(format!("cannot write: {e}")))?;
        let (ring, mut rx): (Producer<u8>, Consumer<u8>) = RingBuffer::new(RING_BYTES);
        let error = Arc::new(Mutex::new(None::<String>));
        let error2 = error.clone();
        let helper = Helper::spawn(
            "record-writer",
            move || Ok(out),
            move |out: &mut BufWriter<File>, stop: &StopRequest| {
                let n = rx.slots();
                if n > 0 {
                    match rx.read_chunk(n) {
                        Ok(chunk) => {
                            let (a, b) = chunk.as_slices();
                            let r = out.write_all(a).and_then(|()| out.write_all(b));
                            chunk.commit_all();
                            if let Err(e) = r {
                                fail(&error2, format!("cannot write: {e}"));
                                return Step::Done;
                            }
                            Step::Busy
                        }
                        Err(_) => Step::Busy,
                    }
                } else if stop.requested() {
                    if let Err(e) = out.flush() {
                        fail(&error2, format!("cannot write: {e}"));
                    }
                    Step::Done
                } else {
                    Step::Idle(Duration::from_micros(500))
                }
            },
        )
        .map_err(err)?;
        Ok(Self {
            path: path.to_path_buf(),
            ring,
            helper,
            error,
            frames: 0,
            dropped: 0,
            sections: 0,
        })
    }

    /// Starts a section (outside the loop: waits for room).
    pub fn begin_section(&mut self, header: &SectionHeader) -> Result<(), RecordWriteError> {
        let json = serde_json::to_vec(header).map_err(|e| RecordWriteError {
            path: self.path.clone(),
            reason: format!("section header: {e}"),
        })?;
        if json.len() > MAX_SECTION {
            return Err(RecordWriteError {
                path: self.path.clone(),
                reason: format!("section header of {} bytes is too large", json.len()),
            });
        }
        let head = block_header(TAG_SECTION, &json);
        self.wait_for_room(head.len() + json.len());
        self.push(&head);
        self.push(&json);
        self.helper.wake();
        self.sections += 1;
        Ok(())
    }

    fn push(&mut self, bytes: &[u8]) -> bool {
        self.ring.push_entire_slice(bytes).is_ok()
    }

    /// Hands a whole frame block to the writer without blocking or allocating; false when the
    /// ring is full (the frame is dropped and counted).
    pub fn push_frame(&mut self, block: &[u8]) -> bool {
        let ok = self.push(block);
        if ok {
            self.frames += 1;
        } else {
            self.dropped += 1;
        }
        self.helper.wake();
        ok
    }

    /// Waits (outside the cycle) until `bytes` fit: lock-step runs lose no frame.
    pub fn wait_for_room(&self, bytes: usize) {
        while self.ring.slots() < bytes.min(RING_BYTES) {
            if !self.helper.is_running() {
                return;
            }
            self.helper.wake();
            std::thread::sleep(Duration::from_micros(200));
        }
    }

    /// Room a lock-step runner waits for before each cycle: the largest frame.
    pub const FRAME_ROOM: usize = BLOCK_HEADER_LEN + MAX_FRAME;

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes everything queued and closes the file.
    pub fn finish(mut self) -> Result<RecordSummary, RecordWriteError> {
        self.helper.stop();
        if let Some(reason) = self.error.lock().ok().and_then(|mut e| e.take()) {
            return Err(RecordWriteError {
                path: self.path.clone(),
                reason,
            });
        }
        Ok(RecordSummary {
            frames: self.frames,
            dropped: self.dropped,
            sections: self.sections,
        })
    }
}

fn fail(slot: &Mutex<Option<String>>, why: String) {
    log::error!("record writer: {why}");
    if let Ok(mut e) = slot.lock() {
        e.get_or_insert(why);
    }
}
