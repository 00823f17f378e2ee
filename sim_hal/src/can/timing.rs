//! How long a classic CAN frame occupies the bus (ISO 11898-1 §10.4): every bit from
//! start-of-frame to the end of the intermission, with the stuff bits the frame really needs.
//!
//! The stuffed region (start of frame to the end of the CRC) gets a complementary bit after five
//! equal bits; we build the exact bit sequence, CRC-15 included, and count them (exact stuffing,
//! not the worst case), so the bus load is what a bus analyser would show. [`worst_case_bits`]
//! gives the upper bound for comparison.

use hal::can::{CanFrame, Frame, Id};

/// Bits after the CRC: delimiter, ACK slot, ACK delimiter, 7 EOF, 3 intermission. Never stuffed.
const TAIL_BITS: u32 = 1 + 1 + 1 + 7 + 3;

/// The CAN CRC-15 polynomial x^15 + x^14 + x^10 + x^8 + x^7 + x^4 + x^3 + 1.
const CRC15_POLY: u16 = 0x4599;

struct Bits {
    bits: [u8; 160],
    len: usize,
}

impl Bits {
    fn push(&mut self, value: u32, width: u32) {
        for i in (0..width).rev() {
            self.bits[self.len] = ((value >> i) & 1) as u8;
            self.len += 1;
        }
    }
}

/// The unstuffed bit sequence from start-of-frame to the end of the CRC.
fn stuffed_region(f: &CanFrame) -> Bits {
    let mut b = Bits {
        bits: [0; 160],
        len: 0,
    };
    let rtr = u32::from(f.is_remote_frame());
    b.push(0, 1); // SOF (dominant)
    match f.id() {
        Id::Standard(id) => {
            b.push(u32::from(id.as_raw()), 11);
            b.push(rtr, 1);
            b.push(0, 1); // IDE
            b.push(0, 1); // r0
        }
        Id::Extended(id) => {
            let raw = id.as_raw();
            b.push(raw >> 18, 11);
            b.push(1, 1); // SRR
            b.push(1, 1); // IDE
            b.push(raw & 0x3_FFFF, 18);
            b.push(rtr, 1);
            b.push(0, 2); // r1, r0
        }
    }
    b.push(f.dlc() as u32, 4);
    for &byte in f.data() {
        b.push(u32::from(byte), 8);
    }
    let mut crc: u16 = 0;
    for &bit in &b.bits[..b.len] {
        let next = u16::from(bit) ^ ((crc >> 14) & 1);
        crc = (crc << 1) & 0x7FFF;
        if next == 1 {
            crc ^= CRC15_POLY;
        }
    }
    b.push(u32::from(crc), 15);
    b
}

/// The stuff bits a bit sequence needs: one after every run of five equal bits, the stuff bit
/// starting the next run.
fn stuff_bits(bits: &[u8]) -> u32 {
    let (mut stuffed, mut run, mut last) = (0u32, 0u32, 2u8);
    for &bit in bits {
        if bit == last {
            run += 1;
        } else {
            last = bit;
            run = 1;
        }
        if run == 5 {
            stuffed += 1;
            last ^= 1;
            run = 1;
        }
    }
    stuffed
}

/// The bits the frame occupies on the bus, exact stuffing and the 3-bit intermission included.
pub fn frame_bits(f: &CanFrame) -> u32 {
    let region = stuffed_region(f);
    region.len as u32 + stuff_bits(&region.bits[..region.len]) + TAIL_BITS
}

/// The worst case over all identifiers and data of that length: one stuff bit per four bits
/// after the first of the stuffed region (Davis et al., "Controller Area Network schedulability
/// analysis", 2007, eq. 1).
pub fn worst_case_bits(data_len: usize, extended: bool) -> u32 {
    let region = if extended { 54 } else { 34 } + 8 * data_len.min(8) as u32;
    region + (region - 1) / 4 + TAIL_BITS
}

/// An error frame on the bus: error flag (6), the other nodes' flags (up to 6 more), the
/// delimiter (8) and the intermission (3).
pub const ERROR_FRAME_BITS: u32 = 6 + 6 + 8 + 3;

/// Bus-off recovery: 128 occurrences of 11 recessive bits (ISO 11898-1 §12.1.4.2).
pub const BUS_OFF_RECOVERY_BITS: u32 = 128 * 11;

/// Nanoseconds of `bits` at `bit_rate` bit/s.
pub fn bits_ns(bits: u32, bit_rate: u32) -> u64 {
    u64::from(bits) * 1_000_000_000 / u64::from(bit_rate.max(1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_are_within_the_unstuffed_and_worst_case_bounds() {
        for n in 0..=8usize {
            for id in [0x000u16, 0x080, 0x181, 0x555, 0x7FF] {
                for fill in [0x00u8, 0xFF, 0x55, 0x0F] {
                    let data = [fill; 8];
                    let f = CanFrame::standard(id, &data[..n]).expect("valid");
                    let bits = frame_bits(&f);
                    let unstuffed = 34 + 8 * n as u32 + TAIL_BITS;
                    assert!(
                        bits >= unstuffed && bits <= worst_case_bits(n, false),
                        "{id:#x} {n} {fill:#x}: {bits}"
                    );
                }
            }
        }
        // A SYNC (id 0x80, no data) has 47 bits before stuffing; all-zero data stuffs heavily.
        let sync = CanFrame::standard(0x80, &[]).expect("valid");
        assert!(frame_bits(&sync) >= 47);
        let zeros = CanFrame::standard(0, &[0; 8]).expect("valid");
        let alt = CanFrame::standard(0x555, &[0x55; 8]).expect("valid");
        assert!(frame_bits(&zeros) > frame_bits(&alt));
        assert_eq!(worst_case_bits(8, false), 135);
        assert_eq!(bits_ns(135, 1_000_000), 135_000);
        assert_eq!(stuff_bits(&[0; 9]), 1);
        assert_eq!(stuff_bits(&[0; 10]), 2);
        assert_eq!(stuff_bits(&[0, 0, 0, 0, 0, 1, 1, 1, 1]), 2);
    }
}
