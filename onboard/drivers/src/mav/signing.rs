//! MAVLink 2 message signing (<https://mavlink.io/en/guide/message_signing.html>) with a
//! fixed-size replay table.
//!
//! The `mavlink` crate's `SigningData` keeps its per-stream timestamps in a `HashMap` (it
//! allocates on each new stream) and reads the wall clock on every frame; the control cycle may
//! do neither. So the state lives here, and the crate's own SHA-256/48 over the frame
//! ([`MAVLinkV2MessageRaw::calculate_signature`]) does the cryptography: one implementation of
//! the signature, tested against the crate's `SigningData` by the simulated autopilot.

use hal::Nanos;
use mavlink::dialects::common::MavMessage;
use mavlink::{MAVLinkV2MessageRaw, MavHeader};

use super::parser::Verify;

/// Streams (link id, system, component) whose timestamps are tracked; a new one beyond this
/// replaces the oldest (ours: an autopilot, a radio and a ground station fit).
const STREAMS: usize = 8;

/// Signs what we send and checks what we receive.
#[derive(Clone)]
pub struct Signer {
    key: [u8; 32],
    link_id: u8,
    /// The signing timestamp (10 µs since 2015-01-01) at hal time `origin_ns`.
    base_ts: u64,
    origin_ns: Option<Nanos>,
    last_ts: u64,
    streams: [(u8, u32, u8, u64); STREAMS],
    used: usize,
    next_victim: usize,
}

impl core::fmt::Debug for Signer {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        // Never the key.
        f.debug_struct("Signer")
            .field("link_id", &self.link_id)
            .finish()
    }
}

/// 10 µs since 1 January 2015, the signature timestamp's unit and epoch.
fn wall_ts() -> u64 {
    let us = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_micros());
    (us.saturating_sub(1_420_070_400_000_000) / 10) as u64
}

impl Signer {
    /// A signer with `key` on `link_id`; reads the wall clock once, here (start-up).
    pub fn new(key: [u8; 32], link_id: u8) -> Self {
        Self {
            key,
            link_id,
            base_ts: wall_ts(),
            origin_ns: None,
            last_ts: 0,
            streams: [(0, 0, 0, 0); STREAMS],
            used: 0,
            next_victim: 0,
        }
    }

    fn timestamp(&mut self, now: Nanos) -> u64 {
        let origin = *self.origin_ns.get_or_insert(now);
        let ts = (self.base_ts + now.saturating_sub(origin) / 10_000).max(self.last_ts + 1);
        self.last_ts = ts;
        ts
    }

    /// Encodes `msg` signed into `out`; returns the frame's length.
    pub fn encode(
        &mut self,
        header: MavHeader,
        msg: &MavMessage,
        out: &mut MAVLinkV2MessageRaw,
        now: Nanos,
    ) -> usize {
        *out = MAVLinkV2MessageRaw::new();
        out.serialize_message_for_signing(header, msg);
        *out.signature_link_id_mut() = self.link_id;
        let ts = self.timestamp(now).to_le_bytes();
        out.signature_timestamp_bytes_mut()
            .copy_from_slice(&ts[..6]);
        let mut sig = [0u8; 6];
        out.calculate_signature(&self.key, &mut sig);
        out.signature_value_mut().copy_from_slice(&sig);
        out.raw_bytes().len()
    }
}

impl Verify for Signer {
    /// Accepts signed frames whose signature matches and whose timestamp is newer than the last
    /// of its stream; refuses unsigned frames (a key means the link is signed).
    fn accept(&mut self, raw: &MAVLinkV2MessageRaw) -> bool {
        if raw.incompatibility_flags() & 0x01 == 0 {
            return false;
        }
        let mut sig = [0u8; 6];
        raw.calculate_signature(&self.key, &mut sig);
        if sig != raw.signature_value() {
            return false;
        }
        let key = (raw.signature_link_id(), raw.system_id(), raw.component_id());
        let ts = raw.signature_timestamp();
        let slot = self.streams[..self.used]
            .iter()
            .position(|s| (s.0, s.1, s.2) == key);
        match slot {
            Some(i) if ts <= self.streams[i].3 => false,
            Some(i) => {
                self.streams[i].3 = ts;
                true
            }
            None => {
                // A new stream more than a minute behind our clock is a replay (the spec's rule).
                if ts + 6_000_000 < self.base_ts {
                    return false;
                }
                let i = if self.used < STREAMS {
                    self.used += 1;
                    self.used - 1
                } else {
                    self.next_victim = (self.next_victim + 1) % STREAMS;
                    self.next_victim
                };
                self.streams[i] = (key.0, key.1, key.2, ts);
                true
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::HEARTBEAT_DATA;

    fn hb() -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA::default())
    }

    const H: MavHeader = MavHeader {
        system_id: 1,
        component_id: 1,
        sequence: 0,
    };

    #[test]
    fn our_signature_verifies_with_the_crates_signing_data_and_replays_are_refused() {
        let key = [7u8; 32];
        let mut s = Signer::new(key, 3);
        let mut raw = MAVLinkV2MessageRaw::new();
        s.encode(H, &hb(), &mut raw, 1_000);
        let theirs =
            mavlink::SigningData::from_config(mavlink::SigningConfig::new(key, 3, true, false));
        assert!(theirs.verify_signature(&raw));
        let mut rx = Signer::new(key, 0);
        assert!(rx.accept(&raw));
        assert!(!rx.accept(&raw), "replay accepted");
        let mut wrong = Signer::new([8u8; 32], 0);
        assert!(!wrong.accept(&raw));
        let mut unsigned = MAVLinkV2MessageRaw::new();
        unsigned.serialize_message(H, &hb());
        assert!(!rx.accept(&unsigned));
        // Theirs signed, ours verifies.
        let mut t = MAVLinkV2MessageRaw::new();
        t.serialize_message_for_signing(H, &hb());
        theirs.sign_message(&mut t);
        assert!(Signer::new(key, 0).accept(&t));
    }
}
