//! Node ids and the COB-IDs of the predefined connection set (CiA 301 §7.3.5, table 43).

/// A CANopen node id, 1..=127 (CiA 301 §7.3.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct NodeId(u8);

impl NodeId {
    /// `id` as a node id; `None` outside 1..=127.
    pub const fn new(id: u8) -> Option<Self> {
        if id >= 1 && id <= 127 {
            Some(Self(id))
        } else {
            None
        }
    }

    /// The number.
    pub const fn get(self) -> u8 {
        self.0
    }
}

/// NMT node control, master -> nodes.
pub const NMT: u16 = 0x000;
/// SYNC.
pub const SYNC: u16 = 0x080;
/// EMCY base (+ node id).
pub const EMCY: u16 = 0x080;
/// TPDO1..4 bases (+ node id), node -> master.
pub const TPDO: [u16; 4] = [0x180, 0x280, 0x380, 0x480];
/// RPDO1..4 bases (+ node id), master -> node.
pub const RPDO: [u16; 4] = [0x200, 0x300, 0x400, 0x500];
/// SDO server -> client base (+ node id).
pub const SDO_TX: u16 = 0x580;
/// SDO client -> server base (+ node id).
pub const SDO_RX: u16 = 0x600;
/// NMT error control (heartbeat, boot-up) base (+ node id).
pub const HEARTBEAT: u16 = 0x700;

/// What a standard-id frame is, by its COB-ID in the predefined connection set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Function {
    /// NMT node control.
    Nmt,
    /// SYNC.
    Sync,
    /// An emergency of the node.
    Emcy(NodeId),
    /// TPDO `n` (0-based) of the node.
    Tpdo(u8, NodeId),
    /// RPDO `n` (0-based) to the node.
    Rpdo(u8, NodeId),
    /// An SDO response from the node's server.
    SdoTx(NodeId),
    /// An SDO request to the node's server.
    SdoRx(NodeId),
    /// A heartbeat or boot-up of the node.
    Heartbeat(NodeId),
    /// Anything else (TIME, LSS, vendor frames such as a force sensor's).
    Other,
}

/// Classifies a COB-ID.
pub fn classify(cob: u16) -> Function {
    let base = cob & 0x780;
    let node = NodeId::new((cob & 0x7F) as u8);
    match (cob, base, node) {
        (NMT, _, _) => Function::Nmt,
        (SYNC, _, _) => Function::Sync,
        (_, 0x080, Some(n)) => Function::Emcy(n),
        (_, 0x580, Some(n)) => Function::SdoTx(n),
        (_, 0x600, Some(n)) => Function::SdoRx(n),
        (_, 0x700, Some(n)) => Function::Heartbeat(n),
        (_, b, Some(n)) => {
            if let Some(k) = TPDO.iter().position(|&t| t == b) {
                Function::Tpdo(k as u8, n)
            } else if let Some(k) = RPDO.iter().position(|&r| r == b) {
                Function::Rpdo(k as u8, n)
            } else {
                Function::Other
            }
        }
        _ => Function::Other,
    }
}

/// `base + node`.
pub const fn of(base: u16, node: NodeId) -> u16 {
    base + node.0 as u16
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_function_classifies_back() {
        let n = NodeId::new(5).expect("valid");
        assert_eq!(classify(of(EMCY, n)), Function::Emcy(n));
        assert_eq!(classify(of(TPDO[2], n)), Function::Tpdo(2, n));
        assert_eq!(classify(of(RPDO[3], n)), Function::Rpdo(3, n));
        assert_eq!(classify(of(SDO_TX, n)), Function::SdoTx(n));
        assert_eq!(classify(of(SDO_RX, n)), Function::SdoRx(n));
        assert_eq!(classify(of(HEARTBEAT, n)), Function::Heartbeat(n));
        assert_eq!(classify(0), Function::Nmt);
        assert_eq!(classify(0x80), Function::Sync);
        assert_eq!(classify(0x100), Function::Other);
        assert!(NodeId::new(0).is_none() && NodeId::new(128).is_none());
    }
}
