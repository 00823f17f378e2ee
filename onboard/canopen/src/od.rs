//! The object dictionary: fixed-capacity, sorted entries addressed by (index, sub-index), each
//! with its data type, access and PDO mappability (CiA 301 §7.4). A node implementation (the
//! simulated drive) owns one; SDO and PDO read and write it.

use crate::sdo::AbortCode;

/// The longest value an entry holds (a device name, say); SDO moves it in segments of 7 bytes.
/// Our choice: 48 bytes is a long vendor string and keeps an entry under 64 bytes.
pub const MAX_VALUE: usize = 48;

/// CiA 301 data types (table 44) that the dictionary holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DataType {
    /// BOOLEAN (1 byte on the wire).
    Bool,
    /// INTEGER8.
    I8,
    /// INTEGER16.
    I16,
    /// INTEGER32.
    I32,
    /// UNSIGNED8.
    U8,
    /// UNSIGNED16.
    U16,
    /// UNSIGNED32.
    U32,
    /// VISIBLE_STRING, up to [`MAX_VALUE`] bytes.
    VisibleString,
    /// OCTET_STRING / DOMAIN, up to [`MAX_VALUE`] bytes.
    Octets,
}

impl DataType {
    /// The size of a value of this type; `None` for the variable-length ones.
    pub const fn size(self) -> Option<usize> {
        match self {
            Self::Bool | Self::I8 | Self::U8 => Some(1),
            Self::I16 | Self::U16 => Some(2),
            Self::I32 | Self::U32 => Some(4),
            Self::VisibleString | Self::Octets => None,
        }
    }
}

/// Who may read and write an entry over SDO (CiA 301 §7.4.5).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    /// Read only (the device may change it).
    Ro,
    /// Write only.
    Wo,
    /// Read and write.
    Rw,
    /// Read only, never changes.
    Const,
}

/// One object-dictionary entry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Entry {
    /// The index.
    pub index: u16,
    /// The sub-index.
    pub sub: u8,
    /// Its type.
    pub data_type: DataType,
    /// Its SDO access.
    pub access: Access,
    /// Whether a PDO may map it.
    pub pdo_mappable: bool,
    len: u8,
    bytes: [u8; MAX_VALUE],
}

impl Entry {
    fn numeric(index: u16, sub: u8, data_type: DataType, access: Access, raw: u32) -> Self {
        let len = data_type.size().unwrap_or(4);
        let mut bytes = [0u8; MAX_VALUE];
        bytes[..len].copy_from_slice(&raw.to_le_bytes()[..len]);
        Self {
            index,
            sub,
            data_type,
            access,
            pdo_mappable: false,
            len: len as u8,
            bytes,
        }
    }

    /// An UNSIGNED8 entry.
    pub fn u8(index: u16, sub: u8, access: Access, v: u8) -> Self {
        Self::numeric(index, sub, DataType::U8, access, u32::from(v))
    }

    /// An UNSIGNED16 entry.
    pub fn u16(index: u16, sub: u8, access: Access, v: u16) -> Self {
        Self::numeric(index, sub, DataType::U16, access, u32::from(v))
    }

    /// An UNSIGNED32 entry.
    pub fn u32(index: u16, sub: u8, access: Access, v: u32) -> Self {
        Self::numeric(index, sub, DataType::U32, access, v)
    }

    /// An INTEGER8 entry.
    pub fn i8(index: u16, sub: u8, access: Access, v: i8) -> Self {
        Self::numeric(index, sub, DataType::I8, access, v as u8 as u32)
    }

    /// An INTEGER16 entry.
    pub fn i16(index: u16, sub: u8, access: Access, v: i16) -> Self {
        Self::numeric(index, sub, DataType::I16, access, v as u16 as u32)
    }

    /// An INTEGER32 entry.
    pub fn i32(index: u16, sub: u8, access: Access, v: i32) -> Self {
        Self::numeric(index, sub, DataType::I32, access, v as u32)
    }

    /// A VISIBLE_STRING entry (cut at [`MAX_VALUE`] bytes).
    pub fn string(index: u16, sub: u8, access: Access, s: &str) -> Self {
        let mut e = Self::numeric(index, sub, DataType::VisibleString, access, 0);
        let n = s.len().min(MAX_VALUE);
        e.bytes[..n].copy_from_slice(&s.as_bytes()[..n]);
        e.len = n as u8;
        e
    }

    /// The same entry, mappable into PDOs.
    pub const fn mappable(mut self) -> Self {
        self.pdo_mappable = true;
        self
    }

    /// The value's bytes (little-endian for numbers).
    pub fn value(&self) -> &[u8] {
        &self.bytes[..usize::from(self.len)]
    }

    /// The value as an unsigned number of up to 32 bits (signed values sign-extended).
    pub fn as_u32(&self) -> u32 {
        let b = &self.bytes;
        match self.data_type {
            DataType::I8 => b[0] as i8 as i32 as u32,
            DataType::I16 => i16::from_le_bytes([b[0], b[1]]) as i32 as u32,
            _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]),
        }
    }

    /// Sets the value's bytes after checking the length against the type (a local write: access
    /// is not checked).
    pub fn set(&mut self, data: &[u8]) -> Result<(), AbortCode> {
        match self.data_type.size() {
            Some(n) if data.len() > n => return Err(AbortCode::LengthTooHigh),
            Some(n) if data.len() < n => return Err(AbortCode::LengthTooLow),
            None if data.len() > MAX_VALUE => return Err(AbortCode::LengthTooHigh),
            _ => {}
        }
        self.bytes[..data.len()].copy_from_slice(data);
        self.len = data.len() as u8;
        Ok(())
    }
}

/// Why an entry could not be added.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OdError {
    /// The dictionary is full.
    Full,
    /// The (index, sub-index) is already there.
    Duplicate(u16, u8),
}

/// An object dictionary of at most `N` entries, sorted by (index, sub-index) so that a lookup is
/// a binary search: bounded work inside a cycle.
#[derive(Debug, Clone)]
pub struct ObjectDictionary<const N: usize> {
    entries: heapless::Vec<Entry, N>,
}

impl<const N: usize> Default for ObjectDictionary<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> ObjectDictionary<N> {
    /// An empty dictionary.
    pub const fn new() -> Self {
        Self {
            entries: heapless::Vec::new(),
        }
    }

    fn position(&self, index: u16, sub: u8) -> Result<usize, usize> {
        self.entries
            .binary_search_by(|e| (e.index, e.sub).cmp(&(index, sub)))
    }

    /// Adds an entry (set-up).
    pub fn insert(&mut self, e: Entry) -> Result<(), OdError> {
        match self.position(e.index, e.sub) {
            Ok(_) => Err(OdError::Duplicate(e.index, e.sub)),
            Err(at) => self.entries.insert(at, e).map_err(|_| OdError::Full),
        }
    }

    /// The entry at (index, sub-index).
    pub fn get(&self, index: u16, sub: u8) -> Option<&Entry> {
        self.position(index, sub).ok().map(|i| &self.entries[i])
    }

    /// The entry at (index, sub-index), to change it locally (no access check).
    pub fn get_mut(&mut self, index: u16, sub: u8) -> Option<&mut Entry> {
        self.position(index, sub).ok().map(|i| &mut self.entries[i])
    }

    /// Every entry, sorted by (index, sub-index).
    pub fn entries(&self) -> &[Entry] {
        &self.entries
    }

    /// Whether any entry has this index.
    pub fn has_index(&self, index: u16) -> bool {
        let at = self.position(index, 0).unwrap_or_else(|i| i);
        self.entries.get(at).is_some_and(|e| e.index == index)
    }

    /// The entry for an SDO or PDO access, or the abort code that says why there is none.
    pub fn find(&self, index: u16, sub: u8) -> Result<&Entry, AbortCode> {
        self.get(index, sub).ok_or(if self.has_index(index) {
            AbortCode::NoSubIndex
        } else {
            AbortCode::NoObject
        })
    }

    /// An SDO read: checks access.
    pub fn read(&self, index: u16, sub: u8) -> Result<&Entry, AbortCode> {
        let e = self.find(index, sub)?;
        if e.access == Access::Wo {
            return Err(AbortCode::WriteOnly);
        }
        Ok(e)
    }

    /// An SDO write: checks access and length.
    pub fn write(&mut self, index: u16, sub: u8, data: &[u8]) -> Result<(), AbortCode> {
        let access = self.find(index, sub)?.access;
        if matches!(access, Access::Ro | Access::Const) {
            return Err(AbortCode::ReadOnly);
        }
        self.get_mut(index, sub)
            .ok_or(AbortCode::NoObject)
            .and_then(|e| e.set(data))
    }

    /// A local read of a number (0 when the entry is missing).
    pub fn u32_at(&self, index: u16, sub: u8) -> u32 {
        self.get(index, sub).map_or(0, Entry::as_u32)
    }

    /// A local write of a number, cut to the entry's size (ignored when the entry is missing:
    /// the device's own objects are all inserted at set-up).
    pub fn set_u32(&mut self, index: u16, sub: u8, v: u32) {
        if let Some(e) = self.get_mut(index, sub) {
            let n = e.data_type.size().unwrap_or(4);
            let _ = e.set(&v.to_le_bytes()[..n]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lookups_access_and_lengths() {
        let mut od = ObjectDictionary::<8>::new();
        od.insert(Entry::u16(0x6040, 0, Access::Rw, 0).mappable())
            .expect("room");
        od.insert(Entry::i32(0x6064, 0, Access::Ro, -5))
            .expect("room");
        od.insert(Entry::string(0x1008, 0, Access::Const, "drive"))
            .expect("room");
        od.insert(Entry::u8(0x1018, 0, Access::Wo, 1))
            .expect("room");
        assert_eq!(
            od.insert(Entry::u8(0x1018, 0, Access::Ro, 1)),
            Err(OdError::Duplicate(0x1018, 0))
        );
        assert_eq!(od.u32_at(0x6064, 0) as i32, -5);
        assert_eq!(od.read(0x1008, 0).map(Entry::value), Ok(&b"drive"[..]));
        assert_eq!(od.read(0x1018, 0).err(), Some(AbortCode::WriteOnly));
        assert_eq!(od.read(0x6040, 1).err(), Some(AbortCode::NoSubIndex));
        assert_eq!(od.read(0x2000, 0).err(), Some(AbortCode::NoObject));
        assert_eq!(od.write(0x6064, 0, &[0; 4]), Err(AbortCode::ReadOnly));
        assert_eq!(
            od.write(0x6040, 0, &[1, 2, 3]),
            Err(AbortCode::LengthTooHigh)
        );
        assert_eq!(od.write(0x6040, 0, &[1]), Err(AbortCode::LengthTooLow));
        assert_eq!(od.write(0x6040, 0, &[0x0F, 0]), Ok(()));
        assert_eq!(od.u32_at(0x6040, 0), 0x0F);
        od.set_u32(0x6064, 0, 77);
        assert_eq!(od.u32_at(0x6064, 0), 77);
    }
}
