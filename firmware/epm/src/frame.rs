//! UART framing: each message with its CRC-16, COBS-encoded, ended by a zero byte.
//!
//! `frame = COBS(message ‖ crc16_le(message)) ‖ 0x00`. COBS removes every zero from the encoded
//! bytes, so a zero always ends a frame and a receiver that starts mid-stream, or loses bytes,
//! is back in step at the next zero. The CRC is CRC-16/IBM-3740 (CCITT-FALSE: polynomial 0x1021,
//! initial value 0xFFFF): on frames of at most 10 bytes it detects every error of up to three
//! bits and every burst of up to 16, at two bytes of overhead where a CRC-32 would take four of
//! an 8-byte message's 12 on the wire (see `PROTOCOL.md`). On CAN neither is used: the CAN
//! controller delimits frames and checks its own CRC-15.

use crc::{CRC_16_IBM_3740, Crc, NoTable};
use heapless::{Deque, Vec};

use crate::io::{ByteLink, LinkError};
use crate::message::{MAX_MESSAGE, MessageBytes};

/// The CRC: bitwise, no table (frames are at most 10 bytes; 512 bytes of flash saved).
const CRC16: Crc<u16, NoTable> = Crc::<u16, NoTable>::new(&CRC_16_IBM_3740);

/// Message plus CRC, bytes.
const MAX_RAW: usize = MAX_MESSAGE + 2;

/// The longest COBS-encoded frame without its delimiter, bytes.
pub const MAX_ENCODED: usize = cobs::max_encoding_length(MAX_RAW);

/// The longest frame on the wire, delimiter included, bytes.
pub const MAX_FRAME: usize = MAX_ENCODED + 1;

/// A frame's bytes.
pub type FrameBytes = Vec<u8, MAX_FRAME>;

/// The CRC-16 of `bytes`.
pub fn crc16(bytes: &[u8]) -> u16 {
    CRC16.checksum(bytes)
}

/// The frame of a message.
pub fn encode_frame(message: &MessageBytes) -> FrameBytes {
    let mut raw = [0u8; MAX_RAW];
    let n = message.len();
    raw[..n].copy_from_slice(message);
    raw[n..n + 2].copy_from_slice(&crc16(message).to_le_bytes());
    let mut out = [0u8; MAX_FRAME];
    // `MAX_ENCODED` is the bound for `n + 2 <= MAX_RAW` bytes, so this cannot fail.
    let len = cobs::try_encode(&raw[..n + 2], &mut out[..MAX_ENCODED]).unwrap_or(0);
    out[len] = 0;
    let mut frame = FrameBytes::new();
    let _ = frame.extend_from_slice(&out[..=len]);
    frame
}

/// Why a frame was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameError {
    /// More bytes than the longest frame before a delimiter.
    TooLong,
    /// The bytes are not valid COBS.
    Cobs,
    /// Fewer bytes than a two-byte message and its CRC.
    TooShort,
    /// The CRC does not match.
    Crc,
}

/// A streaming frame decoder: bytes in, messages (their bytes, CRC checked) out.
#[derive(Debug, Clone, Default)]
pub struct FrameDecoder {
    buf: Vec<u8, MAX_ENCODED>,
    overflow: bool,
}

impl FrameDecoder {
    /// A decoder waiting for the first frame.
    pub const fn new() -> Self {
        Self {
            buf: Vec::new(),
            overflow: false,
        }
    }

    /// Takes one byte; at a delimiter returns the frame's message or why it was dropped.
    /// Delimiters with nothing before them (idle line, resynchronisation) give `None`.
    pub fn push(&mut self, byte: u8) -> Option<Result<MessageBytes, FrameError>> {
        if byte != 0 {
            if self.buf.push(byte).is_err() {
                self.overflow = true;
            }
            return None;
        }
        let overflow = core::mem::replace(&mut self.overflow, false);
        if overflow {
            self.buf.clear();
            return Some(Err(FrameError::TooLong));
        }
        if self.buf.is_empty() {
            return None;
        }
        let result = decode_frame(&self.buf);
        self.buf.clear();
        Some(result)
    }
}

impl FrameDecoder {
    /// Reads what `link` has (one read of at most `buf.len()` bytes) and passes every frame
    /// that ends in it to `on_frame`; returns the bytes read.
    pub fn read_from<L: ByteLink>(
        &mut self,
        link: &mut L,
        buf: &mut [u8],
        mut on_frame: impl FnMut(Result<MessageBytes, FrameError>),
    ) -> Result<usize, LinkError> {
        let n = link.read(buf)?.min(buf.len());
        for &b in &buf[..n] {
            if let Some(r) = self.push(b) {
                on_frame(r);
            }
        }
        Ok(n)
    }
}

/// Frames waiting for a link that takes bytes when it can: whole frames in, any number of
/// bytes out per flush. A frame that does not fit is refused whole, never cut.
#[derive(Debug, Clone, Default)]
pub struct FrameQueue<const N: usize> {
    bytes: Deque<u8, N>,
    dropped: u32,
}

impl<const N: usize> FrameQueue<N> {
    /// An empty queue.
    pub const fn new() -> Self {
        Self {
            bytes: Deque::new(),
            dropped: 0,
        }
    }

    /// Queues a frame; `false` (and counted as dropped) when it does not fit.
    pub fn push(&mut self, frame: &[u8]) -> bool {
        if N - self.bytes.len() < frame.len() {
            self.dropped = self.dropped.saturating_add(1);
            return false;
        }
        for &b in frame {
            let _ = self.bytes.push_back(b);
        }
        true
    }

    /// Gives the link as many queued bytes as it takes now.
    pub fn flush<L: ByteLink>(&mut self, link: &mut L) -> Result<(), LinkError> {
        while !self.bytes.is_empty() {
            let (front, _) = self.bytes.as_slices();
            let n = link.write(front)?.min(front.len());
            if n == 0 {
                break;
            }
            for _ in 0..n {
                self.bytes.pop_front();
            }
        }
        Ok(())
    }

    /// Drops everything queued.
    pub fn clear(&mut self) {
        self.bytes.clear();
    }

    /// True when nothing waits.
    pub fn is_empty(&self) -> bool {
        self.bytes.is_empty()
    }

    /// Frames refused since the start because they did not fit.
    pub fn dropped(&self) -> u32 {
        self.dropped
    }
}

/// Decodes one frame's bytes without their delimiter.
pub fn decode_frame(encoded: &[u8]) -> Result<MessageBytes, FrameError> {
    if encoded.len() > MAX_ENCODED {
        return Err(FrameError::TooLong);
    }
    let mut raw = [0u8; MAX_ENCODED];
    let n = cobs::decode(encoded, &mut raw).map_err(|_| FrameError::Cobs)?;
    if n < 4 {
        return Err(FrameError::TooShort);
    }
    if n > MAX_RAW {
        return Err(FrameError::TooLong);
    }
    let (message, crc) = raw[..n].split_at(n - 2);
    if crc16(message).to_le_bytes() != [crc[0], crc[1]] {
        return Err(FrameError::Crc);
    }
    let mut out = MessageBytes::new();
    let _ = out.extend_from_slice(message);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn msg(b: &[u8]) -> MessageBytes {
        let mut m = MessageBytes::new();
        m.extend_from_slice(b).expect("short");
        m
    }

    fn decode_all(
        d: &mut FrameDecoder,
        bytes: &[u8],
    ) -> heapless::Vec<Result<MessageBytes, FrameError>, 8> {
        let mut out = heapless::Vec::new();
        for &b in bytes {
            if let Some(r) = d.push(b) {
                out.push(r).expect("few frames");
            }
        }
        out
    }

    #[test]
    fn crc_is_ccitt_false() {
        // The catalogue's check value: CRC-16/IBM-3740 of "123456789" is 0x29B1.
        assert_eq!(crc16(b"123456789"), 0x29b1);
    }

    #[test]
    fn the_examples_of_protocol_md_are_what_the_code_sends() {
        let f = |b: &[u8]| encode_frame(&msg(b)).to_vec();
        assert_eq!(f(&[0x01, 1]), [0x05, 0x01, 0x01, 0x1f, 0x3e, 0x00]);
        assert_eq!(f(&[0x03, 3]), [0x05, 0x03, 0x03, 0x3f, 0x78, 0x00]);
        assert_eq!(
            f(&[0x06, 4, 1, 0xc4, 0x09, 0, 0]),
            [
                0x06, 0x06, 0x04, 0x01, 0xc4, 0x09, 0x01, 0x03, 0xdf, 0x1b, 0x00
            ]
        );
        assert_eq!(f(&[0x81, 3, 3]), [0x06, 0x81, 0x03, 0x03, 0xc6, 0xa5, 0x00]);
    }

    #[test]
    fn frames_round_trip_with_zeros_inside() {
        let m = msg(&[0x06, 0, 1, 0, 0, 0, 0]);
        let f = encode_frame(&m);
        assert!(f.len() <= MAX_FRAME);
        assert_eq!(f.last(), Some(&0));
        assert!(f[..f.len() - 1].iter().all(|&b| b != 0));
        let mut d = FrameDecoder::new();
        let got = decode_all(&mut d, &f);
        assert_eq!(got.as_slice(), &[Ok(m)]);
        let full = msg(&[0xff; 8]);
        assert_eq!(encode_frame(&full).len(), MAX_FRAME);
    }

    #[test]
    fn damage_is_reported_and_the_next_frame_decodes() {
        let m = msg(&[0x01, 7]);
        let good = encode_frame(&m);
        let mut flipped = good.clone();
        flipped[1] ^= 0x10;
        let mut stream: heapless::Vec<u8, 64> = heapless::Vec::new();
        stream.extend_from_slice(&[0, 0]).expect("room"); // idle delimiters
        stream.extend_from_slice(&flipped).expect("room");
        stream.extend_from_slice(&[1; 20]).expect("room"); // garbage, too long
        stream.push(0).expect("room");
        stream.extend_from_slice(&[2, 5, 0]).expect("room"); // too short
        stream.extend_from_slice(&good).expect("room");
        let mut d = FrameDecoder::new();
        let got = decode_all(&mut d, &stream);
        assert_eq!(
            got.as_slice(),
            &[
                Err(FrameError::Crc),
                Err(FrameError::TooLong),
                Err(FrameError::TooShort),
                Ok(m)
            ]
        );
    }
}
