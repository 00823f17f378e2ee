//! The EPM driver's per-cycle calls never allocate: counted by this test binary's allocator.
//! (One test in its own binary, so that no other test's allocations are counted.)

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use drivers::epm::{EpmLink, EpmLinkConfig};
use hal::Device;
use hal::epm::{EpmCommand, EpmDriver};
use sim_hal::epm::{SimBoardConfig, SimEpmBoard};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: the caller's layout, passed on.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `alloc` above with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn read_status_and_request_do_not_allocate() {
    let (mut board, link) = SimEpmBoard::new(SimBoardConfig::default());
    let mut driver = EpmLink::new(link, EpmLinkConfig::default());
    driver.activate(0).expect("activate");
    let mut in_driver = 0;
    let mut requests = 0;
    for k in 1..=600u64 {
        let now = k * 10_000_000;
        // The simulated board may allocate (its line is a VecDeque); only the driver counts.
        board.advance_to(now);
        let before = ALLOCATIONS.load(Ordering::Relaxed);
        let s = driver.read_status(now);
        if s.value.ready && k % 150 == 0 {
            let cmd = if requests % 2 == 0 {
                EpmCommand::Magnetize
            } else {
                EpmCommand::Demagnetize
            };
            requests += usize::from(driver.request(cmd, now).is_ok());
        }
        in_driver += ALLOCATIONS.load(Ordering::Relaxed) - before;
    }
    assert!(requests >= 2, "pulses were requested ({requests})");
    assert_eq!(in_driver, 0, "allocations inside read_status/request");
}
