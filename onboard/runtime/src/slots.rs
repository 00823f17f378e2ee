//! The slot store: every value a cycle moves (a device's reading, an arrived message, a task's
//! output) lives in a named, typed slot allocated at start-up.
//!
//! Slots are grouped by type into arenas; each arena is a `Vec<RefCell<T>>` created once, so a
//! cycle never allocates. Access goes through a port (`PortId`) that the graph resolved to a slot
//! when it was built; the type is checked with a `TypeId` comparison and the borrow with
//! `RefCell::try_borrow`, so a wiring bug is a [`Fault`], never a panic. Interior mutability lets
//! a task hold a reference to an input while it writes an output in the same step.
//!
//! Every slot encodes and decodes itself with `postcard` (fixed layout, no allocation), which is
//! how records store sources and compare sinks bit for bit.

use std::any::{Any, TypeId};
use std::cell::{Cell, Ref, RefCell, RefMut};

use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::task::Fault;

/// A value a slot can hold: plain data that is copied, has a "nothing yet" default, and
/// serialises (for records). Every such type is a signal.
pub trait Signal: Copy + Default + Serialize + DeserializeOwned + 'static {}

impl<T: Copy + Default + Serialize + DeserializeOwned + 'static> Signal for T {}

/// A port of a task, device or iceoryx2 endpoint: resolved to a slot when the graph is built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct PortId(pub(crate) u32);

/// Why a slot's bytes could not be encoded or decoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CodecError {
    /// The buffer is too small for the value.
    BufferFull,
    /// The bytes do not decode as the slot's type.
    Invalid,
    /// The slot is borrowed (a bug: encoding happens between steps).
    Busy,
}

/// One arena of slots of one type, behind a type-erased interface for the store.
pub(crate) trait ErasedArena {
    fn as_any(&self) -> &dyn Any;
    fn add(&mut self) -> usize;
    fn encode(&self, index: usize, out: &mut [u8]) -> Result<usize, CodecError>;
    fn decode(&self, index: usize, bytes: &[u8]) -> Result<(), CodecError>;
    fn reset(&self, index: usize);
}

pub(crate) struct Arena<T> {
    cells: Vec<RefCell<T>>,
}

impl<T: Signal> ErasedArena for Arena<T> {
    fn as_any(&self) -> &dyn Any {
        self
    }

    fn add(&mut self) -> usize {
        self.cells.push(RefCell::new(T::default()));
        self.cells.len() - 1
    }

    fn encode(&self, index: usize, out: &mut [u8]) -> Result<usize, CodecError> {
        let cell = self.cells.get(index).ok_or(CodecError::Invalid)?;
        let v = cell.try_borrow().map_err(|_| CodecError::Busy)?;
        postcard::to_slice(&*v, out)
            .map(|used| used.len())
            .map_err(|_| CodecError::BufferFull)
    }

    fn decode(&self, index: usize, bytes: &[u8]) -> Result<(), CodecError> {
        let cell = self.cells.get(index).ok_or(CodecError::Invalid)?;
        let v: T = postcard::from_bytes(bytes).map_err(|_| CodecError::Invalid)?;
        *cell.try_borrow_mut().map_err(|_| CodecError::Busy)? = v;
        Ok(())
    }

    fn reset(&self, index: usize) {
        if let Some(Ok(mut v)) = self.cells.get(index).map(RefCell::try_borrow_mut) {
            *v = T::default();
        }
    }
}

/// Creates the arena of `T` (a function pointer, so declarations can carry it untyped).
pub(crate) type ArenaMaker = fn() -> Box<dyn ErasedArena>;

pub(crate) fn arena_of<T: Signal>() -> Box<dyn ErasedArena> {
    Box::new(Arena::<T> { cells: Vec::new() })
}

/// The type of a slot: its id, its name (for errors and records) and how to make its arena.
#[derive(Clone, Copy)]
pub struct SlotType {
    pub(crate) id: TypeId,
    /// The Rust type's name.
    pub name: &'static str,
    pub(crate) make: ArenaMaker,
}

impl SlotType {
    /// The slot type of `T`.
    pub fn of<T: Signal>() -> Self {
        Self {
            id: TypeId::of::<T>(),
            name: std::any::type_name::<T>(),
            make: arena_of::<T>,
        }
    }
}

impl std::fmt::Debug for SlotType {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name)
    }
}

impl PartialEq for SlotType {
    fn eq(&self, other: &Self) -> bool {
        self.id == other.id
    }
}

/// A typed handle on a slot, for code outside the tasks (a mission's metrics, tests).
#[derive(Debug)]
pub struct SlotRef<T> {
    slot: usize,
    ty: std::marker::PhantomData<fn() -> T>,
}

impl<T> Clone for SlotRef<T> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<T> Copy for SlotRef<T> {}

/// What the store knows of one slot.
pub struct SlotInfo {
    /// `producer.port`.
    pub name: String,
    /// Its type.
    pub ty: SlotType,
    arena: usize,
    index: usize,
    /// Cycle number + 1 of the last write (0: never written).
    written: Cell<u64>,
}

/// Every slot of a graph, and the map from ports to slots.
pub struct Slots {
    arenas: Vec<Box<dyn ErasedArena>>,
    arena_types: Vec<TypeId>,
    slots: Vec<SlotInfo>,
    ports: Vec<usize>,
    cycle: Cell<u64>,
}

impl Slots {
    /// An empty store (start-up).
    pub(crate) fn new() -> Self {
        Self {
            arenas: Vec::new(),
            arena_types: Vec::new(),
            slots: Vec::new(),
            ports: Vec::new(),
            cycle: Cell::new(0),
        }
    }

    /// Adds a slot `name` of type `ty`; returns its index (start-up).
    pub(crate) fn add(&mut self, name: &str, ty: SlotType) -> usize {
        let arena = match self.arena_types.iter().position(|t| *t == ty.id) {
            Some(a) => a,
            None => {
                self.arenas.push((ty.make)());
                self.arena_types.push(ty.id);
                self.arenas.len() - 1
            }
        };
        let index = self.arenas[arena].add();
        self.slots.push(SlotInfo {
            name: name.to_string(),
            ty,
            arena,
            index,
            written: Cell::new(0),
        });
        self.slots.len() - 1
    }

    /// Points port `port` at slot `slot` (start-up).
    pub(crate) fn bind_port(&mut self, port: PortId, slot: usize) {
        let p = port.0 as usize;
        if self.ports.len() <= p {
            self.ports.resize(p + 1, usize::MAX);
        }
        self.ports[p] = slot;
    }

    /// The slot index of `name`.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.slots.iter().position(|s| s.name == name)
    }

    /// A typed handle on slot `name`; an error saying why not (no such slot, another type).
    pub fn handle<T: Signal>(&self, name: &str) -> Result<SlotRef<T>, String> {
        let slot = self.find(name).ok_or_else(|| format!("no slot {name:?}"))?;
        let have = self.slots[slot].ty;
        if have != SlotType::of::<T>() {
            return Err(format!(
                "slot {name:?} holds {}, not {}",
                have.name,
                std::any::type_name::<T>()
            ));
        }
        Ok(SlotRef {
            slot,
            ty: std::marker::PhantomData,
        })
    }

    /// Reads the slot behind `r` (`None` only while a step holds it, which code between cycles
    /// never sees).
    pub fn read<T: Signal>(&self, r: SlotRef<T>) -> Option<Ref<'_, T>> {
        self.get::<T>(r.slot)
    }

    /// Changes the slot behind `r` between cycles (a test bench's inputs, a mission's fault
    /// injection); marks it written.
    pub fn write<T: Signal>(&self, r: SlotRef<T>, value: T) -> bool {
        match self.get_mut::<T>(r.slot) {
            Some(mut v) => {
                *v = value;
                true
            }
            None => false,
        }
    }

    /// Every slot.
    pub fn infos(&self) -> &[SlotInfo] {
        &self.slots
    }

    /// The slot a port reads or writes.
    pub fn slot_of(&self, port: PortId) -> Option<usize> {
        self.ports
            .get(port.0 as usize)
            .copied()
            .filter(|&s| s < self.slots.len())
    }

    fn cell<T: Signal>(&self, slot: usize) -> Option<&RefCell<T>> {
        let info = self.slots.get(slot)?;
        let arena = self.arenas.get(info.arena)?;
        arena
            .as_any()
            .downcast_ref::<Arena<T>>()?
            .cells
            .get(info.index)
    }

    /// Borrows slot `slot` as a `T` to read.
    pub fn get<T: Signal>(&self, slot: usize) -> Option<Ref<'_, T>> {
        self.cell::<T>(slot)?.try_borrow().ok()
    }

    /// Borrows slot `slot` as a `T` to change, and marks it written in this cycle.
    pub fn get_mut<T: Signal>(&self, slot: usize) -> Option<RefMut<'_, T>> {
        let v = self.cell::<T>(slot)?.try_borrow_mut().ok()?;
        self.mark_written(slot);
        Some(v)
    }

    pub(crate) fn mark_written(&self, slot: usize) {
        if let Some(info) = self.slots.get(slot) {
            info.written.set(self.cycle.get() + 1);
        }
    }

    /// Whether slot `slot` was written in the current cycle.
    pub fn written_this_cycle(&self, slot: usize) -> bool {
        self.slots
            .get(slot)
            .is_some_and(|s| s.written.get() == self.cycle.get() + 1)
    }

    /// Starts cycle `n` (writes from now on count as this cycle's).
    pub(crate) fn begin_cycle(&self, n: u64) {
        self.cycle.set(n);
    }

    /// Encodes slot `slot` into `out`; the bytes used.
    pub fn encode(&self, slot: usize, out: &mut [u8]) -> Result<usize, CodecError> {
        let info = self.slots.get(slot).ok_or(CodecError::Invalid)?;
        self.arenas
            .get(info.arena)
            .ok_or(CodecError::Invalid)?
            .encode(info.index, out)
    }

    /// Decodes `bytes` into slot `slot` and marks it written.
    pub fn decode(&self, slot: usize, bytes: &[u8]) -> Result<(), CodecError> {
        let info = self.slots.get(slot).ok_or(CodecError::Invalid)?;
        self.arenas
            .get(info.arena)
            .ok_or(CodecError::Invalid)?
            .decode(info.index, bytes)?;
        self.mark_written(slot);
        Ok(())
    }

    /// Puts slot `slot` back to its type's default.
    pub fn reset(&self, slot: usize) {
        if let Some(info) = self.slots.get(slot)
            && let Some(a) = self.arenas.get(info.arena)
        {
            a.reset(info.index);
        }
    }

    /// Borrows the slot behind `port` to read.
    pub(crate) fn port<T: Signal>(&self, port: PortId) -> Result<Ref<'_, T>, Fault> {
        self.slot_of(port)
            .and_then(|s| self.get::<T>(s))
            .ok_or(Fault::Port(port))
    }

    /// Borrows the slot behind `port` to change (and marks it written).
    pub(crate) fn port_mut<T: Signal>(&self, port: PortId) -> Result<RefMut<'_, T>, Fault> {
        self.slot_of(port)
            .and_then(|s| self.get_mut::<T>(s))
            .ok_or(Fault::Port(port))
    }

    /// Whether the slot behind `port` was written in this cycle.
    pub(crate) fn port_written(&self, port: PortId) -> bool {
        self.slot_of(port)
            .is_some_and(|s| self.written_this_cycle(s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slots_of_several_types_read_write_and_round_trip() {
        let mut s = Slots::new();
        let a = s.add("t.a", SlotType::of::<f64>());
        let b = s.add("t.b", SlotType::of::<Option<u32>>());
        let c = s.add("t.c", SlotType::of::<f64>());
        s.bind_port(PortId(0), a);
        s.bind_port(PortId(2), b);
        s.begin_cycle(7);
        *s.port_mut::<f64>(PortId(0)).expect("a") = 2.5;
        assert!(s.written_this_cycle(a));
        assert!(!s.written_this_cycle(c));
        // The wrong type and an unbound port are faults, not panics.
        assert_eq!(s.port::<u32>(PortId(0)).err(), Some(Fault::Port(PortId(0))));
        assert!(s.port::<f64>(PortId(1)).is_err());
        // Reading one slot while writing another is fine; the same slot twice is refused.
        let r = s.port::<f64>(PortId(0)).expect("read");
        *s.get_mut::<Option<u32>>(b).expect("b") = Some(3);
        assert!(s.get_mut::<f64>(a).is_none());
        drop(r);
        let mut buf = [0u8; 32];
        let n = s.encode(a, &mut buf).expect("encode");
        s.reset(a);
        assert_eq!(*s.get::<f64>(a).expect("a"), 0.0);
        s.decode(a, &buf[..n]).expect("decode");
        assert_eq!(*s.get::<f64>(a).expect("a"), 2.5);
        assert_eq!(s.decode(b, &[9, 9, 9]), Err(CodecError::Invalid));
        assert_eq!(s.encode(a, &mut [0u8; 2]), Err(CodecError::BufferFull));
    }
}
