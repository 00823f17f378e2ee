//! The force sensor's CAN frame (the Optoforce of §1.3.2). Where each quantity sits in the sensor's frame: CAN identifier, byte offset, width and byte
//! order of the counter, the status and the three force axes. Described in config, so another
//! sensor revision needs no code change; checked once at load ([`FrameLayout::validate`]).

use crate::can::{CanFrame, Frame};
use serde::{Deserialize, Serialize};

/// Byte order of a multi-byte field.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Endian {
    /// Most significant byte first (the Optoforce CAN default).
    #[default]
    Big,
    /// Least significant byte first.
    Little,
}

/// One field of the frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FieldSpec {
    /// First byte, 0-7.
    pub offset: u8,
    /// Width in bytes, 1-4.
    pub len: u8,
    /// Byte order.
    #[serde(default)]
    pub endian: Endian,
    /// Two's complement (the force axes) or unsigned (counter, status).
    #[serde(default)]
    pub signed: bool,
}

impl FieldSpec {
    /// A field at `offset` of `len` bytes.
    pub const fn new(offset: u8, len: u8, endian: Endian, signed: bool) -> Self {
        Self {
            offset,
            len,
            endian,
            signed,
        }
    }

    fn end(&self) -> usize {
        usize::from(self.offset) + usize::from(self.len)
    }

    /// The raw bits of the field in `d`, zero-extended.
    fn raw(&self, d: &[u8; 8]) -> u32 {
        let mut v = 0u32;
        let o = usize::from(self.offset);
        let n = usize::from(self.len).min(4);
        for k in 0..n {
            let b = u32::from(d.get(o + k).copied().unwrap_or(0));
            v = match self.endian {
                Endian::Big => (v << 8) | b,
                Endian::Little => v | (b << (8 * k)),
            };
        }
        v
    }

    /// The field's value, sign-extended when signed.
    pub fn get(&self, d: &[u8; 8]) -> i64 {
        let raw = self.raw(d);
        let bits = 8 * u32::from(self.len.clamp(1, 4));
        if self.signed && bits < 64 && raw & (1 << (bits - 1)) != 0 {
            i64::from(raw) - (1i64 << bits)
        } else {
            i64::from(raw)
        }
    }

    /// Writes `v` (truncated to the field's width) into `d`.
    pub fn put(&self, d: &mut [u8; 8], v: i64) {
        let o = usize::from(self.offset);
        let n = usize::from(self.len).min(4);
        let raw = v as u64;
        for k in 0..n {
            let shift = match self.endian {
                Endian::Big => 8 * (n - 1 - k),
                Endian::Little => 8 * k,
            };
            if let Some(b) = d.get_mut(o + k) {
                *b = (raw >> shift) as u8;
            }
        }
    }

    /// The field's range of values.
    pub fn range(&self) -> (i64, i64) {
        let bits = 8 * u32::from(self.len.clamp(1, 4));
        if self.signed {
            (-(1i64 << (bits - 1)), (1i64 << (bits - 1)) - 1)
        } else {
            (0, (1i64 << bits) - 1)
        }
    }
}

/// The sensor's frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameLayout {
    /// CAN identifier of the data frame.
    pub can_id: u32,
    /// Extended (29-bit) identifier.
    #[serde(default)]
    pub extended: bool,
    /// Data length code the frame has.
    pub dlc: u8,
    /// The sample counter (wraps at its width).
    pub counter: FieldSpec,
    /// The status word (0 = no error on the Optoforce; bits set = a fault).
    pub status: FieldSpec,
    /// Fx, Fy, Fz in counts.
    pub force: [FieldSpec; 3],
}

/// A layout that does not describe a frame: which field and why.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LayoutError {
    /// The key under the layout (`force[1]`, `counter`, `can_id`).
    pub field: &'static str,
    /// Why.
    pub reason: &'static str,
}

/// One decoded frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Sample {
    /// Sample counter.
    pub counter: u32,
    /// Status word.
    pub status: u32,
    /// Fx, Fy, Fz, counts.
    pub counts: [i32; 3],
}

const FIELD_NAMES: [&str; 5] = ["counter", "status", "force[0]", "force[1]", "force[2]"];

impl FrameLayout {
    /// The layout of our robot files (an 8-byte frame at id 0x100: counter u8 at 0, status u8
    /// at 1, Fx, Fy, Fz i16 big-endian at 2, 4, 6). Our choice for the default: the OMD
    /// sensors' CAN option sends a 16-byte record the converter splits; a revision with another
    /// layout only changes the robot file.
    pub const OMD: Self = Self {
        can_id: 0x100,
        extended: false,
        dlc: 8,
        counter: FieldSpec::new(0, 1, Endian::Big, false),
        status: FieldSpec::new(1, 1, Endian::Big, false),
        force: [
            FieldSpec::new(2, 2, Endian::Big, true),
            FieldSpec::new(4, 2, Endian::Big, true),
            FieldSpec::new(6, 2, Endian::Big, true),
        ],
    };

    fn fields(&self) -> [FieldSpec; 5] {
        [
            self.counter,
            self.status,
            self.force[0],
            self.force[1],
            self.force[2],
        ]
    }

    /// Checks that the layout describes a frame: an identifier in range, a DLC of at most 8,
    /// fields 1-4 bytes wide inside the DLC and not overlapping.
    pub fn validate(&self) -> Result<(), LayoutError> {
        let max_id = if self.extended { 0x1FFF_FFFF } else { 0x7FF };
        if self.can_id > max_id {
            return Err(LayoutError {
                field: "can_id",
                reason: "is out of range for its identifier width",
            });
        }
        if self.dlc == 0 || self.dlc > 8 {
            return Err(LayoutError {
                field: "dlc",
                reason: "must be 1-8 (classic CAN)",
            });
        }
        let fields = self.fields();
        for (i, f) in fields.iter().enumerate() {
            if f.len == 0 || f.len > 4 {
                return Err(LayoutError {
                    field: FIELD_NAMES[i],
                    reason: "len must be 1-4 bytes",
                });
            }
            if f.end() > 8 {
                return Err(LayoutError {
                    field: FIELD_NAMES[i],
                    reason: "reaches beyond the 8 bytes of a CAN frame",
                });
            }
            if f.end() > usize::from(self.dlc) {
                return Err(LayoutError {
                    field: FIELD_NAMES[i],
                    reason: "reaches beyond the frame's dlc",
                });
            }
            if i >= 2 && !f.signed {
                return Err(LayoutError {
                    field: FIELD_NAMES[i],
                    reason: "force axes are signed counts",
                });
            }
            for g in fields.iter().take(i) {
                if usize::from(f.offset) < g.end() && usize::from(g.offset) < f.end() {
                    return Err(LayoutError {
                        field: FIELD_NAMES[i],
                        reason: "overlaps an earlier field",
                    });
                }
            }
        }
        Ok(())
    }

    /// True when `f` is the sensor's data frame (identifier and kind; its length is checked by
    /// [`FrameLayout::decode`]).
    pub fn matches(&self, f: &CanFrame) -> bool {
        f.raw_id() == self.can_id
            && f.standard_id().is_none() == self.extended
            && !f.is_remote_frame()
    }

    /// Decodes the sensor's frame; `None` for a frame of another id or of the wrong length.
    pub fn decode(&self, f: &CanFrame) -> Option<Sample> {
        if !self.matches(f) || f.data().len() != usize::from(self.dlc) {
            return None;
        }
        let d = f.data8();
        let axis = |k: usize| self.force[k].get(d).clamp(i32::MIN.into(), i32::MAX.into()) as i32;
        Some(Sample {
            counter: self.counter.get(d) as u32,
            status: self.status.get(d) as u32,
            counts: [axis(0), axis(1), axis(2)],
        })
    }

    /// The frame of `s` (the simulated sensor's); counts saturate at their field's range.
    pub fn encode(&self, s: &Sample) -> Option<CanFrame> {
        let mut d = [0u8; 8];
        self.counter.put(&mut d, i64::from(s.counter));
        self.status.put(&mut d, i64::from(s.status));
        for (f, c) in self.force.iter().zip(s.counts) {
            let (lo, hi) = f.range();
            f.put(&mut d, i64::from(c).clamp(lo, hi));
        }
        CanFrame::from_parts(self.can_id, self.extended, false, self.dlc, d)
    }

    /// The counter's modulus (it wraps at its width).
    pub fn counter_modulus(&self) -> u64 {
        1u64 << (8 * u32::from(self.counter.len.clamp(1, 4)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_both_byte_orders() {
        for endian in [Endian::Big, Endian::Little] {
            let mut l = FrameLayout::OMD;
            for f in &mut l.force {
                f.endian = endian;
            }
            l.validate().expect("a value");
            let s = Sample {
                counter: 200,
                status: 3,
                counts: [-32768, 1234, 32767],
            };
            assert_eq!(l.decode(&l.encode(&s).expect("a value")), Some(s));
        }
    }

    #[test]
    fn big_endian_bytes_are_where_the_layout_says() {
        let l = FrameLayout::OMD;
        let f = l
            .encode(&Sample {
                counter: 7,
                status: 0,
                counts: [-2, 0x0102, 0],
            })
            .expect("a value");
        assert_eq!(f.data(), &[7, 0, 0xFF, 0xFE, 0x01, 0x02, 0, 0]);
    }

    #[test]
    fn saturates_counts() {
        let l = FrameLayout::OMD;
        let f = l
            .encode(&Sample {
                counts: [100_000, -100_000, 0],
                ..Sample::default()
            })
            .expect("a value");
        assert_eq!(l.decode(&f).expect("a value").counts, [32767, -32768, 0]);
    }

    #[test]
    fn refuses_bad_layouts_naming_the_field() {
        let mut l = FrameLayout::OMD;
        l.force[2].offset = 5;
        assert_eq!(l.validate().expect_err("an error").field, "force[2]");
        let mut l = FrameLayout::OMD;
        l.force[2].offset = 7;
        assert_eq!(
            l.validate().expect_err("an error").reason,
            "reaches beyond the 8 bytes of a CAN frame"
        );
        let mut l = FrameLayout::OMD;
        l.can_id = 0x800;
        assert_eq!(l.validate().expect_err("an error").field, "can_id");
        let mut l = FrameLayout::OMD;
        l.counter.len = 0;
        assert_eq!(l.validate().expect_err("an error").field, "counter");
    }

    #[test]
    fn other_frames_do_not_decode() {
        let l = FrameLayout::OMD;
        assert!(
            l.decode(&CanFrame::standard(0x101, &[0; 8]).expect("a value"))
                .is_none()
        );
        assert!(
            l.decode(&CanFrame::standard(0x100, &[0; 7]).expect("a value"))
                .is_none()
        );
    }

    #[test]
    fn any_layout_and_bytes_never_panic() {
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut valid = 0;
        for _ in 0..50_000 {
            let r = next().to_le_bytes();
            let field = |b: u8, c: u8| {
                FieldSpec::new(
                    b % 10,
                    c % 6,
                    if c & 8 == 0 {
                        Endian::Big
                    } else {
                        Endian::Little
                    },
                    c & 16 != 0,
                )
            };
            let mut l = FrameLayout {
                can_id: u32::from(r[0]) << 3,
                extended: false,
                dlc: r[1] % 10,
                counter: field(r[2], r[3]),
                status: field(r[4], r[5]),
                force: [field(r[6], r[7]), field(r[7], r[6]), field(r[5], r[2])],
            };
            if r[1] & 1 == 0 {
                // Half the layouts: the default's fields, shuffled and with random byte orders,
                // so valid layouts are exercised as much as broken ones.
                let mut offs = [0u8, 1, 2, 4, 6];
                offs.swap(2 + usize::from(r[3] % 3), 2 + usize::from(r[4] % 3));
                l = FrameLayout::OMD;
                l.can_id = u32::from(r[0]);
                l.force[0].offset = offs[2];
                l.force[1].offset = offs[3];
                l.force[2].offset = offs[4];
                for (k, f) in l.force.iter_mut().enumerate() {
                    if r[5] >> k & 1 == 1 {
                        f.endian = Endian::Little;
                    }
                }
            }
            let data = next().to_le_bytes();
            if let Some(f) = CanFrame::from_parts(l.can_id, false, false, (next() % 9) as u8, data)
            {
                let _ = l.decode(&f);
            }
            if l.validate().is_ok() {
                valid += 1;
                let s = Sample {
                    counter: 0,
                    status: 0,
                    counts: [i32::from(data[0] as i8), i32::from(data[1] as i8), -1],
                };
                let f = l.encode(&s).expect("a valid layout encodes");
                assert_eq!(l.decode(&f).map(|x| x.counts), Some(s.counts));
            }
        }
        // The loop must have exercised valid layouts too, or it proves nothing about them.
        assert!(valid > 10, "{valid}");
    }
}
