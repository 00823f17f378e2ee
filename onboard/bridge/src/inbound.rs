//! Station -> robot: a Zenoh subscriber per service pushes each sample into a bounded queue that
//! the bridge loop drains onto an iceoryx2 publisher, after parsing the JSON and checking the
//! message (refused ones are counted and logged once per kind).

use std::any::Any;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};

use iceoryx2::port::publisher::Publisher;
use ipc::catalogue::{Message, Service, ServiceVisitor};
use ipc::{FormationPlan, IpcNode, OperatorCommand, Transport};
use zenoh::pubsub::Subscriber;
use zenoh::{Session, Wait};

use crate::counters::Counters;
use crate::error::BridgeError;
use crate::session::key;

/// Samples queued between Zenoh's thread and the loop. Our choice: the station sends at up to
/// 50 Hz and the loop drains every millisecond, so 64 is a second of a stalled loop.
pub const QUEUE: usize = 64;

/// One service coming in, polled by the bridge loop.
pub trait InPort {
    /// The catalogue name.
    fn name(&self) -> &'static str;
    /// Publishes (when `open`) every queued message that parses and is valid; true when
    /// anything was queued.
    fn poll(&mut self, open: bool) -> bool;
    /// The counts so far.
    fn counters(&self) -> Counters;
}

/// Whether an incoming message may reach the controller. Only the services of
/// [`crate::config::INBOUND`] come in, and each has its check here.
fn accepted<T: Message>(m: &T) -> bool {
    let m = m as &dyn Any;
    if let Some(c) = m.downcast_ref::<OperatorCommand>() {
        return c.is_valid();
    }
    if let Some(p) = m.downcast_ref::<FormationPlan>() {
        return p.is_valid();
    }
    // The bridge file's validation lets no other type in; refuse rather than trust.
    false
}

/// Why a message was refused, each logged once.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// Not the message's JSON.
    Parse,
    /// It parsed, but its check refused it.
    Invalid,
}

/// A message from outside, as the bridge takes it: its JSON parsed, then its check (the bytes
/// are outside input: any of them give a message or a refusal, never a panic; the fuzz target
/// `bridge_inbound` and `tests/inbound_never_panics.rs` hold it to that).
pub fn decode<T: Message>(bytes: &[u8]) -> Result<T, (Refusal, String)> {
    let msg: T = serde_json::from_slice(bytes)
        .map_err(|e| (Refusal::Parse, format!("not its JSON: {e}")))?;
    if !accepted(&msg) {
        // A plan's Debug is 2048 states long: the log line keeps the head.
        let mut shown = format!("{msg:?}");
        if let Some((cut, _)) = shown.char_indices().nth(SHOWN) {
            shown.truncate(cut);
            shown.push_str("...");
        }
        return Err((Refusal::Invalid, format!("not valid: {shown}")));
    }
    Ok(msg)
}

/// Characters of a refused message that its log line shows.
const SHOWN: usize = 240;

struct JsonIn<T: Message> {
    name: &'static str,
    queue: Receiver<Vec<u8>>,
    queue_full: Arc<AtomicU64>,
    publisher: Publisher<Transport, T, ()>,
    counters: Counters,
    logged: Vec<Refusal>,
    warned_tx: bool,
    // Kept so that Zenoh goes on delivering (undeclared on drop).
    _sub: Subscriber<()>,
}

impl<T: Message> JsonIn<T> {
    fn refuse(&mut self, kind: Refusal, detail: impl FnOnce() -> String) {
        self.counters.refused += 1;
        if !self.logged.contains(&kind) {
            self.logged.push(kind);
            log::warn!(
                "{}: refused ({}; further refusals of this kind are only counted)",
                self.name,
                detail()
            );
        }
    }
}

impl<T: Message> InPort for JsonIn<T> {
    fn name(&self) -> &'static str {
        self.name
    }

    fn poll(&mut self, open: bool) -> bool {
        let mut any = false;
        while let Ok(bytes) = self.queue.try_recv() {
            any = true;
            self.counters.bytes_in += bytes.len() as u64;
            if !open {
                self.counters.gated += 1;
                continue;
            }
            let msg: T = match decode(&bytes) {
                Ok(m) => m,
                Err((kind, why)) => {
                    self.refuse(kind, || why);
                    continue;
                }
            };
            match self.publisher.send_copy(msg) {
                Ok(_) => self.counters.forwarded += 1,
                Err(e) => {
                    self.counters.send_failed += 1;
                    if !std::mem::replace(&mut self.warned_tx, true) {
                        log::warn!("{}: iceoryx2 send failed: {e:?}", self.name);
                    }
                }
            }
        }
        self.counters.queue_full = self.queue_full.load(Ordering::Relaxed);
        any
    }

    fn counters(&self) -> Counters {
        self.counters
    }
}

/// Opens a [`JsonIn`] for whatever service the catalogue finds by name.
pub(crate) struct OpenIn<'a> {
    /// The bridge's node.
    pub node: &'a IpcNode,
    /// iceoryx2 namespace.
    pub ns: &'a str,
    /// The robot.
    pub robot: &'a str,
    /// The Zenoh session.
    pub session: &'a Session,
}

impl ServiceVisitor for OpenIn<'_> {
    type Output = Result<Box<dyn InPort>, BridgeError>;

    fn visit<T: Message>(self, service: &'static Service<T>) -> Self::Output {
        let publisher = service.publisher(self.node, self.ns, self.robot)?;
        let (tx, rx): (SyncSender<Vec<u8>>, _) = sync_channel(QUEUE);
        let queue_full = Arc::new(AtomicU64::new(0));
        let full = Arc::clone(&queue_full);
        let k = key(self.robot, service.name);
        let sub = self
            .session
            .declare_subscriber(k.clone())
            .callback(move |sample| {
                // Never blocks Zenoh's thread: a full queue drops the sample and counts it.
                if let Err(TrySendError::Full(_)) =
                    tx.try_send(sample.payload().to_bytes().into_owned())
                {
                    full.fetch_add(1, Ordering::Relaxed);
                }
            })
            .wait()
            .map_err(|e| BridgeError::zenoh(format!("subscriber on {k}"), e))?;
        Ok(Box::new(JsonIn::<T> {
            name: service.name,
            queue: rx,
            queue_full,
            publisher,
            counters: Counters::default(),
            logged: Vec::new(),
            warned_tx: false,
            _sub: sub,
        }))
    }
}
