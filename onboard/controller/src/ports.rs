//! The controller's iceoryx2 ports: what a cycle receives and publishes.

use std::time::{Duration, Instant};

use std::path::Path;

use iceoryx2::port::subscriber::Subscriber;
use ipc::node::{IpcError, publisher, subscriber};
use ipc::outbox::Outbox;
use ipc::{
    DoaReport, IpcNode, Ping, Plan, PlanRequest, Pong, RadioSample, RobotState, Telemetry,
    Transport, services,
};

use crate::ugv::{UgvInputs, UgvOutputs};

/// Where a cycle's messages come from and go to.
pub trait MessagePorts {
    /// Moves messages received since the last cycle into `inputs` (newest of each kind).
    fn receive(&mut self, inputs: &mut UgvInputs);
    /// Publishes a cycle's outgoing messages.
    fn publish(&mut self, outputs: &UgvOutputs);
    /// Publishes loop statistics.
    fn publish_telemetry(&mut self, telemetry: &Telemetry);
}

/// No messages at all (for timing the bare loop and for tests).
#[derive(Debug, Default)]
pub struct NoPorts;

impl MessagePorts for NoPorts {
    fn receive(&mut self, _: &mut UgvInputs) {}
    fn publish(&mut self, _: &UgvOutputs) {}
    fn publish_telemetry(&mut self, _: &Telemetry) {}
}

/// What a lock-step runner waits for after a cycle that asked the planner something.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Expectation {
    /// A plan answering this request.
    pub plan_for: Option<u64>,
    /// A pong to this ping.
    pub pong_for: Option<u64>,
    /// A pong reporting at least this map epoch (the planner has taken a map update in).
    pub map_epoch: Option<u64>,
}

impl Expectation {
    /// Nothing to wait for.
    pub fn is_empty(&self) -> bool {
        self.plan_for.is_none() && self.pong_for.is_none() && self.map_epoch.is_none()
    }
}

/// A message the controller publishes (through its [`Outbox`]).
#[derive(Debug, Clone, Copy)]
pub enum ControllerMessage {
    /// Robot state.
    State(RobotState),
    /// Plan request.
    Request(PlanRequest),
    /// Liveness probe.
    Ping(Ping),
    /// Loop statistics.
    Telemetry(Telemetry),
    /// A WiFi sample with its pose.
    Radio(RadioSample),
    /// A direction-of-arrival report.
    Doa(DoaReport),
}

/// Buffer of the radio services (every endpoint of a service asks for the same size).
pub const RADIO_BUFFER: usize = 64;

/// The controller's iceoryx2 endpoints: subscribers on the control thread, publishers on the
/// outbox thread (see [`ipc::outbox`] for why).
pub struct ControllerPorts {
    outbox: Outbox<ControllerMessage>,
    plans: Subscriber<Transport, Plan, ()>,
    pongs: Subscriber<Transport, Pong, ()>,
    pending_plan: Option<Plan>,
    pending_pong: Option<Pong>,
    map_epoch_seen: u64,
    handshake_seen: bool,
    publish_errors: u64,
}

impl ControllerPorts {
    /// Opens every endpoint (start-up); `config` is the iceoryx2 file for the outbox's node.
    pub fn open(
        node: &IpcNode,
        config: Option<&Path>,
        namespace: &str,
        robot: &str,
    ) -> Result<Self, IpcError> {
        let (ns, rb) = (namespace.to_string(), robot.to_string());
        let outbox = Outbox::spawn(
            "controller-outbox",
            config.map(Path::to_path_buf),
            move |node: &IpcNode| {
                let state = publisher::<RobotState>(node, &ns, &rb, services::ROBOT_STATE, 4)?;
                let request = publisher::<PlanRequest>(node, &ns, &rb, services::PLAN_REQUEST, 8)?;
                let ping = publisher::<Ping>(node, &ns, &rb, services::PING, 8)?;
                let telemetry = publisher::<Telemetry>(node, &ns, &rb, services::TELEMETRY, 4)?;
                let radio =
                    publisher::<RadioSample>(node, &ns, &rb, services::RADIO_SAMPLE, RADIO_BUFFER)?;
                let doa = publisher::<DoaReport>(node, &ns, &rb, services::DOA, RADIO_BUFFER)?;
                Ok(move |m: ControllerMessage| match m {
                    ControllerMessage::State(v) => state.send_copy(v).is_ok(),
                    ControllerMessage::Request(v) => request.send_copy(v).is_ok(),
                    ControllerMessage::Ping(v) => ping.send_copy(v).is_ok(),
                    ControllerMessage::Telemetry(v) => telemetry.send_copy(v).is_ok(),
                    ControllerMessage::Radio(v) => radio.send_copy(v).is_ok(),
                    ControllerMessage::Doa(v) => doa.send_copy(v).is_ok(),
                })
            },
        )?;
        Ok(Self {
            outbox,
            plans: subscriber(node, namespace, robot, services::PLAN, 8)?,
            pongs: subscriber(node, namespace, robot, services::PONG, 8)?,
            pending_plan: None,
            pending_pong: None,
            map_epoch_seen: 0,
            handshake_seen: false,
            publish_errors: 0,
        })
    }

    /// Messages that could not be queued for publishing (outbox full); counted, never fatal.
    pub fn publish_errors(&self) -> u64 {
        self.publish_errors + self.outbox.dropped()
    }

    fn poll(&mut self) {
        // Pongs before plans: a planner sends a replan notice before the acknowledgement that
        // a lock-step runner waits for, so once the acknowledgement is seen, the notice is
        // visible too and arrives in the same cycle every run.
        while let Ok(Some(s)) = self.pongs.receive() {
            let p = *s;
            self.map_epoch_seen = self.map_epoch_seen.max(p.map_epoch);
            if p.seq > 0 {
                self.pending_pong = Some(p);
            } else {
                self.handshake_seen = true;
            }
        }
        while let Ok(Some(s)) = self.plans.receive() {
            self.pending_plan = Some(*s);
        }
    }

    fn satisfied(&self, e: &Expectation) -> bool {
        let plan_ok = e
            .plan_for
            .is_none_or(|seq| self.pending_plan.is_some_and(|p| p.request_seq >= seq));
        let pong_ok = e
            .pong_for
            .is_none_or(|seq| self.pending_pong.is_some_and(|p| p.seq >= seq));
        let map_ok = e.map_epoch.is_none_or(|ep| self.map_epoch_seen >= ep);
        plan_ok && pong_ok && map_ok
    }

    /// Start-up: pings (sequence 0, which the tasks never use) until the planner answers or
    /// `timeout` of wall time passes; true when it answered.
    pub fn handshake(&mut self, timeout: Duration) -> bool {
        self.handshake_seen = false;
        let start = Instant::now();
        while start.elapsed() < timeout {
            self.outbox.send(ControllerMessage::Ping(Ping {
                seq: 0,
                stamp_ns: 0,
            }));
            self.outbox.flush();
            let until = Instant::now() + Duration::from_millis(20);
            while Instant::now() < until {
                self.poll();
                if self.handshake_seen {
                    return true;
                }
                std::thread::sleep(Duration::from_micros(200));
            }
        }
        false
    }

    /// Lock-step only (between cycles, world frozen): waits up to `timeout` of wall time until
    /// what `e` names has arrived; false on timeout.
    pub fn wait_for(&mut self, e: &Expectation, timeout: Duration) -> bool {
        let start = Instant::now();
        loop {
            self.poll();
            if self.satisfied(e) {
                return true;
            }
            if start.elapsed() >= timeout {
                return false;
            }
            std::thread::sleep(Duration::from_micros(20));
        }
    }
}

impl MessagePorts for ControllerPorts {
    fn receive(&mut self, inputs: &mut UgvInputs) {
        self.poll();
        inputs.plan = self.pending_plan.take();
        inputs.pong = self.pending_pong.take();
    }

    fn publish(&mut self, o: &UgvOutputs) {
        // The radio sample before the request: the radio planner, seeing a request, has then
        // seen the sample taken in the same cycle too, and takes them in that order.
        if let Some(r) = o.radio_sample {
            self.outbox.send(ControllerMessage::Radio(r));
        }
        // Requests and pings next: a lock-step runner waits for their answers.
        if let Some(r) = o.plan_request {
            self.outbox.send(ControllerMessage::Request(r));
        }
        if let Some(p) = o.ping {
            self.outbox.send(ControllerMessage::Ping(p));
        }
        self.outbox.send(ControllerMessage::State(o.state));
        if let Some(d) = o.doa {
            self.outbox.send(ControllerMessage::Doa(d));
        }
        self.outbox.flush();
    }

    fn publish_telemetry(&mut self, t: &Telemetry) {
        self.outbox.send(ControllerMessage::Telemetry(*t));
        self.outbox.flush();
    }
}
