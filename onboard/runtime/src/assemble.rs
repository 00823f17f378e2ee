//! Building the graph a robot file describes: its devices (from the backend's device factory),
//! its iceoryx2 subscriptions, its tasks and its publications, in that order.
//!
//! The backend decides what a device *is*: the simulator gives simulated devices, the real
//! drivers real ones, a test scripted ones. Everything else is the same code for all of them.

use std::collections::BTreeMap;

use settings::graph::{DeviceSpec, GraphSpec};

use crate::endpoint::Endpoint;
use crate::graph::{Graph, GraphBuilder, GraphError};
use crate::ipc_ports::{IPC_PUBLISH, IpcInbound, IpcOutbound, IpcSetup};
use crate::ports::PortBinder;
use crate::task::{BuildContext, TaskSet};

/// Makes the endpoint of a device of the robot file, for one backend.
pub trait DeviceFactory {
    /// The endpoint of `spec`, its ports declared on `ports`; an error naming
    /// `graph.devices.<name>.kind` when this backend has no such device.
    fn device(
        &mut self,
        spec: &DeviceSpec,
        ports: &mut PortBinder<'_>,
    ) -> Result<Box<dyn Endpoint>, GraphError>;
}

/// The error of a device kind a backend does not have.
pub fn unknown_device(spec: &DeviceSpec, backend: &str, kinds: &[&str]) -> GraphError {
    GraphError {
        key: format!("{}.kind", GraphSpec::device_key(&spec.name)),
        reason: format!(
            "the {backend} backend has no device of kind {:?} (kinds: {})",
            spec.kind,
            kinds.join(", ")
        ),
    }
}

/// Builds `graph` in `ctx` with the devices of `devices` and the services of `ipc`.
pub fn build_graph<T: TaskSet>(
    graph: &GraphSpec,
    ctx: &BuildContext<'_>,
    devices: &mut dyn DeviceFactory,
    ipc: &IpcSetup,
) -> Result<Graph<T>, GraphError> {
    let mut b = GraphBuilder::<T>::new(ctx.period_ns);
    for d in &graph.devices {
        b.add_endpoint(&d.name, GraphSpec::device_key(&d.name), &d.inputs, |p| {
            devices.device(d, p)
        })?;
    }
    let none = BTreeMap::new();
    if !graph.subscribe.is_empty() {
        let services: Vec<String> = graph.subscribe.iter().map(|s| s.service.clone()).collect();
        b.add_endpoint(
            settings::graph::IPC_PRODUCER,
            "graph.subscribe".into(),
            &none,
            |p| {
                IpcInbound::bind(
                    ipc,
                    &services,
                    |i| format!("graph.subscribe[{i}].service"),
                    p,
                )
            },
        )?;
    }
    for t in &graph.tasks {
        b.add_task(t, ctx)?;
    }
    if !graph.publish.is_empty() {
        let pairs: Vec<(String, String)> = graph
            .publish
            .iter()
            .map(|p| (p.service.clone(), p.slot.clone()))
            .collect();
        b.add_endpoint(IPC_PUBLISH, "graph.publish".into(), &none, |p| {
            IpcOutbound::bind(ipc, &pairs, |i| format!("graph.publish[{i}]"), p)
        })?;
    }
    b.finish()
}
