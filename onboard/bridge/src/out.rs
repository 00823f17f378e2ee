//! Robot -> station: an iceoryx2 subscriber per service whose newest message goes to Zenoh as
//! JSON (`application/json`) at most at the service's rate, with the bridge's receive time in
//! the attachment; any loop port, opened generically through `ipc::catalogue::visit`.

use iceoryx2::port::subscriber::Subscriber;
use ipc::catalogue::{Message, Service, ServiceVisitor};
use ipc::{IpcNode, Transport};
use zenoh::bytes::Encoding;
use zenoh::pubsub::Publisher;
use zenoh::{Session, Wait};

use crate::clock::unix_ns;
use crate::counters::Counters;
use crate::error::BridgeError;
use crate::rate::RateLimiter;
use crate::session::key;

/// One forwarded service, polled by the bridge loop.
pub trait OutPort {
    /// The catalogue name.
    fn name(&self) -> &'static str;
    /// Takes every waiting message; forwards the newest when the gate lets it and the rate
    /// allows. `now_ns` is the bridge's monotonic clock. True when anything was waiting.
    fn poll(&mut self, now_ns: u64, gate: GateState) -> bool;
    /// The counts so far.
    fn counters(&self) -> Counters;
}

/// The link gate as the out ports see it in one pass.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GateState {
    /// The bridge has no gate: everything passes.
    None,
    /// The gate is open (the newest radio sample said connected) or closed.
    Gated {
        /// Open.
        open: bool,
    },
}

impl GateState {
    /// Whether a message passes: a link sample by its own word (the one that opens the gate
    /// goes out, the one that closes it does not, whatever the gate's subscriber has seen yet),
    /// anything else by the gate.
    pub fn passes<T: Message>(self, msg: &T) -> bool {
        match self {
            Self::None => true,
            Self::Gated { open } => msg.link_up().unwrap_or(open),
        }
    }
}

/// What a poll found: how many messages, and the newest with its receive time.
pub(crate) struct Drained<S> {
    /// Messages taken.
    pub n: u64,
    /// The newest and its wall-clock receive time, ns since the UNIX epoch.
    pub newest: Option<(S, u64)>,
}

/// Takes every waiting sample of `sub`, keeping the newest (older ones are superseded: the
/// station shows the present, not a backlog). A receive error is logged once.
pub(crate) fn drain<T: std::fmt::Debug + iceoryx2::prelude::ZeroCopySend>(
    sub: &Subscriber<Transport, T, ()>,
    name: &str,
    warned: &mut bool,
) -> Drained<iceoryx2::sample::Sample<Transport, T, ()>> {
    let mut d = Drained { n: 0, newest: None };
    loop {
        match sub.receive() {
            Ok(Some(s)) => {
                d.n += 1;
                d.newest = Some((s, unix_ns()));
            }
            Ok(None) => break,
            Err(e) => {
                if !std::mem::replace(warned, true) {
                    log::warn!("{name}: iceoryx2 receive failed: {e:?}");
                }
                break;
            }
        }
    }
    d
}

/// Applies the gate and the rate limit to a poll's `n` messages; true when the newest goes out.
pub(crate) fn admit(
    counters: &mut Counters,
    limiter: &mut RateLimiter,
    n: u64,
    now_ns: u64,
    open: bool,
) -> bool {
    if !open {
        counters.gated += n;
        false
    } else if limiter.admit(now_ns) {
        counters.rate_dropped += n - 1;
        true
    } else {
        counters.rate_dropped += n;
        false
    }
}

/// The attachment of every JSON sample: the bridge's receive time, for latency figures.
pub fn rx_attachment(rx_unix_ns: u64) -> String {
    format!("{{\"bridge_rx_unix_ns\":{rx_unix_ns}}}")
}

/// Puts `payload` with `attachment` on `publisher`, counting bytes or the failure.
pub(crate) fn put(
    publisher: &Publisher<'static>,
    payload: Vec<u8>,
    attachment: Vec<u8>,
    counters: &mut Counters,
    name: &str,
    warned: &mut bool,
) {
    let bytes = (payload.len() + attachment.len()) as u64;
    match publisher.put(payload).attachment(attachment).wait() {
        Ok(()) => {
            counters.forwarded += 1;
            counters.bytes_out += bytes;
        }
        Err(e) => {
            counters.send_failed += 1;
            if !std::mem::replace(warned, true) {
                log::warn!("{name}: zenoh put failed: {e}");
            }
        }
    }
}

/// Declares the publisher of `service` for `robot`.
pub(crate) fn declare_publisher(
    session: &Session,
    robot: &str,
    service: &str,
    encoding: Encoding,
) -> Result<Publisher<'static>, BridgeError> {
    let k = key(robot, service);
    session
        .declare_publisher(k.clone())
        .encoding(encoding)
        // Small samples, sent at once rather than batched: the operator sees them sooner.
        .express(true)
        .wait()
        .map_err(|e| BridgeError::zenoh(format!("publisher on {k}"), e))
}

/// A loop port's messages to Zenoh as JSON.
struct JsonOut<T: Message> {
    name: &'static str,
    sub: Subscriber<Transport, T, ()>,
    publisher: Publisher<'static>,
    limiter: RateLimiter,
    counters: Counters,
    warned_rx: bool,
    warned_tx: bool,
}

impl<T: Message> OutPort for JsonOut<T> {
    fn name(&self) -> &'static str {
        self.name
    }

    fn poll(&mut self, now_ns: u64, gate: GateState) -> bool {
        let d = drain(&self.sub, self.name, &mut self.warned_rx);
        let Some((sample, rx)) = d.newest else {
            return false;
        };
        let msg: T = *sample;
        drop(sample);
        let open = gate.passes(&msg);
        if !admit(&mut self.counters, &mut self.limiter, d.n, now_ns, open) {
            return true;
        }
        match serde_json::to_vec(&msg) {
            Ok(payload) => put(
                &self.publisher,
                payload,
                rx_attachment(rx).into_bytes(),
                &mut self.counters,
                self.name,
                &mut self.warned_tx,
            ),
            Err(e) => {
                // serde_json writes NaN as null; a failure here is a defect of a message type.
                self.counters.refused += 1;
                log::warn!("{}: not serialised: {e}", self.name);
            }
        }
        true
    }

    fn counters(&self) -> Counters {
        self.counters
    }
}

/// Opens a [`JsonOut`] for whatever service the catalogue finds by name.
pub(crate) struct OpenOut<'a> {
    /// The bridge's node.
    pub node: &'a IpcNode,
    /// iceoryx2 namespace.
    pub ns: &'a str,
    /// The robot.
    pub robot: &'a str,
    /// The Zenoh session.
    pub session: &'a Session,
    /// The service's rate limit, Hz.
    pub max_rate_hz: f64,
}

impl ServiceVisitor for OpenOut<'_> {
    type Output = Result<Box<dyn OutPort>, BridgeError>;

    fn visit<T: Message>(self, service: &'static Service<T>) -> Self::Output {
        Ok(Box::new(JsonOut {
            name: service.name,
            sub: service.subscriber(self.node, self.ns, self.robot)?,
            publisher: declare_publisher(
                self.session,
                self.robot,
                service.name,
                Encoding::APPLICATION_JSON,
            )?,
            limiter: RateLimiter::new(self.max_rate_hz),
            counters: Counters::default(),
            warned_rx: false,
            warned_tx: false,
        }))
    }
}
