//! The node side of CANopen (a CANopen device): its object dictionary with the communication
//! objects of CiA 301 §7.5.2, NMT, the SDO server, PDOs keyed on SYNC, heartbeat and EMCY. A
//! device (the simulated CiA 402 drive) owns one, feeds it every frame, and reacts to what it
//! reports.

use hal::Nanos;
use hal::can::CanFrame;

use crate::cob::{self, Function, NodeId};
use crate::emcy::{self, Emcy};
use crate::heartbeat::{self, HeartbeatProducer};
use crate::io::TxQueue;
use crate::nmt::{NmtAction, NmtMachine, NmtState};
use crate::od::{Access, Entry, ObjectDictionary, OdError};
use crate::pdo::{self, PdoMapping};
use crate::sdo::server::SdoTarget;
use crate::sdo::{AbortCode, MAX_TRANSFER, SdoServer};

/// Device type (0x1000).
pub const DEVICE_TYPE: u16 = 0x1000;
/// Error register (0x1001).
pub const ERROR_REGISTER: u16 = 0x1001;
/// Manufacturer device name (0x1008).
pub const DEVICE_NAME: u16 = 0x1008;
/// Producer heartbeat time, ms (0x1017).
pub const HEARTBEAT_TIME: u16 = 0x1017;
/// Identity object (0x1018).
pub const IDENTITY: u16 = 0x1018;

/// Communication entries a node adds to its dictionary: 0x1000, 0x1001, 0x1008, 0x1017, 0x1018
/// sub 0-1, and 4 RPDOs and 4 TPDOs with 2 communication and 9 mapping entries each.
pub const COMMUNICATION_ENTRIES: usize = 6 + 8 * 11;

/// What a frame meant for the device.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NodeEvent {
    /// Nothing the device must act on.
    None,
    /// An NMT command changed the state or asks for a reset (the device resets its application
    /// for [`NmtAction::ResetNode`]).
    Nmt(NmtAction),
    /// RPDO `n` (0-based) was written into the dictionary.
    Rpdo(u8),
    /// A SYNC arrived while operational: update the actual values, then
    /// [`NodeCore::send_sync_tpdos`].
    Sync,
    /// An SDO write changed the dictionary.
    SdoWritten,
}

#[derive(Debug, Clone, Default)]
struct TxPdo {
    cob: u16,
    mapping: PdoMapping,
    every: u8,
    count: u8,
}

/// A CANopen node of at most `N` dictionary entries.
#[derive(Debug, Clone)]
pub struct NodeCore<const N: usize> {
    id: NodeId,
    /// The dictionary (the device reads targets and writes actual values here).
    pub od: ObjectDictionary<N>,
    defaults: ObjectDictionary<N>,
    nmt: NmtMachine,
    sdo: SdoServer,
    heartbeat: HeartbeatProducer,
    rpdo: [Option<(u16, PdoMapping)>; 4],
    tpdo: [Option<TxPdo>; 4],
    written: bool,
}

impl<const N: usize> NodeCore<N> {
    /// A node with its communication objects; the device adds its own with
    /// [`NodeCore::insert`] and then calls [`NodeCore::finish_setup`].
    pub fn new(
        id: NodeId,
        device_type: u32,
        name: &str,
        heartbeat_ms: u16,
    ) -> Result<Self, OdError> {
        let mut od = ObjectDictionary::new();
        od.insert(Entry::u32(DEVICE_TYPE, 0, Access::Const, device_type))?;
        od.insert(Entry::u8(ERROR_REGISTER, 0, Access::Ro, 0))?;
        od.insert(Entry::string(DEVICE_NAME, 0, Access::Const, name))?;
        od.insert(Entry::u16(HEARTBEAT_TIME, 0, Access::Rw, heartbeat_ms))?;
        od.insert(Entry::u8(IDENTITY, 0, Access::Const, 1))?;
        od.insert(Entry::u32(IDENTITY, 1, Access::Const, 0))?;
        for n in 0..4u16 {
            for (comm, map, base) in [
                (pdo::RPDO_COMM, pdo::RPDO_MAP, cob::RPDO),
                (pdo::TPDO_COMM, pdo::TPDO_MAP, cob::TPDO),
            ] {
                let cob_id = pdo::COB_INVALID | u32::from(cob::of(base[usize::from(n)], id));
                od.insert(Entry::u32(comm + n, 1, Access::Rw, cob_id))?;
                od.insert(Entry::u8(comm + n, 2, Access::Rw, pdo::TRANSMISSION_EVENT))?;
                od.insert(Entry::u8(map + n, 0, Access::Rw, 0))?;
                for sub in 1..=8 {
                    od.insert(Entry::u32(map + n, sub, Access::Rw, 0))?;
                }
            }
        }
        Ok(Self {
            id,
            defaults: od.clone(),
            od,
            nmt: NmtMachine::new(id),
            sdo: SdoServer::new(),
            heartbeat: HeartbeatProducer::new(heartbeat_ms),
            rpdo: Default::default(),
            tpdo: Default::default(),
            written: false,
        })
    }

    /// Adds a device entry (set-up).
    pub fn insert(&mut self, e: Entry) -> Result<(), OdError> {
        self.od.insert(e)
    }

    /// Ends set-up: the dictionary as it is now is what a reset restores.
    pub fn finish_setup(&mut self) {
        self.defaults = self.od.clone();
    }

    /// A power-on reset: the dictionary as set up, NMT initialising (call [`NodeCore::boot`]
    /// when the device has booted).
    pub fn power_on_reset(&mut self) {
        self.od = self.defaults.clone();
        self.nmt = NmtMachine::new(self.id);
        self.sdo = SdoServer::new();
        self.heartbeat = HeartbeatProducer::new(0);
        self.rpdo = Default::default();
        self.tpdo = Default::default();
    }

    /// The node id.
    pub const fn id(&self) -> NodeId {
        self.id
    }

    /// The NMT state.
    pub const fn nmt_state(&self) -> NmtState {
        self.nmt.state()
    }

    /// Sends the boot-up message and starts the heartbeat (after power-on or a reset).
    pub fn boot(&mut self, now: Nanos, tx: &mut TxQueue) {
        self.nmt = NmtMachine::new(self.id);
        self.sdo = SdoServer::new();
        tx.push(heartbeat::frame(self.id, NmtState::BootUp));
        let ms = self.od.u32_at(HEARTBEAT_TIME, 0) as u16;
        self.heartbeat.set_period_ms(ms, now);
        self.reload_pdos();
    }

    /// Sends the heartbeat when it is due.
    pub fn poll(&mut self, now: Nanos, tx: &mut TxQueue) {
        if self.heartbeat.due(now) {
            tx.push(heartbeat::frame(self.id, self.nmt.state()));
        }
    }

    /// When the node next needs [`NodeCore::poll`].
    pub fn next_due(&self) -> Nanos {
        self.heartbeat.next_due()
    }

    /// Sends an emergency and sets the error register (0x1001); a reset message clears it.
    pub fn send_emcy(&mut self, e: Emcy, tx: &mut TxQueue) {
        self.od.set_u32(ERROR_REGISTER, 0, u32::from(e.register));
        if self.nmt.state() != NmtState::Stopped {
            tx.push(e.frame(self.id));
        }
    }

    /// Handles one frame from the bus.
    pub fn on_frame(&mut self, now: Nanos, f: &CanFrame, tx: &mut TxQueue) -> NodeEvent {
        let Some(cob) = f.standard_id() else {
            return NodeEvent::None;
        };
        let state = self.nmt.state();
        match cob::classify(cob) {
            Function::Nmt => {
                let action = self.nmt.on_command(f.data());
                match action {
                    NmtAction::ResetNode => {
                        self.od = self.defaults.clone();
                        self.boot(now, tx);
                    }
                    NmtAction::ResetCommunication => {
                        self.restore_communication();
                        self.boot(now, tx);
                    }
                    NmtAction::None => {}
                }
                NodeEvent::Nmt(action)
            }
            Function::Sync if state == NmtState::Operational => NodeEvent::Sync,
            Function::Rpdo(_, n) | Function::SdoRx(n) if n != self.id => NodeEvent::None,
            Function::Rpdo(_, _) if state == NmtState::Operational => {
                self.on_rpdo(cob, f.data(), tx)
            }
            Function::SdoRx(_) if state != NmtState::Stopped => {
                self.written = false;
                let mut sdo = core::mem::take(&mut self.sdo);
                let reply = sdo.on_request(f.data(), self);
                self.sdo = sdo;
                if let Some(r) = reply {
                    tx.send(cob::of(cob::SDO_TX, self.id), &r);
                }
                if core::mem::take(&mut self.written) {
                    NodeEvent::SdoWritten
                } else {
                    NodeEvent::None
                }
            }
            _ => NodeEvent::None,
        }
    }

    fn on_rpdo(&mut self, cob: u16, data: &[u8], tx: &mut TxQueue) -> NodeEvent {
        for (k, slot) in self.rpdo.iter().enumerate() {
            if let Some((c, m)) = slot
                && *c == cob
            {
                return match m.unpack(&mut self.od, data) {
                    Ok(()) => NodeEvent::Rpdo(k as u8),
                    Err(_) => {
                        let e = Emcy::new(
                            emcy::code::PDO_LENGTH,
                            emcy::register::GENERIC | emcy::register::COMMUNICATION,
                        );
                        tx.push(e.frame(self.id));
                        NodeEvent::None
                    }
                };
            }
        }
        NodeEvent::None
    }

    /// Sends the TPDOs whose transmission type is due on this SYNC, packed from the dictionary.
    pub fn send_sync_tpdos(&mut self, tx: &mut TxQueue) {
        for p in self.tpdo.iter_mut().flatten() {
            p.count += 1;
            if p.count >= p.every {
                p.count = 0;
                let mut data = [0u8; 8];
                if let Ok(n) = p.mapping.pack(&self.od, &mut data) {
                    tx.send(p.cob, &data[..n]);
                }
            }
        }
    }

    fn restore_communication(&mut self) {
        for e in self.defaults.entries() {
            if (0x1000..0x2000).contains(&e.index)
                && let Some(cur) = self.od.get_mut(e.index, e.sub)
            {
                *cur = *e;
            }
        }
    }

    /// Rebuilds the PDO tables from the dictionary's communication and mapping objects.
    fn reload_pdos(&mut self) {
        for n in 0..4u16 {
            let k = usize::from(n);
            self.rpdo[k] = self
                .read_pdo(pdo::RPDO_COMM + n, pdo::RPDO_MAP + n)
                .map(|(c, m, _)| (c, m));
            self.tpdo[k] = self
                .read_pdo(pdo::TPDO_COMM + n, pdo::TPDO_MAP + n)
                // Event-driven TPDOs (types 0xFE, 0xFF) are not sent on SYNC.
                .filter(|&(_, _, t)| t <= 240)
                .map(|(cob, mapping, t)| TxPdo {
                    cob,
                    mapping,
                    // Types 1..=240: every n-th SYNC; 0 (acyclic synchronous): every SYNC here.
                    every: t.max(1),
                    count: 0,
                });
        }
    }

    fn read_pdo(&self, comm: u16, map: u16) -> Option<(u16, PdoMapping, u8)> {
        let cob_id = self.od.u32_at(comm, 1);
        if cob_id & pdo::COB_INVALID != 0 {
            return None;
        }
        let mapping = PdoMapping::from_od(&self.od, map).ok()?;
        Some((
            (cob_id & 0x7FF) as u16,
            mapping,
            self.od.u32_at(comm, 2) as u8,
        ))
    }

    fn check_pdo_write(&self, index: u16, sub: u8, data: &[u8]) -> Result<(), AbortCode> {
        let is_map = (pdo::RPDO_MAP..pdo::RPDO_MAP + 4).contains(&index)
            || (pdo::TPDO_MAP..pdo::TPDO_MAP + 4).contains(&index);
        if !is_map {
            return Ok(());
        }
        let comm = index - 0x200;
        if self.od.u32_at(comm, 1) & pdo::COB_INVALID == 0 {
            // CiA 301 §7.5.2.36: a mapping changes only while its PDO is invalid.
            return Err(AbortCode::DeviceState);
        }
        if sub != 0 {
            return if self.od.u32_at(index, 0) == 0 {
                Ok(())
            } else {
                Err(AbortCode::DeviceState)
            };
        }
        let count = data.first().copied().unwrap_or(0);
        if count > 8 {
            return Err(AbortCode::ValueRange);
        }
        let mut m = PdoMapping::default();
        for s in 1..=count {
            let o = pdo::MappedObject::from_u32(self.od.u32_at(index, s));
            m.push(o).map_err(|_| AbortCode::PdoLength)?;
        }
        m.check(&self.od)
    }
}

impl<const N: usize> SdoTarget for NodeCore<N> {
    fn sdo_read(
        &self,
        index: u16,
        sub: u8,
        out: &mut [u8; MAX_TRANSFER],
    ) -> Result<usize, AbortCode> {
        self.od.sdo_read(index, sub, out)
    }

    fn sdo_write(&mut self, index: u16, sub: u8, data: &[u8]) -> Result<(), AbortCode> {
        self.check_pdo_write(index, sub, data)?;
        self.od.write(index, sub, data)?;
        self.written = true;
        if index == HEARTBEAT_TIME {
            let ms = u16::from_le_bytes([data[0], data.get(1).copied().unwrap_or(0)]);
            // The next heartbeat follows the new period from the last one's time.
            self.heartbeat = HeartbeatProducer::new(ms);
        }
        if (0x1400..0x1C00).contains(&index) {
            self.reload_pdos();
        }
        Ok(())
    }
}
