//! PDO mapping and communication parameters (CiA 301 §7.2.2, §7.5.2.35-38): which dictionary
//! entries a PDO carries at which bytes, and when it is sent.
//!
//! One [`PdoMapping`] serves both ends: the node packs and unpacks its dictionary with it, and
//! the client that configured the mapping over SDO reads and writes the same bytes through
//! [`Field`]s, so the layout is written once.

use crate::od::ObjectDictionary;
use crate::sdo::AbortCode;

/// RPDO communication parameter indexes, 0x1400 + n (CiA 301 §7.5.2.35).
pub const RPDO_COMM: u16 = 0x1400;
/// RPDO mapping parameter indexes, 0x1600 + n.
pub const RPDO_MAP: u16 = 0x1600;
/// TPDO communication parameter indexes, 0x1800 + n.
pub const TPDO_COMM: u16 = 0x1800;
/// TPDO mapping parameter indexes, 0x1A00 + n.
pub const TPDO_MAP: u16 = 0x1A00;
/// Bit 31 of a PDO COB-ID entry (sub 1): the PDO does not exist / is not valid.
pub const COB_INVALID: u32 = 0x8000_0000;
/// Transmission type 0xFF: event-driven (device profile); 0x01..=0xF0: every n-th SYNC.
pub const TRANSMISSION_EVENT: u8 = 0xFF;

/// One mapped object: an entry of the dictionary and its length in bits (a mapping entry's
/// value is `index << 16 | sub << 8 | bits`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MappedObject {
    /// Object index.
    pub index: u16,
    /// Sub-index.
    pub sub: u8,
    /// Length in bits (8, 16 or 32 here: byte-aligned mappings only).
    pub bits: u8,
}

impl MappedObject {
    /// A mapped object.
    pub const fn new(index: u16, sub: u8, bits: u8) -> Self {
        Self { index, sub, bits }
    }

    /// The value of its mapping entry (0x1600/0x1A00 sub 1..=8).
    pub const fn to_u32(self) -> u32 {
        (self.index as u32) << 16 | (self.sub as u32) << 8 | self.bits as u32
    }

    /// The object of a mapping entry's value.
    pub const fn from_u32(v: u32) -> Self {
        Self {
            index: (v >> 16) as u16,
            sub: (v >> 8) as u8,
            bits: v as u8,
        }
    }
}

/// Where a mapped object sits in the PDO's data bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Field {
    /// First byte.
    pub offset: u8,
    /// Bytes.
    pub len: u8,
}

impl Field {
    /// Writes the low `len` bytes of `v` (little-endian).
    pub fn put(self, data: &mut [u8; 8], v: u32) {
        let (o, n) = (usize::from(self.offset), usize::from(self.len));
        data[o..o + n].copy_from_slice(&v.to_le_bytes()[..n]);
    }

    /// Reads the field as unsigned.
    pub fn get(self, data: &[u8; 8]) -> u32 {
        let (o, n) = (usize::from(self.offset), usize::from(self.len));
        let mut b = [0u8; 4];
        b[..n].copy_from_slice(&data[o..o + n]);
        u32::from_le_bytes(b)
    }

    /// Reads the field as signed (sign-extended from its length).
    pub fn get_signed(self, data: &[u8; 8]) -> i32 {
        let shift = 32 - 8 * u32::from(self.len);
        ((self.get(data) << shift) as i32) >> shift
    }
}

/// Why a mapping is refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MappingError {
    /// More than 8 objects or 64 bits (abort 0x0604_0042).
    TooLong,
    /// A length that is not 8, 16 or 32 bits.
    NotByteAligned,
}

/// The objects one PDO carries, in order.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct PdoMapping {
    objects: heapless::Vec<MappedObject, 8>,
}

impl PdoMapping {
    /// A mapping of `objects` (at most 8, at most 64 bits, byte-aligned).
    pub fn new(objects: &[MappedObject]) -> Result<Self, MappingError> {
        let mut m = Self::default();
        for &o in objects {
            m.push(o)?;
        }
        Ok(m)
    }

    /// Appends an object.
    pub fn push(&mut self, o: MappedObject) -> Result<(), MappingError> {
        if !matches!(o.bits, 8 | 16 | 32) {
            return Err(MappingError::NotByteAligned);
        }
        if self.bits() + u32::from(o.bits) > 64 {
            return Err(MappingError::TooLong);
        }
        self.objects.push(o).map_err(|_| MappingError::TooLong)
    }

    /// The mapped objects.
    pub fn objects(&self) -> &[MappedObject] {
        &self.objects
    }

    /// Total length in bits.
    pub fn bits(&self) -> u32 {
        self.objects.iter().map(|o| u32::from(o.bits)).sum()
    }

    /// The PDO's data length in bytes.
    pub fn len_bytes(&self) -> usize {
        (self.bits() / 8) as usize
    }

    /// Where (index, sub) sits in the data bytes.
    pub fn field(&self, index: u16, sub: u8) -> Option<Field> {
        let mut offset = 0u8;
        for o in &self.objects {
            if (o.index, o.sub) == (index, sub) {
                return Some(Field {
                    offset,
                    len: o.bits / 8,
                });
            }
            offset += o.bits / 8;
        }
        None
    }

    /// Reads the mapping a node holds at `map_index` (0x1600 + n or 0x1A00 + n).
    pub fn from_od<const N: usize>(
        od: &ObjectDictionary<N>,
        map_index: u16,
    ) -> Result<Self, AbortCode> {
        let count = od.find(map_index, 0)?.as_u32().min(8) as u8;
        let mut m = Self::default();
        for sub in 1..=count {
            let o = MappedObject::from_u32(od.find(map_index, sub)?.as_u32());
            m.push(o).map_err(|_| AbortCode::PdoLength)?;
        }
        Ok(m)
    }

    /// Checks that a node can map every object: it exists, is mappable and has the length.
    pub fn check<const N: usize>(&self, od: &ObjectDictionary<N>) -> Result<(), AbortCode> {
        for o in &self.objects {
            let e = od.find(o.index, o.sub)?;
            if !e.pdo_mappable {
                return Err(AbortCode::NotMappable);
            }
            if e.value().len() * 8 != usize::from(o.bits) {
                return Err(AbortCode::PdoLength);
            }
        }
        Ok(())
    }

    /// Packs the mapped entries of `od` into PDO bytes (a TPDO); the data length.
    pub fn pack<const N: usize>(
        &self,
        od: &ObjectDictionary<N>,
        out: &mut [u8; 8],
    ) -> Result<usize, AbortCode> {
        let mut at = 0usize;
        for o in &self.objects {
            let v = od.find(o.index, o.sub)?.value();
            let n = usize::from(o.bits / 8);
            if v.len() < n || at + n > 8 {
                return Err(AbortCode::PdoLength);
            }
            out[at..at + n].copy_from_slice(&v[..n]);
            at += n;
        }
        Ok(at)
    }

    /// Unpacks PDO bytes into the mapped entries of `od` (an RPDO); a frame shorter than the
    /// mapping is refused whole (CiA 301: EMCY 0x8210).
    pub fn unpack<const N: usize>(
        &self,
        od: &mut ObjectDictionary<N>,
        data: &[u8],
    ) -> Result<(), AbortCode> {
        if data.len() < self.len_bytes() {
            return Err(AbortCode::PdoLength);
        }
        let mut at = 0usize;
        for o in &self.objects {
            let n = usize::from(o.bits / 8);
            let e = od.get_mut(o.index, o.sub).ok_or(AbortCode::NoObject)?;
            e.set(&data[at..at + n])?;
            at += n;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::od::{Access, Entry};

    #[test]
    fn pack_unpack_and_client_fields_agree() {
        let mut od = ObjectDictionary::<8>::new();
        od.insert(Entry::u16(0x6041, 0, Access::Ro, 0x0627).mappable())
            .expect("room");
        od.insert(Entry::i32(0x6064, 0, Access::Ro, -123_456).mappable())
            .expect("room");
        od.insert(Entry::i16(0x6077, 0, Access::Ro, -300).mappable())
            .expect("room");
        od.insert(Entry::u8(0x1001, 0, Access::Ro, 0))
            .expect("room");
        let m = PdoMapping::new(&[
            MappedObject::new(0x6041, 0, 16),
            MappedObject::new(0x6064, 0, 32),
            MappedObject::new(0x6077, 0, 16),
        ])
        .expect("fits");
        assert_eq!((m.bits(), m.len_bytes()), (64, 8));
        m.check(&od).expect("mappable");
        let mut data = [0u8; 8];
        assert_eq!(m.pack(&od, &mut data), Ok(8));
        let pos = m.field(0x6064, 0).expect("mapped");
        assert_eq!(
            (pos, pos.get_signed(&data)),
            (Field { offset: 2, len: 4 }, -123_456)
        );
        assert_eq!(m.field(0x6077, 0).expect("mapped").get_signed(&data), -300);
        assert_eq!(m.field(0x6041, 0).expect("mapped").get(&data), 0x0627);

        let mut other = od.clone();
        other.set_u32(0x6064, 0, 0);
        m.unpack(&mut other, &data).expect("unpacks");
        assert_eq!(other.u32_at(0x6064, 0) as i32, -123_456);
        assert_eq!(m.unpack(&mut other, &data[..7]), Err(AbortCode::PdoLength));

        let bad = PdoMapping::new(&[MappedObject::new(0x1001, 0, 8)]).expect("fits");
        assert_eq!(bad.check(&od), Err(AbortCode::NotMappable));
        let wrong_len = PdoMapping::new(&[MappedObject::new(0x6041, 0, 32)]).expect("fits");
        assert_eq!(wrong_len.check(&od), Err(AbortCode::PdoLength));
        assert_eq!(
            PdoMapping::new(&[MappedObject::new(1, 0, 32); 3]),
            Err(MappingError::TooLong)
        );
        assert_eq!(
            PdoMapping::new(&[MappedObject::new(1, 0, 12)]),
            Err(MappingError::NotByteAligned)
        );
        let o = MappedObject::new(0x60FF, 0, 32);
        assert_eq!(
            (o.to_u32(), MappedObject::from_u32(o.to_u32())),
            (0x60FF_0020, o)
        );
    }
}
