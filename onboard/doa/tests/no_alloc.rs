//! The DoA cycle allocates nothing: `update` runs many times under a counting global allocator.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use common::{Synth, odom, weave};
use doa::{Doa, DoaConfig, EstimatorKind};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator unchanged; only counts the calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: the caller upholds `alloc`'s contract, which `System` shares.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System.alloc` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: as for `alloc` and `dealloc`.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn update_never_allocates() {
    for kind in [EstimatorKind::FiniteDifference, EstimatorKind::WorldFit] {
        let cfg = DoaConfig {
            estimator: kind,
            ..DoaConfig::default()
        };
        let mut doa = Box::new(Doa::new(&cfg).expect("valid config"));
        let mut synth = Synth::new(&cfg, [0.8, -0.6], 3.0);
        // Readings are made up front so that only `update` runs inside the counted loop.
        let steps = 2_000;
        let poses: Vec<[f64; 3]> = (0..steps).map(|k| weave(k as f64 / 20.0)).collect();
        let readings: Vec<_> = (0..steps)
            .map(|k| {
                let failed: &[usize] = if k > steps / 2 { &[1] } else { &[] };
                synth.readings(poses[k - k % 4], (k - k % 4) as u64 * 50_000_000, failed)
            })
            .collect();
        let mut valid = 0;
        let before = ALLOCATIONS.load(Ordering::SeqCst);
        for k in 0..steps {
            let out = doa.update(k as u64 * 50_000_000, &odom(poses[k], 0.3), &readings[k]);
            valid += usize::from(out.is_valid());
        }
        let after = ALLOCATIONS.load(Ordering::SeqCst);
        assert_eq!(
            after - before,
            0,
            "{kind:?}: {} allocations in {steps} cycles",
            after - before
        );
        assert!(
            valid > steps / 2,
            "{kind:?}: the loop did real work ({valid} valid outputs)"
        );
    }
}
