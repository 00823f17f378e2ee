//! The simulated bus reached from another process (hardware in the loop): the world process
//! runs the network in real time and bridges one bus node to iceoryx2 ([`run_can_world`]); the
//! controller's drivers use [`HilCanBus`], a `hal::can::CanBus` like SocketCAN, so the same
//! driver code runs against the real bus, the simulated bus in process, and this bridge.

use std::sync::atomic::{AtomicBool, Ordering};

use embedded_can::nb::Can;
use hal::can::{BusState, CanController, CanFault, CanFrame, Frame};
use hal::{Clock, Nanos};
use iceoryx2::port::subscriber::Subscriber;
use ipc::catalogue;
use ipc::node::IpcError;
use ipc::{CanFrameMsg, can_flags};

use super::network::SharedCanNetwork;

/// The world's bridge step: 250 µs (our choice: a quarter of the fastest 1 kHz control period,
/// so a frame waits at most that long on either side of the bridge).
const BRIDGE_PERIOD_NS: Nanos = 250_000;

/// A frame as a bridge message.
pub fn frame_msg(f: &CanFrame, stamp_ns: Nanos) -> CanFrameMsg {
    let mut flags = 0;
    if f.is_extended() {
        flags |= can_flags::EXTENDED;
    }
    if f.is_remote_frame() {
        flags |= can_flags::REMOTE;
    }
    CanFrameMsg {
        stamp_ns,
        id: f.raw_id(),
        flags,
        dlc: f.dlc() as u8,
        fault: 0,
        reserved: 0,
        data: *f.data8(),
    }
}

/// A fault as a bridge message.
pub fn fault_msg(fault: CanFault, stamp_ns: Nanos) -> CanFrameMsg {
    CanFrameMsg {
        stamp_ns,
        flags: can_flags::FAULT,
        fault: fault.code(),
        ..CanFrameMsg::default()
    }
}

/// What a bridge message carries; a message that is neither a valid frame nor a known fault
/// reads as a form error (the bytes came from another process).
pub fn decode_msg(m: &CanFrameMsg) -> Result<CanFrame, CanFault> {
    if m.flags & can_flags::FAULT != 0 {
        return Err(
            CanFault::from_code(m.fault).unwrap_or(CanFault::Bus(hal::can::CanErrorKind::Other))
        );
    }
    let ext = m.flags & can_flags::EXTENDED != 0;
    let remote = m.flags & can_flags::REMOTE != 0;
    CanFrame::from_parts(m.id, ext, remote, m.dlc, m.data)
        .ok_or(CanFault::Bus(hal::can::CanErrorKind::Form))
}

/// Runs `net` in real time on `clock` until `stop` is set, bridging one node of its bus to the
/// controller's [`HilCanBus`] over iceoryx2 (the caller keeps a handle on `net` to read its
/// devices afterwards).
pub fn run_can_world(
    net: SharedCanNetwork,
    mut clock: impl Clock,
    node: &ipc::IpcNode,
    namespace: &str,
    robot: &str,
    stop: &AtomicBool,
) -> Result<(), IpcError> {
    let rx_pub = catalogue::HIL_CAN_RX.publisher(node, namespace, robot)?;
    let tx_sub = catalogue::HIL_CAN_TX.subscriber(node, namespace, robot)?;
    let mut port = net.port();
    let t0 = clock.now();
    let mut k = 0u64;
    while !stop.load(Ordering::Relaxed) {
        k += 1;
        clock.sleep_until(t0 + k * BRIDGE_PERIOD_NS);
        let now = clock.now().saturating_sub(t0);
        while let Ok(Some(sample)) = tx_sub.receive() {
            let m = *sample;
            if m.flags & can_flags::RESTART != 0 {
                let _ = port.restart();
            } else if let Ok(f) = decode_msg(&m) {
                // A full queue or a bus-off controller loses the frame, as on a real bus.
                let _ = port.transmit(&f);
            }
        }
        net.step_to(now);
        loop {
            let msg = match port.receive() {
                Ok(f) => frame_msg(&f, t0 + now),
                Err(nb::Error::Other(e)) => fault_msg(e, t0 + now),
                Err(nb::Error::WouldBlock) => break,
            };
            if let Err(e) = rx_pub.send_copy(msg) {
                log::warn!("can world: publish failed: {e:?}");
            }
        }
    }
    Ok(())
}

/// The controller's end of the bridge. Frames leave through an outbox thread (an iceoryx2
/// publish allocates; see `ipc::outbox`), so neither direction allocates in a cycle.
pub struct HilCanBus {
    out: ipc::outbox::Outbox<CanFrameMsg>,
    rx: Subscriber<ipc::Transport, CanFrameMsg, ()>,
    state: BusState,
}

impl HilCanBus {
    /// Connects to the bridge of the world process (set-up).
    pub fn connect(
        node: &ipc::IpcNode,
        config: Option<&std::path::Path>,
        namespace: &str,
        robot: &str,
    ) -> Result<Self, IpcError> {
        let out = crate::hil::outbox(
            "hil-can-outbox",
            &catalogue::HIL_CAN_TX,
            config,
            namespace,
            robot,
        )?;
        Ok(Self {
            out,
            rx: catalogue::HIL_CAN_RX.subscriber(node, namespace, robot)?,
            state: BusState::ErrorActive,
        })
    }

    /// Frames dropped because the outbox was full.
    pub fn dropped(&self) -> u64 {
        self.out.dropped()
    }
}

impl embedded_can::nb::Can for HilCanBus {
    type Frame = CanFrame;
    type Error = CanFault;

    fn transmit(&mut self, frame: &CanFrame) -> nb::Result<Option<CanFrame>, CanFault> {
        if self.state == BusState::BusOff {
            return Err(nb::Error::Other(CanFault::BusOff));
        }
        if !self.out.send(frame_msg(frame, 0)) {
            return Err(nb::Error::WouldBlock);
        }
        self.out.flush();
        Ok(None)
    }

    fn receive(&mut self) -> nb::Result<CanFrame, CanFault> {
        match self.rx.receive() {
            Ok(Some(s)) => decode_msg(&s).map_err(|e| {
                match e {
                    CanFault::BusOff => self.state = BusState::BusOff,
                    CanFault::ErrorPassive => self.state = BusState::ErrorPassive,
                    CanFault::Restarted => self.state = BusState::ErrorActive,
                    _ => {}
                }
                nb::Error::Other(e)
            }),
            Ok(None) => Err(nb::Error::WouldBlock),
            Err(_) => Err(nb::Error::Other(CanFault::Disconnected)),
        }
    }
}

impl CanController for HilCanBus {
    fn bus_state(&self) -> BusState {
        self.state
    }

    /// Asks the world to restart the bridge node; it rejoins after the recovery sequence.
    fn restart(&mut self) -> Result<(), CanFault> {
        let m = CanFrameMsg {
            flags: can_flags::RESTART,
            ..CanFrameMsg::default()
        };
        if self.out.send(m) {
            self.out.flush();
            Ok(())
        } else {
            Err(CanFault::Disconnected)
        }
    }
}

impl hal::Device for HilCanBus {
    type Error = CanFault;

    /// A bus has no motion of its own to stop: the drives on it have their safe states.
    fn safe_state(&mut self, _now: Nanos) -> Result<(), CanFault> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_round_trip_and_garbage_is_a_form_error() {
        let f = CanFrame::standard(0x181, &[1, 2, 3]).expect("valid");
        assert_eq!(decode_msg(&frame_msg(&f, 5)), Ok(f));
        assert_eq!(
            decode_msg(&fault_msg(CanFault::BusOff, 5)),
            Err(CanFault::BusOff)
        );
        let bad = CanFrameMsg {
            id: 0x800,
            dlc: 3,
            ..CanFrameMsg::default()
        };
        assert_eq!(
            decode_msg(&bad),
            Err(CanFault::Bus(hal::can::CanErrorKind::Form))
        );
    }
}
