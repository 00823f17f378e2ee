//! A simulated CAN network: the bus, the simulated devices on it (drives, sensors), and ports
//! for the controller's drivers, stepped together by the world's clock.
//!
//! [`SimCanNetwork::step_to`] advances to `t` event by event: whenever a frame finishes, every
//! device receives it at that instant and may answer (an SDO response, TPDOs after SYNC), and
//! each device's own timers (heartbeat, physics) run at their times. The controller reaches the
//! bus through a [`SimCanPort`]: a `hal::can::CanBus`, like SocketCAN.

use std::any::Any;
use std::cell::RefCell;
use std::rc::Rc;

use canopen::TxQueue;
use hal::Nanos;
use hal::can::{BusState, CanController, CanFault, CanFrame};

use super::bus::{BusConfig, NodeHandle, SimCanBus};

/// A device on the simulated bus.
pub trait SimCanDevice: Any {
    /// A frame another node sent arrived at `now`.
    fn on_frame(&mut self, now: Nanos, frame: &CanFrame, tx: &mut TxQueue);
    /// The device's controller reported a fault.
    fn on_fault(&mut self, _now: Nanos, _fault: CanFault) {}
    /// Runs the device's timers and physics to `now`.
    fn step(&mut self, now: Nanos, tx: &mut TxQueue);
    /// When the device next needs [`SimCanDevice::step`] (after `now`).
    fn next_wakeup(&self) -> Nanos;
}

struct Attached {
    node: NodeHandle,
    device: Box<dyn SimCanDevice>,
    tx: TxQueue,
}

/// The bus with its simulated devices.
pub struct SimCanNetwork {
    /// The bus (faults are injected here).
    pub bus: SimCanBus,
    devices: Vec<Attached>,
}

impl SimCanNetwork {
    /// A network with no devices.
    pub fn new(cfg: BusConfig) -> Self {
        Self {
            bus: SimCanBus::new(cfg),
            devices: Vec::new(),
        }
    }

    /// Attaches a simulated device (set-up); its node on the bus.
    pub fn add_device(&mut self, device: Box<dyn SimCanDevice>) -> NodeHandle {
        let node = self.bus.attach();
        self.devices.push(Attached {
            node,
            device,
            tx: TxQueue::new(),
        });
        node
    }

    /// The device of type `T` attached as `node`, to inject faults or read its ground truth.
    pub fn device_mut<T: SimCanDevice>(&mut self, node: NodeHandle) -> Option<&mut T> {
        let a = self.devices.iter_mut().find(|a| a.node == node)?;
        let any: &mut dyn Any = &mut *a.device;
        any.downcast_mut::<T>()
    }

    /// Advances the bus and every device to `t`.
    pub fn step_to(&mut self, t: Nanos) {
        let mut te = self.bus.now();
        loop {
            self.bus.step_to(te);
            for a in &mut self.devices {
                while let Some(r) = self.bus.receive(a.node) {
                    match r {
                        Ok((f, _)) => a.device.on_frame(te, &f, &mut a.tx),
                        Err(fault) => a.device.on_fault(te, fault),
                    }
                }
                a.device.step(te, &mut a.tx);
                // A full controller queue keeps the rest for later; a bus-off node loses them.
                if a.tx
                    .flush(&mut NodePort {
                        bus: &mut self.bus,
                        node: a.node,
                    })
                    .is_err()
                {
                    a.tx.clear();
                }
            }
            if te >= t {
                break;
            }
            let devices = self
                .devices
                .iter()
                .map(|a| a.device.next_wakeup().max(te + 1))
                .min();
            te = devices
                .unwrap_or(Nanos::MAX)
                .min(self.bus.next_event())
                .min(t)
                .max(te);
        }
    }
}

/// One node of a bus as an `embedded-can` bus, for the time of a borrow.
pub struct NodePort<'a> {
    /// The bus.
    pub bus: &'a mut SimCanBus,
    /// The node.
    pub node: NodeHandle,
}

impl embedded_can::nb::Can for NodePort<'_> {
    type Frame = CanFrame;
    type Error = CanFault;

    fn transmit(&mut self, frame: &CanFrame) -> nb::Result<Option<CanFrame>, CanFault> {
        self.bus.transmit(self.node, *frame).map(|()| None)
    }

    fn receive(&mut self) -> nb::Result<CanFrame, CanFault> {
        match self.bus.receive(self.node) {
            Some(Ok((f, _))) => Ok(f),
            Some(Err(e)) => Err(nb::Error::Other(e)),
            None => Err(nb::Error::WouldBlock),
        }
    }
}

/// A network shared by the world's clock and the controller's ports (one thread).
#[derive(Clone)]
pub struct SharedCanNetwork(Rc<RefCell<SimCanNetwork>>);

impl SharedCanNetwork {
    /// Shares `net`.
    pub fn new(net: SimCanNetwork) -> Self {
        Self(Rc::new(RefCell::new(net)))
    }

    /// Runs `f` on the network. Borrows never overlap (one thread, no re-entry), so the
    /// fallback is never taken; it exists so that a bug cannot panic the loop.
    pub fn with<R>(&self, fallback: R, f: impl FnOnce(&mut SimCanNetwork) -> R) -> R {
        match self.0.try_borrow_mut() {
            Ok(mut n) => f(&mut n),
            Err(_) => fallback,
        }
    }

    /// Advances the network to `t` (the world's clock calls it).
    pub fn step_to(&self, t: Nanos) {
        self.with((), |n| n.step_to(t));
    }

    /// A port for a controller-side driver (set-up: attaches a node).
    pub fn port(&self) -> SimCanPort {
        let node = self.with(NodeHandle(usize::MAX), |n| n.bus.attach());
        SimCanPort {
            net: self.clone(),
            node,
        }
    }
}

/// The controller's end of the simulated bus: a `hal::can::CanBus` and `CanController`.
pub struct SimCanPort {
    net: SharedCanNetwork,
    node: NodeHandle,
}

impl SimCanPort {
    /// The port's node on the bus (to inject a bus-off of the controller, say).
    pub fn node(&self) -> NodeHandle {
        self.node
    }
}

impl embedded_can::nb::Can for SimCanPort {
    type Frame = CanFrame;
    type Error = CanFault;

    fn transmit(&mut self, frame: &CanFrame) -> nb::Result<Option<CanFrame>, CanFault> {
        let node = self.node;
        self.net.with(Err(nb::Error::WouldBlock), |n| {
            NodePort {
                bus: &mut n.bus,
                node,
            }
            .transmit(frame)
        })
    }

    fn receive(&mut self) -> nb::Result<CanFrame, CanFault> {
        let node = self.node;
        self.net.with(Err(nb::Error::WouldBlock), |n| {
            NodePort {
                bus: &mut n.bus,
                node,
            }
            .receive()
        })
    }
}

impl CanController for SimCanPort {
    fn bus_state(&self) -> BusState {
        let node = self.node;
        self.net.with(BusState::BusOff, |n| n.bus.bus_state(node))
    }

    fn restart(&mut self) -> Result<(), CanFault> {
        let node = self.node;
        self.net.with(Err(CanFault::Disconnected), |n| {
            n.bus.restart(node);
            Ok(())
        })
    }
}

impl hal::Device for SimCanPort {
    type Error = CanFault;

    /// A bus has no motion of its own to stop: the drives on it have their safe states.
    fn safe_state(&mut self, _now: Nanos) -> Result<(), CanFault> {
        Ok(())
    }
}
