//! Moving encoded frames out of the loop: a fixed-capacity single-producer queue drained by a
//! writer thread, so the loop never touches the file system.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::thread::JoinHandle;

use heapless::spsc::{Consumer, Producer, Queue};

use super::codec::Frame;
use super::file::{RecordError, RecordHeader, RecordWriter};

/// Frames in flight: 256 × 8.7 kB ≈ 2.2 MB, several seconds of 1 kHz cycles without plans.
const QUEUE: usize = 256;

/// The loop's end of a record.
pub struct RecordSink {
    producer: Producer<'static, Frame>,
    dropped: u64,
    done: Arc<AtomicBool>,
    written: Arc<AtomicU64>,
    writer: Option<JoinHandle<Result<u64, RecordError>>>,
}

impl RecordSink {
    /// Creates the record file and starts its writer thread (start-up: allocates).
    pub fn create(path: &Path, header: &RecordHeader) -> Result<Self, RecordError> {
        let mut writer = RecordWriter::create(path, header)?;
        // The queue lives for the rest of the process: a 'static split without unsafe code.
        let queue: &'static mut Queue<Frame, QUEUE> = Box::leak(Box::new(Queue::new()));
        let (producer, mut consumer): (Producer<'static, Frame>, Consumer<'static, Frame>) =
            queue.split();
        let done = Arc::new(AtomicBool::new(false));
        let written = Arc::new(AtomicU64::new(0));
        let (done2, written2) = (done.clone(), written.clone());
        let handle = std::thread::Builder::new()
            .name("record-writer".into())
            .spawn(move || {
                loop {
                    let finished = done2.load(Ordering::Acquire);
                    let mut any = false;
                    while let Some(frame) = consumer.dequeue() {
                        writer.write_frame(&frame)?;
                        written2.fetch_add(1, Ordering::Release);
                        any = true;
                    }
                    if finished && !any {
                        break;
                    }
                    if !any {
                        std::thread::sleep(std::time::Duration::from_micros(500));
                    }
                }
                writer.finish()
            })
            .map_err(|e| RecordError::Io {
                path: path.to_path_buf(),
                reason: format!("writer thread: {e}"),
            })?;
        Ok(Self {
            producer,
            dropped: 0,
            done,
            written,
            writer: Some(handle),
        })
    }

    /// Hands a frame to the writer without blocking; a full queue drops it and counts it.
    pub fn push(&mut self, frame: &Frame) -> bool {
        if self.producer.enqueue(frame.clone()).is_err() {
            self.dropped += 1;
            return false;
        }
        true
    }

    /// Waits (outside the cycle) until the queue has room: lock-step runs lose no frame.
    pub fn wait_for_room(&self) {
        while !self.producer.ready() {
            std::thread::sleep(std::time::Duration::from_micros(200));
        }
    }

    /// Frames dropped because the writer fell behind.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Frames on disk so far.
    pub fn written(&self) -> u64 {
        self.written.load(Ordering::Acquire)
    }

    /// Stops the writer after it has written every queued frame.
    pub fn finish(mut self) -> Result<u64, RecordError> {
        self.done.store(true, Ordering::Release);
        match self.writer.take().map(JoinHandle::join) {
            Some(Ok(r)) => r,
            _ => Err(RecordError::Io {
                path: "record".into(),
                reason: "writer thread panicked".into(),
            }),
        }
    }
}
