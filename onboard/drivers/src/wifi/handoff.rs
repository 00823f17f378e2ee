//! A latest-value handoff from one writer thread to one reader: a triple buffer.
//!
//! The control loop wants the newest readings, never a backlog, so a queue is the wrong shape
//! (it would have to drain it every cycle, and a full queue drops the newest value instead of
//! the oldest). A seqlock needs retries on the reader's side, and its racy copy of non-atomic
//! data is not sound in Rust. A triple buffer gives each side its own slot and swaps the third
//! through one atomic byte: both sides are wait-free (one atomic swap, no loop, no lock, no
//! allocation), and a value is always read whole.

use std::cell::UnsafeCell;
use std::sync::Arc;
use std::sync::atomic::{AtomicU8, Ordering};

/// Set in the shared index when the middle slot holds a value the reader has not taken.
const NEW: u8 = 0b100;
const INDEX: u8 = 0b011;

struct Shared<T> {
    slots: [UnsafeCell<T>; 3],
    /// Index of the middle slot, plus [`NEW`].
    middle: AtomicU8,
}

// SAFETY: at any time each slot belongs to exactly one of writer (its back slot), reader (its
// front slot) or nobody (the middle slot); ownership moves only through the atomic swap of
// `middle`, whose acquire/release ordering publishes the slot's contents. So a `T` is never
// accessed from two threads at once, which is what `Sync` promises for `T: Send`.
unsafe impl<T: Send> Sync for Shared<T> {}

/// The writer's end.
pub struct Writer<T> {
    shared: Arc<Shared<T>>,
    back: u8,
}

/// The reader's end.
pub struct Reader<T> {
    shared: Arc<Shared<T>>,
    front: u8,
}

/// A handoff whose reader sees `initial` until the first write.
pub fn triple_buffer<T: Copy + Send>(initial: T) -> (Writer<T>, Reader<T>) {
    let shared = Arc::new(Shared {
        slots: [
            UnsafeCell::new(initial),
            UnsafeCell::new(initial),
            UnsafeCell::new(initial),
        ],
        middle: AtomicU8::new(1),
    });
    (
        Writer {
            shared: shared.clone(),
            back: 2,
        },
        Reader { shared, front: 0 },
    )
}

impl<T: Copy + Send> Writer<T> {
    /// Publishes `value`, replacing any the reader has not taken yet.
    pub fn write(&mut self, value: T) {
        // SAFETY: the back slot is the writer's alone (see `Shared`'s Sync impl).
        unsafe { *self.shared.slots[self.back as usize].get() = value };
        // Release: the slot's contents before the index; acquire: the reader is done with the
        // slot it hands back.
        let old = self.shared.middle.swap(self.back | NEW, Ordering::AcqRel);
        self.back = old & INDEX;
    }
}

impl<T: Copy + Send> Reader<T> {
    /// The newest published value (the same as last time when nothing new was written).
    pub fn read(&mut self) -> T {
        if self.shared.middle.load(Ordering::Relaxed) & NEW != 0 {
            let old = self.shared.middle.swap(self.front, Ordering::AcqRel);
            self.front = old & INDEX;
        }
        // SAFETY: the front slot is the reader's alone.
        unsafe { *self.shared.slots[self.front as usize].get() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reader_sees_initial_then_latest() {
        let (mut w, mut r) = triple_buffer(0u32);
        assert_eq!(r.read(), 0);
        w.write(1);
        w.write(2);
        assert_eq!(r.read(), 2);
        assert_eq!(r.read(), 2);
        w.write(3);
        assert_eq!(r.read(), 3);
    }

    #[test]
    fn values_are_never_torn_across_threads() {
        // Each value is an array of one repeated number: a torn read would mix two numbers.
        let (mut w, mut r) = triple_buffer([0u64; 16]);
        let t = std::thread::spawn(move || {
            for i in 1..=20_000u64 {
                w.write([i; 16]);
            }
        });
        let mut last = 0;
        for _ in 0..200_000 {
            let v = r.read();
            assert!(v.iter().all(|&x| x == v[0]), "torn read {v:?}");
            assert!(v[0] >= last, "went back from {last} to {}", v[0]);
            last = v[0];
        }
        t.join().expect("writer");
        assert_eq!(r.read()[0], 20_000);
    }
}
