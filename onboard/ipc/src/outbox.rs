//! Publishing off the control thread.
//!
//! iceoryx2 0.10 allocates a small shared-state object (`Rc`) for every loaned sample, so a
//! publish inside a cycle would allocate. The loop therefore hands outgoing messages to a
//! fixed-capacity lock-free queue ([`Outbox`]), and a publisher thread, which owns its own node
//! and publishers, sends them. Enqueueing copies the message and wakes the thread (`unpark`):
//! no allocation, no lock, no blocking. Receiving stays on the control thread: iceoryx2's
//! `receive` does not allocate (the controller's allocation test covers it).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, mpsc};
use std::thread::{JoinHandle, Thread};
use std::time::Duration;

use heapless::spsc::{Producer, Queue};

use crate::node::{IpcError, IpcNode, open_node};

/// Messages in flight between the loop and its publisher thread.
pub const OUTBOX_CAPACITY: usize = 64;

/// The loop's end of a publisher thread.
pub struct Outbox<M: Send + 'static> {
    producer: Producer<'static, M>,
    thread: Thread,
    dropped: u64,
    stop: Arc<AtomicBool>,
    sent: Arc<AtomicU64>,
    handle: Option<JoinHandle<()>>,
}

impl<M: Send + 'static> Outbox<M> {
    /// Starts a publisher thread named `name`. In it, `setup` receives the thread's own node
    /// (created from `config`) and returns the function that publishes one message.
    pub fn spawn<F, P>(name: &str, config: Option<PathBuf>, setup: F) -> Result<Self, IpcError>
    where
        F: FnOnce(&IpcNode) -> Result<P, IpcError> + Send + 'static,
        P: FnMut(M) -> bool,
    {
        let queue: &'static mut Queue<M, OUTBOX_CAPACITY> = Box::leak(Box::new(Queue::new()));
        let (producer, mut consumer) = queue.split();
        let stop = Arc::new(AtomicBool::new(false));
        let sent = Arc::new(AtomicU64::new(0));
        let (ready_tx, ready_rx) = mpsc::channel::<Result<(), IpcError>>();
        let node_name = format!("{name}-{}", std::process::id());
        let (stop2, sent2) = (stop.clone(), sent.clone());
        let handle = std::thread::Builder::new()
            .name(name.to_string())
            .spawn(move || {
                let setup_result = open_node(&node_name, config.as_deref())
                    .and_then(|node| setup(&node).map(|p| (node, p)));
                let (_node, mut publish) = match setup_result {
                    Ok(v) => {
                        let _ = ready_tx.send(Ok(()));
                        v
                    }
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                        return;
                    }
                };
                loop {
                    let stopping = stop2.load(Ordering::Acquire);
                    while let Some(m) = consumer.dequeue() {
                        if publish(m) {
                            sent2.fetch_add(1, Ordering::Release);
                        }
                    }
                    if stopping {
                        break;
                    }
                    // Woken by `unpark` when the loop enqueues; the timeout only bounds a lost wake-up.
                    std::thread::park_timeout(Duration::from_millis(5));
                }
            })
            .map_err(|e| IpcError::Setup {
                what: format!("thread {name}"),
                reason: e.to_string(),
            })?;
        match ready_rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return Err(e),
            Err(_) => {
                return Err(IpcError::Setup {
                    what: format!("thread {name}"),
                    reason: "exited during set-up".into(),
                });
            }
        }
        let thread = handle.thread().clone();
        Ok(Self {
            producer,
            thread,
            dropped: 0,
            stop,
            sent,
            handle: Some(handle),
        })
    }

    /// Queues `m` for publishing; a full queue drops it (counted). Call [`Self::flush`] once
    /// the cycle's messages are queued.
    pub fn send(&mut self, m: M) -> bool {
        let ok = self.producer.enqueue(m).is_ok();
        if !ok {
            self.dropped += 1;
        }
        ok
    }

    /// Wakes the publisher thread (one futex wake per cycle rather than per message).
    pub fn flush(&self) {
        self.thread.unpark();
    }

    /// Messages dropped because the queue was full.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Messages the thread has published.
    pub fn sent(&self) -> u64 {
        self.sent.load(Ordering::Acquire)
    }
}

impl<M: Send + 'static> Drop for Outbox<M> {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
        self.thread.unpark();
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}
