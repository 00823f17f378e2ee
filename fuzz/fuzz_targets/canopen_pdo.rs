//! PDO data and mapping entries are outside bytes: building a mapping from entry values and
//! unpacking frames into a dictionary must never panic.
#![no_main]

use canopen::od::{Access, Entry, ObjectDictionary};
use canopen::pdo::{MappedObject, PdoMapping};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut od = ObjectDictionary::<4>::new();
    let _ = od.insert(Entry::u16(0x6040, 0, Access::Rw, 0).mappable());
    let _ = od.insert(Entry::i32(0x60FF, 0, Access::Rw, 0).mappable());
    let _ = od.insert(Entry::u8(0x6060, 0, Access::Rw, 0).mappable());
    let (head, frame) = data.split_at(data.len().min(16));
    let mut m = PdoMapping::default();
    for w in head.chunks_exact(4) {
        let _ = m.push(MappedObject::from_u32(u32::from_le_bytes([w[0], w[1], w[2], w[3]])));
    }
    let _ = m.check(&od);
    let _ = m.unpack(&mut od, &frame[..frame.len().min(8)]);
    let mut out = [0u8; 8];
    let _ = m.pack(&od, &mut out);
    for o in m.objects() {
        if let Some(f) = m.field(o.index, o.sub) {
            let _ = (f.get(&out), f.get_signed(&out));
        }
    }
});
