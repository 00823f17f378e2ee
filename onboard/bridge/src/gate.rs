//! The simulated link's gate: open while the newest RadioSample says connected, closed before
//! the first one and while it says not (the station's "SIGNAL LOST" comes from this silence).

use iceoryx2::port::subscriber::Subscriber;
use ipc::catalogue::RADIO_SAMPLE;
use ipc::{IpcNode, RadioSample, Transport};

use crate::counters::GateReport;
use crate::error::BridgeError;

/// The gate's subscriber and state.
pub struct Gate {
    sub: Subscriber<Transport, RadioSample, ()>,
    report: GateReport,
    warned: bool,
}

impl Gate {
    /// Subscribes to the radio samples of `robot` (closed until the first arrives).
    pub fn open(node: &IpcNode, ns: &str, robot: &str) -> Result<Self, BridgeError> {
        Ok(Self {
            sub: RADIO_SAMPLE.subscriber(node, ns, robot)?,
            report: GateReport::default(),
            warned: false,
        })
    }

    /// Reads every waiting sample; the newest decides. True when any was waiting.
    pub fn update(&mut self) -> bool {
        let mut any = false;
        loop {
            match self.sub.receive() {
                Ok(Some(s)) => {
                    any = true;
                    self.report.samples += 1;
                    let up = s.connected();
                    if self.report.connected && !up {
                        self.report.closed += 1;
                    }
                    if self.report.connected != up {
                        log::info!("link gate {}", if up { "open" } else { "closed" });
                    }
                    self.report.connected = up;
                }
                Ok(None) => break,
                Err(e) => {
                    if !std::mem::replace(&mut self.warned, true) {
                        log::warn!("link gate: iceoryx2 receive failed: {e:?}");
                    }
                    break;
                }
            }
        }
        any
    }

    /// Whether messages pass.
    pub fn is_open(&self) -> bool {
        self.report.connected
    }

    /// Its counts.
    pub fn report(&self) -> GateReport {
        self.report
    }
}
