//! The incoming bytes: MAVLink 2 frames found in a byte stream (a serial line, or the datagrams
//! of a UDP socket), checked (length, incompatibility flags, CRC with the message's CRC_EXTRA,
//! signature when a key is set) and decoded with the `mavlink` crate's common dialect.
//!
//! Written here rather than taken from `mavlink`'s readers because those are blocking `Read`
//! wrappers; this one takes whatever bytes arrived, keeps a partial frame in a fixed buffer for
//! the next call, and never allocates or blocks. Anything that is not a good frame is counted
//! ([`RxStats`]) and skipped, never an error: a noisy line must not stop the MAV.

use mavlink::dialects::common::MavMessage;
use mavlink::{MAVLinkV2MessageRaw, MavHeader, MavlinkVersion, Message};

/// MAVLink 2's start byte.
const STX: u8 = 0xFD;
/// STX and the 9 header bytes.
const HEAD: usize = 10;
const CRC: usize = 2;
const SIGNATURE: usize = 13;
const IFLAG_SIGNED: u8 = 0x01;
/// The largest frame: header, 255 payload bytes, CRC, signature.
pub const MAX_FRAME: usize = HEAD + 255 + CRC + SIGNATURE;

/// What the parser has seen and dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RxStats {
    /// Frames that decoded.
    pub frames: u32,
    /// Bytes outside any frame (noise, MAVLink 1, the rest of a broken frame).
    pub garbage_bytes: u32,
    /// Frames whose CRC did not match.
    pub bad_crc: u32,
    /// Frames with incompatibility flags we do not know (the spec says drop them).
    pub bad_flags: u32,
    /// Frames whose signature was missing or wrong while a key is set.
    pub bad_signature: u32,
    /// Frames of message ids not in the common dialect.
    pub unknown: u32,
    /// Frames with a good CRC whose payload does not decode (an enum value out of range).
    pub undecodable: u32,
}

impl RxStats {
    /// Everything dropped: garbage frames and messages (not counting garbage bytes).
    pub fn dropped_frames(&self) -> u32 {
        self.bad_crc + self.bad_flags + self.bad_signature + self.unknown + self.undecodable
    }
}

/// Checks the signature of signed frames. `Ok(true)` accepts a frame.
pub trait Verify {
    /// Whether a frame (its incompatibility flags say if it is signed) is accepted.
    fn accept(&mut self, raw: &MAVLinkV2MessageRaw) -> bool;
}

/// No key: signed and unsigned frames are accepted alike (the signature is not checked).
#[derive(Debug, Clone, Copy, Default)]
pub struct NoSigning;

impl Verify for NoSigning {
    fn accept(&mut self, _raw: &MAVLinkV2MessageRaw) -> bool {
        true
    }
}

/// An incremental MAVLink 2 frame parser with a fixed buffer.
pub struct FrameParser {
    raw: MAVLinkV2MessageRaw,
    len: usize,
    stats: RxStats,
}

impl Default for FrameParser {
    fn default() -> Self {
        Self::new()
    }
}

impl core::fmt::Debug for FrameParser {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("FrameParser")
            .field("partial", &self.len)
            .field("stats", &self.stats)
            .finish()
    }
}

impl FrameParser {
    /// An empty parser.
    pub const fn new() -> Self {
        Self {
            raw: MAVLinkV2MessageRaw::new(),
            len: 0,
            stats: RxStats {
                frames: 0,
                garbage_bytes: 0,
                bad_crc: 0,
                bad_flags: 0,
                bad_signature: 0,
                unknown: 0,
                undecodable: 0,
            },
        }
    }

    /// What has been seen so far.
    pub fn stats(&self) -> RxStats {
        self.stats
    }

    /// Drops a partial frame (a datagram ended: a frame never spans two).
    pub fn reset(&mut self) {
        self.stats.garbage_bytes += self.len as u32;
        self.len = 0;
    }

    /// Feeds `bytes`; calls `on_message` with each good message. Bounded by `bytes.len()`.
    pub fn push(
        &mut self,
        bytes: &[u8],
        verify: &mut impl Verify,
        mut on_message: impl FnMut(MavHeader, MavMessage),
    ) {
        for &b in bytes {
            if self.len == 0 {
                if b == STX {
                    self.raw.as_mut_slice()[0] = b;
                    self.len = 1;
                } else {
                    self.stats.garbage_bytes += 1;
                }
                continue;
            }
            self.raw.as_mut_slice()[self.len] = b;
            self.len += 1;
            if self.len < 3 {
                continue;
            }
            let buf = self.raw.as_slice();
            let flags = buf[2];
            if flags & !IFLAG_SIGNED != 0 {
                // Unknown incompatibility flags: we cannot even tell the frame's length.
                self.stats.bad_flags += 1;
                self.resync();
                continue;
            }
            let total = HEAD
                + usize::from(buf[1])
                + CRC
                + if flags & IFLAG_SIGNED != 0 {
                    SIGNATURE
                } else {
                    0
                };
            if self.len < total {
                continue;
            }
            self.len = 0;
            if let Some((h, m)) = self.finish(verify) {
                on_message(h, m);
            }
        }
    }

    /// A broken frame: its STX was not a start after all. Count its bytes and hunt again.
    fn resync(&mut self) {
        self.stats.garbage_bytes += self.len as u32;
        self.len = 0;
    }

    fn finish(&mut self, verify: &mut impl Verify) -> Option<(MavHeader, MavMessage)> {
        let raw = &self.raw;
        let id = raw.message_id();
        if MavMessage::default_message_from_id(id).is_none() {
            // The CRC cannot be checked without the message's CRC_EXTRA.
            self.stats.unknown += 1;
            return None;
        }
        if !raw.has_valid_crc::<MavMessage>() {
            self.stats.bad_crc += 1;
            return None;
        }
        if !verify.accept(raw) {
            self.stats.bad_signature += 1;
            return None;
        }
        match MavMessage::parse(MavlinkVersion::V2, id, raw.payload()) {
            Ok(m) => {
                self.stats.frames += 1;
                Some((
                    MavHeader {
                        system_id: raw.system_id(),
                        component_id: raw.component_id(),
                        sequence: raw.sequence(),
                    },
                    m,
                ))
            }
            Err(_) => {
                self.stats.undecodable += 1;
                None
            }
        }
    }
}

/// Encodes `msg` as a MAVLink 2 frame into `out`, unsigned; returns its length.
pub fn encode(header: MavHeader, msg: &MavMessage, out: &mut MAVLinkV2MessageRaw) -> usize {
    *out = MAVLinkV2MessageRaw::new();
    out.serialize_message(header, msg);
    out.raw_bytes().len()
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::common::{ATTITUDE_DATA, HEARTBEAT_DATA};

    fn frame(seq: u8, msg: &MavMessage) -> Vec<u8> {
        let mut raw = MAVLinkV2MessageRaw::new();
        let n = encode(
            MavHeader {
                system_id: 1,
                component_id: 1,
                sequence: seq,
            },
            msg,
            &mut raw,
        );
        raw.raw_bytes()[..n].to_vec()
    }

    #[test]
    fn frames_split_anywhere_and_noise_between_them_are_handled() {
        let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA::default());
        let att = MavMessage::ATTITUDE(ATTITUDE_DATA {
            roll: 0.1,
            ..ATTITUDE_DATA::default()
        });
        let mut bytes = vec![0x00, 0x55, 0xFE, 0x13];
        bytes.extend(frame(1, &hb));
        bytes.extend([0xAA; 7]);
        bytes.extend(frame(2, &att));
        for chunk in [1, 2, 3, 7, 64, bytes.len()] {
            let mut p = FrameParser::new();
            let mut got = Vec::new();
            for c in bytes.chunks(chunk) {
                p.push(c, &mut NoSigning, |h, m| got.push((h.sequence, m)));
            }
            assert_eq!(got.len(), 2, "chunk {chunk}");
            assert_eq!(got[1].1, att);
            assert_eq!(p.stats().garbage_bytes, 11, "chunk {chunk}");
        }
    }

    #[test]
    fn a_bad_crc_and_an_unknown_id_are_counted_and_the_next_frame_still_decodes() {
        let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA::default());
        let mut bad = frame(1, &hb);
        let last = bad.len() - 1;
        bad[last] ^= 0xFF;
        let mut unknown = frame(2, &hb);
        // Message id 0x00FFFF is not in the common dialect.
        unknown[7] = 0xFF;
        unknown[8] = 0xFF;
        let mut p = FrameParser::new();
        let mut n = 0;
        for f in [bad, unknown, frame(3, &hb)] {
            p.push(&f, &mut NoSigning, |_, _| n += 1);
        }
        assert_eq!(n, 1);
        let s = p.stats();
        assert_eq!((s.bad_crc, s.unknown, s.frames), (1, 1, 1), "{s:?}");
    }
}
