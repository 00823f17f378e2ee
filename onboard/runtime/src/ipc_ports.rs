//! The loop's iceoryx2 endpoints: the subscriptions that fill `ipc.<service>` slots at the start
//! of a cycle, and the publications that send slots at its end.
//!
//! Receiving stays on the control thread: iceoryx2's `receive` does not allocate (the no-alloc
//! tests cover it). Sending does (iceoryx2 0.10 allocates a small shared-state object for every
//! loaned sample), so publications hand their messages to a helper thread with its own node
//! ([`crate::helper`]) through one fixed-size lock-free queue per service, plus one queue of
//! service indices that keeps the order of sends across services (a radio planner must see a
//! cycle's radio sample before its plan request). Enqueueing copies the message: no allocation,
//! no lock, no blocking; a full queue drops the message and counts it.
//!
//! Both endpoints keep what a lock-step runner needs to wait for answers: which requests a cycle
//! sent, and the highest request each reply service has answered and acknowledged.

use std::any::Any;
use std::path::PathBuf;
use std::time::Duration;

use hal::Nanos;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use ipc::catalogue::{Message, Service, ServiceVisitor};
use ipc::{IpcError, IpcNode, Transport};
use rtrb::{Consumer, Producer, RingBuffer};

use crate::endpoint::{Endpoint, EndpointError};
use crate::graph::GraphError;
use crate::ports::{Input, Io, Output, PortBinder};
use crate::task::Context;
use ipc::helper::{Helper, Step, StopRequest};

/// Messages of one service in flight to the publisher thread.
const QUEUE_PER_SERVICE: usize = 16;

/// Where a run's services live: iceoryx2 configuration, namespace, robot.
#[derive(Debug, Clone)]
pub struct IpcSetup {
    /// The iceoryx2 configuration file (`None`: the defaults).
    pub config: Option<PathBuf>,
    /// The run's namespace.
    pub namespace: String,
    /// The robot's name.
    pub robot: String,
}

/// What a service has delivered so far, for lock-step waits.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Seen {
    /// The highest request id answered.
    pub answered: u64,
    /// The most input acknowledged.
    pub acknowledged: u64,
}

trait Subscription {
    fn service(&self) -> &'static str;
    fn poll(&mut self);
    fn deliver(&mut self, io: &Io<'_>);
    fn seen(&self) -> Seen;
}

struct Sub<T: Message> {
    service: &'static Service<T>,
    sub: Subscriber<Transport, T, ()>,
    pending: Option<T>,
    out: Output<Option<T>>,
    seen: Seen,
}

impl<T: Message> Subscription for Sub<T> {
    fn service(&self) -> &'static str {
        self.service.name
    }

    fn poll(&mut self) {
        while let Ok(Some(sample)) = self.sub.receive() {
            let m = *sample;
            if let Some(a) = m.answers() {
                self.seen.answered = self.seen.answered.max(a);
            }
            if let Some(a) = m.acknowledges() {
                self.seen.acknowledged = self.seen.acknowledged.max(a);
            }
            if m.delivered() {
                // The newest of each service: an older plan is superseded by a newer one.
                self.pending = Some(m);
            }
        }
    }

    fn deliver(&mut self, io: &Io<'_>) {
        self.poll();
        let _ = io.write(self.out, self.pending.take());
    }

    fn seen(&self) -> Seen {
        self.seen
    }
}

/// The loop's subscriptions: one endpoint, `ipc`, whose slots are `ipc.<service>`.
pub struct IpcInbound {
    subs: Vec<Box<dyn Subscription>>,
    _node: IpcNode,
}

impl IpcInbound {
    /// Subscribes to `services` (catalogue names) on a node of the control thread (start-up).
    /// `ports` is the `ipc` producer's binder; `key_of(i)` names service `i` in errors.
    pub fn bind(
        setup: &IpcSetup,
        services: &[String],
        key_of: impl Fn(usize) -> String,
        ports: &mut PortBinder<'_>,
    ) -> Result<Box<dyn Endpoint>, GraphError> {
        let node = ipc::open_node(
            &format!("controller-in-{}", std::process::id()),
            setup.config.as_deref(),
        )
        .map_err(|e| GraphError {
            key: "graph.subscribe".into(),
            reason: e.to_string(),
        })?;
        let mut subs = Vec::with_capacity(services.len());
        for (i, name) in services.iter().enumerate() {
            let sub = ipc::catalogue::visit(
                name,
                MakeSub {
                    node: &node,
                    setup,
                    ports: &mut *ports,
                },
            )
            .ok_or_else(|| unknown_service(key_of(i), name))?
            .map_err(|e| GraphError {
                key: key_of(i),
                reason: e.to_string(),
            })?;
            subs.push(sub);
        }
        Ok(Box::new(Self { subs, _node: node }))
    }

    /// Takes in what has arrived, without delivering it (lock-step waits between cycles).
    pub fn poll(&mut self) {
        for s in &mut self.subs {
            s.poll();
        }
    }

    /// What service `name` has delivered so far; `None` when the loop does not subscribe to it.
    pub fn seen(&self, name: &str) -> Option<Seen> {
        self.subs
            .iter()
            .find(|s| s.service() == name)
            .map(|s| s.seen())
    }
}

fn unknown_service(key: String, name: &str) -> GraphError {
    GraphError {
        key,
        reason: format!(
            "no service {name:?} in the catalogue (services: {})",
            ipc::catalogue::NAMES.join(", ")
        ),
    }
}

struct MakeSub<'a, 'b> {
    node: &'a IpcNode,
    setup: &'a IpcSetup,
    ports: &'a mut PortBinder<'b>,
}

impl ServiceVisitor for MakeSub<'_, '_> {
    type Output = Result<Box<dyn Subscription>, IpcError>;

    fn visit<T: Message>(self, service: &'static Service<T>) -> Self::Output {
        let sub = service.subscriber(self.node, &self.setup.namespace, &self.setup.robot)?;
        Ok(Box::new(Sub {
            service,
            sub,
            pending: None,
            out: self.ports.output::<Option<T>>(service.name),
            seen: Seen::default(),
        }))
    }
}

impl Endpoint for IpcInbound {
    fn name(&self) -> &str {
        settings::graph::IPC_PRODUCER
    }

    /// Takes in what has arrived, so that connecting to a new publisher (a planner that came up
    /// or restarted), which allocates, happens here and not inside a cycle.
    fn between_cycles(&mut self) {
        self.poll();
    }

    fn read(&mut self, _cx: &mut Context<'_>, io: &Io<'_>) {
        for s in &mut self.subs {
            s.deliver(io);
        }
    }

    fn write(&mut self, _cx: &mut Context<'_>, _io: &Io<'_>) {}

    fn safe_state(&mut self, _now: Nanos) {}

    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}

/// A request a cycle sent, for lock-step waits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SentRequest {
    /// The service that answers it.
    pub replied_by: &'static str,
    /// Its id.
    pub id: u64,
}

/// What a publication did with this cycle's slot.
enum Collected {
    /// Nothing to send: the slot was not written this cycle, or holds no message.
    Nothing,
    /// Queued; the request it carries, if any.
    Queued(Option<SentRequest>),
    /// The queue was full: dropped.
    Dropped,
}

/// The loop's side of one publication.
trait Publication {
    fn service(&self) -> &'static str;
    /// Queues the slot's message if it was written this cycle.
    fn collect(&mut self, io: &Io<'_>) -> Collected;
}

/// The publisher thread's side of one publication.
trait Drain {
    fn send_one(&mut self) -> bool;
}

struct Pub<T: Message> {
    service: &'static Service<T>,
    slot: Input<Option<T>>,
    queue: Producer<T>,
}

impl<T: Message> Publication for Pub<T> {
    fn service(&self) -> &'static str {
        self.service.name
    }

    fn collect(&mut self, io: &Io<'_>) -> Collected {
        if !io.fresh(self.slot) {
            return Collected::Nothing;
        }
        let Some(m) = io.read(self.slot).ok().and_then(|m| *m) else {
            return Collected::Nothing;
        };
        if self.queue.push(m).is_err() {
            return Collected::Dropped;
        }
        Collected::Queued(
            self.service
                .replied_by
                .zip(m.request_id())
                .map(|(replied_by, id)| SentRequest { replied_by, id }),
        )
    }
}

struct PubDrain<T: Message> {
    queue: Consumer<T>,
    publisher: Publisher<Transport, T, ()>,
    failed: u64,
}

impl<T: Message> Drain for PubDrain<T> {
    fn send_one(&mut self) -> bool {
        match self.queue.pop() {
            Ok(m) => {
                if self.publisher.send_copy(m).is_err() {
                    self.failed += 1;
                }
                true
            }
            Err(_) => false,
        }
    }
}

type DrainMaker = Box<dyn FnOnce(&IpcNode) -> Result<Box<dyn Drain>, IpcError> + Send>;

struct MakePub<'a, 'b> {
    setup: &'a IpcSetup,
    slot: &'a str,
    ports: &'a mut PortBinder<'b>,
    key: String,
}

impl ServiceVisitor for MakePub<'_, '_> {
    type Output = (Box<dyn Publication>, DrainMaker);

    fn visit<T: Message>(self, service: &'static Service<T>) -> Self::Output {
        let (queue, consumer) = RingBuffer::<T>::new(QUEUE_PER_SERVICE);
        let slot = self.ports.input_at::<Option<T>>(self.key, self.slot);
        let (ns, robot) = (self.setup.namespace.clone(), self.setup.robot.clone());
        let make: DrainMaker = Box::new(move |node: &IpcNode| {
            let publisher = service.publisher(node, &ns, &robot)?;
            Ok(Box::new(PubDrain {
                queue: consumer,
                publisher,
                failed: 0,
            }) as Box<dyn Drain>)
        });
        (
            Box::new(Pub {
                service,
                slot,
                queue,
            }),
            make,
        )
    }
}

/// The most requests one cycle sends (a plan request and a ping, say).
const MAX_REQUESTS: usize = 8;

/// The loop's publications: one endpoint, `ipc_publish`, sending in the order written.
pub struct IpcOutbound {
    pubs: Vec<Box<dyn Publication>>,
    order: Producer<u8>,
    helper: Helper,
    dropped: u64,
    sent: heapless::Vec<SentRequest, MAX_REQUESTS>,
}

/// The name of the publications' endpoint.
pub const IPC_PUBLISH: &str = "ipc_publish";

impl IpcOutbound {
    /// Publishes slot `publish[i].1` on service `publish[i].0` (catalogue name); starts the
    /// publisher thread (start-up). `key_of(i)` names publication `i` in errors (its `.slot`
    /// and `.service` keys).
    pub fn bind(
        setup: &IpcSetup,
        publish: &[(String, String)],
        key_of: impl Fn(usize) -> String,
        ports: &mut PortBinder<'_>,
    ) -> Result<Box<dyn Endpoint>, GraphError> {
        if publish.len() > u8::MAX as usize {
            return Err(GraphError {
                key: "graph.publish".into(),
                reason: format!("at most {} publications", u8::MAX),
            });
        }
        let mut pubs = Vec::with_capacity(publish.len());
        let mut makers = Vec::with_capacity(publish.len());
        for (i, (service, slot)) in publish.iter().enumerate() {
            let (p, m) = ipc::catalogue::visit(
                service,
                MakePub {
                    setup,
                    slot,
                    ports: &mut *ports,
                    key: format!("{}.slot", key_of(i)),
                },
            )
            .ok_or_else(|| unknown_service(format!("{}.service", key_of(i)), service))?;
            pubs.push(p);
            makers.push(m);
        }
        // As long as every service queue together: never full while one of them had room.
        let (order, mut order_rx) = RingBuffer::<u8>::new(QUEUE_PER_SERVICE * publish.len().max(1));
        let (config, node_name) = (
            setup.config.clone(),
            format!("controller-out-{}", std::process::id()),
        );
        let helper = Helper::spawn(
            "ipc-publish",
            move || {
                let node =
                    ipc::open_node(&node_name, config.as_deref()).map_err(|e| e.to_string())?;
                let drains = makers
                    .into_iter()
                    .map(|m| m(&node))
                    .collect::<Result<Vec<_>, _>>()
                    .map_err(|e| e.to_string())?;
                Ok((node, drains))
            },
            move |(_node, drains): &mut (IpcNode, Vec<Box<dyn Drain>>), stop: &StopRequest| {
                let mut any = false;
                while let Ok(i) = order_rx.pop() {
                    if let Some(d) = drains.get_mut(i as usize) {
                        d.send_one();
                    }
                    any = true;
                }
                match (any, stop.requested()) {
                    (true, _) => Step::Busy,
                    (false, true) => Step::Done,
                    // Woken by the loop; the timeout only bounds a lost wake-up.
                    (false, false) => Step::Idle(Duration::from_millis(5)),
                }
            },
        )
        .map_err(|reason| GraphError {
            key: "graph.publish".into(),
            reason,
        })?;
        Ok(Box::new(Self {
            pubs,
            order,
            helper,
            dropped: 0,
            sent: heapless::Vec::new(),
        }))
    }

    /// Messages dropped because a queue was full.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// The requests the last cycle sent.
    pub fn sent_requests(&self) -> &[SentRequest] {
        &self.sent
    }

    /// Whether service `name` was published in the last cycle.
    pub fn publishes(&self, name: &str) -> bool {
        self.pubs.iter().any(|p| p.service() == name)
    }
}

impl Endpoint for IpcOutbound {
    fn name(&self) -> &str {
        IPC_PUBLISH
    }

    fn activate(&mut self, _now: Nanos) -> Result<(), EndpointError> {
        if self.helper.is_running() {
            Ok(())
        } else {
            Err(EndpointError {
                endpoint: IPC_PUBLISH.into(),
                reason: "the publisher thread is not running".into(),
            })
        }
    }

    fn read(&mut self, _cx: &mut Context<'_>, _io: &Io<'_>) {}

    fn write(&mut self, _cx: &mut Context<'_>, io: &Io<'_>) {
        self.sent.clear();
        for (i, p) in self.pubs.iter_mut().enumerate() {
            match p.collect(io) {
                Collected::Nothing => {}
                Collected::Queued(req) => {
                    if let Some(r) = req {
                        let _ = self.sent.push(r);
                    }
                    // The order queue is as long as all service queues together: never full
                    // while a service queue had room.
                    let _ = self.order.push(i as u8);
                }
                Collected::Dropped => self.dropped += 1,
            }
        }
        self.helper.wake();
    }

    fn safe_state(&mut self, _now: Nanos) {}

    fn deactivate(&mut self, _now: Nanos) {
        self.helper.wake();
    }

    fn as_any_mut(&mut self) -> &mut dyn Any {
        self
    }
}
