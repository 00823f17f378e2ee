//! Publishing one kind of message off the control thread.
//!
//! iceoryx2 0.10 allocates a small shared-state object (`Rc`) for every loaned sample, so a
//! publish inside a cycle would allocate. The caller therefore hands messages to a wait-free
//! queue ([`Outbox`]), and a helper thread ([`crate::helper`]), which owns its own node and
//! publisher, sends them. Enqueueing copies the message and wakes the thread: no allocation, no
//! lock, no blocking. (The control loop's publications: `runtime::ipc_ports`.)

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use rtrb::{Producer, RingBuffer};

use crate::helper::{Helper, Step, StopRequest};
use crate::node::{IpcError, IpcNode, open_node};

/// Messages in flight between the caller and its publisher thread.
pub const OUTBOX_CAPACITY: usize = 64;

/// The caller's end of a publisher thread.
pub struct Outbox<M: Send + 'static> {
    queue: Producer<M>,
    helper: Helper,
    dropped: u64,
    sent: Arc<AtomicU64>,
}

impl<M: Send + 'static> Outbox<M> {
    /// Starts a publisher thread named `name`. In it, `setup` receives the thread's own node
    /// (created from `config`) and returns the function that publishes one message.
    pub fn spawn<F, P>(name: &str, config: Option<PathBuf>, setup: F) -> Result<Self, IpcError>
    where
        F: FnOnce(&IpcNode) -> Result<P, IpcError> + Send + 'static,
        P: FnMut(M) -> bool + 'static,
    {
        let (queue, mut rx) = RingBuffer::<M>::new(OUTBOX_CAPACITY);
        let sent = Arc::new(AtomicU64::new(0));
        let sent2 = sent.clone();
        let node_name = format!("{name}-{}", std::process::id());
        let helper = Helper::spawn(
            name,
            move || {
                let node = open_node(&node_name, config.as_deref()).map_err(|e| e.to_string())?;
                let publish = setup(&node).map_err(|e| e.to_string())?;
                Ok((node, publish))
            },
            move |(_node, publish): &mut (IpcNode, P), stop: &StopRequest| {
                let mut any = false;
                while let Ok(m) = rx.pop() {
                    if publish(m) {
                        sent2.fetch_add(1, Ordering::Release);
                    }
                    any = true;
                }
                match (any, stop.requested()) {
                    (true, _) => Step::Busy,
                    (false, true) => Step::Done,
                    // Woken by `flush`; the timeout only bounds a lost wake-up.
                    (false, false) => Step::Idle(Duration::from_millis(5)),
                }
            },
        )
        .map_err(|reason| IpcError::Setup {
            what: format!("thread {name}"),
            reason,
        })?;
        Ok(Self {
            queue,
            helper,
            dropped: 0,
            sent,
        })
    }

    /// Queues `m` for publishing; a full queue drops it (counted). Call [`Self::flush`] once
    /// the cycle's messages are queued.
    pub fn send(&mut self, m: M) -> bool {
        let ok = self.queue.push(m).is_ok();
        if !ok {
            self.dropped += 1;
        }
        ok
    }

    /// Wakes the publisher thread (one futex wake per cycle rather than per message).
    pub fn flush(&self) {
        self.helper.wake();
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
