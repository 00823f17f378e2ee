//! The bridge loop: one iceoryx2 node, one Zenoh session, the out and in ports of the bridge
//! file, polled until asked to stop.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use ipc::IpcNode;
use ipc::catalogue::{self, CAMERA_FRAME};
use zenoh::{Session, Wait};

use crate::camera::CameraOut;
use crate::clock::since_ns;
use crate::config::BridgeConfig;
use crate::counters::Report;
use crate::error::BridgeError;
use crate::gate::Gate;
use crate::inbound::{InPort, OpenIn};
use crate::out::{GateState, OpenOut, OutPort};

/// The loop's sleep when a poll found nothing. iceoryx2 is polled here (as the planners do,
/// `planners::serve`): 1 ms keeps the bridge's wake-ups from disturbing the control loop and
/// adds at most 1 ms to a hop that Zenoh and the station measure in milliseconds anyway.
pub const IDLE_SLEEP: Duration = Duration::from_millis(1);

/// A running bridge.
pub struct Bridge {
    robot: String,
    outs: Vec<Box<dyn OutPort>>,
    ins: Vec<Box<dyn InPort>>,
    gate: Option<Gate>,
    start: Instant,
    // Last: the ports above are closed before the session and the node they belong to.
    session: Session,
    _node: IpcNode,
}

impl Bridge {
    /// Opens the node (`bridge-PID`), the session and every port of `cfg` in iceoryx2 namespace
    /// `ns`, with the iceoryx2 configuration at `iceoryx2_config` (`None`: its defaults).
    pub fn open(
        cfg: &BridgeConfig,
        ns: &str,
        iceoryx2_config: Option<&Path>,
    ) -> Result<Self, BridgeError> {
        let node = ipc::open_node(&format!("bridge-{}", std::process::id()), iceoryx2_config)?;
        let session = crate::session::open(&cfg.zenoh)?;
        let robot = cfg.robot.as_str();
        // The bridge file's validation has refused unknown services already.
        let unknown = |name: &str| {
            BridgeError::Ipc(ipc::IpcError::Setup {
                what: format!("service {name}"),
                reason: "not in the catalogue".into(),
            })
        };
        // The gate first, so that it is subscribed before any sample it should see is sent.
        let gate = cfg
            .link
            .as_ref()
            .map(|_| Gate::open(&node, ns, robot))
            .transpose()?;
        let mut outs: Vec<Box<dyn OutPort>> = Vec::new();
        for o in &cfg.out {
            let port: Box<dyn OutPort> = if o.service == CAMERA_FRAME.name {
                Box::new(CameraOut::open(
                    &node,
                    ns,
                    robot,
                    &session,
                    o.max_rate_hz,
                    o.jpeg_quality.unwrap_or(75),
                )?)
            } else {
                let open = OpenOut {
                    node: &node,
                    ns,
                    robot,
                    session: &session,
                    max_rate_hz: o.max_rate_hz,
                };
                catalogue::visit(&o.service, open).ok_or_else(|| unknown(&o.service))??
            };
            outs.push(port);
        }
        let mut ins = Vec::new();
        for i in &cfg.inbound {
            let open = OpenIn {
                node: &node,
                ns,
                robot,
                session: &session,
            };
            ins.push(catalogue::visit(&i.service, open).ok_or_else(|| unknown(&i.service))??);
        }
        Ok(Self {
            robot: cfg.robot.clone(),
            outs,
            ins,
            gate,
            start: Instant::now(),
            session,
            _node: node,
        })
    }

    /// Whether messages pass now (no gate, or the link is up).
    pub fn gate_open(&self) -> bool {
        self.gate.as_ref().is_none_or(Gate::is_open)
    }

    /// One pass over every port: the gate first (a sample that reopens it lets the others
    /// through in the same pass), then out, then in. True when anything was waiting.
    pub fn poll(&mut self) -> bool {
        let mut busy = self.gate.as_mut().is_some_and(Gate::update);
        let open = self.gate_open();
        let gate = match self.gate {
            None => GateState::None,
            Some(_) => GateState::Gated { open },
        };
        let now = since_ns(self.start);
        for o in &mut self.outs {
            busy |= o.poll(now, gate);
        }
        for i in &mut self.ins {
            busy |= i.poll(open);
        }
        busy
    }

    /// Polls until `stop` is set, sleeping [`IDLE_SLEEP`] after every idle pass.
    pub fn run(&mut self, stop: &AtomicBool) {
        while !stop.load(Ordering::Relaxed) {
            if !self.poll() {
                std::thread::sleep(IDLE_SLEEP);
            }
        }
    }

    /// What the bridge has counted so far.
    pub fn report(&self) -> Report {
        Report {
            robot: self.robot.clone(),
            seconds: self.start.elapsed().as_secs_f64(),
            gate: self.gate.as_ref().map(Gate::report),
            out: self
                .outs
                .iter()
                .map(|o| (o.name().to_string(), o.counters()))
                .collect(),
            inbound: self
                .ins
                .iter()
                .map(|i| (i.name().to_string(), i.counters()))
                .collect(),
        }
    }

    /// Closes the Zenoh session (its links say goodbye to the station) and the node; returns
    /// the final counts.
    pub fn close(self) -> Report {
        let report = self.report();
        let Self {
            outs,
            ins,
            gate,
            session,
            _node,
            ..
        } = self;
        drop((outs, ins, gate));
        if let Err(e) = session.close().wait() {
            log::warn!("zenoh session not closed cleanly: {e}");
        }
        report
    }
}
