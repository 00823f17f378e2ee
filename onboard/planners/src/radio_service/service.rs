//! The radio planner on iceoryx2: its sample subscriber and plan endpoints.

use iceoryx2::port::subscriber::Subscriber;
use ipc::node::IpcError;
use ipc::{IpcNode, RadioSample, Transport};

use super::RadioPlanner;
use crate::endpoints::PlanEndpoints;
use crate::serve::Service;

/// The radio planner's service: the planner and its endpoints, served by
/// [`crate::serve::serve`].
pub struct RadioService {
    planner: RadioPlanner,
    ends: PlanEndpoints,
    samples: Subscriber<Transport, RadioSample, ()>,
}

impl RadioService {
    /// Opens `robot`'s planning services in `namespace` for `planner`.
    pub fn open(
        node: &IpcNode,
        namespace: &str,
        robot: &str,
        planner: RadioPlanner,
    ) -> Result<Self, IpcError> {
        let ends = PlanEndpoints::open(node, namespace, robot)?;
        let samples = ipc::catalogue::RADIO_SAMPLE.subscriber(node, namespace, robot)?;
        log::info!("radio planner serving {namespace}/{robot}");
        Ok(Self {
            planner,
            ends,
            samples,
        })
    }

    /// The planner, once serving is over (so that the caller can write its logs).
    pub fn into_planner(self) -> RadioPlanner {
        self.planner
    }
}

impl Service for RadioService {
    fn poll(&mut self) -> bool {
        let mut busy = false;
        // A request is answered only after every sample published before it: the controller
        // publishes a cycle's sample before its request, so once the request is visible the
        // sample is too, and a lock-step run takes them in the same order every time.
        let latest = self.ends.latest_request();
        while let Ok(Some(s)) = self.samples.receive() {
            busy = true;
            if let Some(notice) = self.planner.on_sample(&s) {
                self.ends.send_plan(notice);
            }
            self.ends.acknowledge(self.planner.samples());
        }
        if let Some(req) = latest {
            busy = true;
            self.ends.send_plan(self.planner.answer(&req));
        }
        busy |= self.ends.answer_pings(self.planner.samples());
        busy
    }
}
