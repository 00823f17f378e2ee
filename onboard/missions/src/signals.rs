//! SIGINT/SIGTERM set a flag so loops can stop the base and shut down in order.

use std::sync::atomic::{AtomicBool, Ordering};

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    STOP.store(true, Ordering::Relaxed);
}

/// Installs the handlers (start-up).
pub fn install() {
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        libc::signal(libc::SIGINT, on_signal as *const () as libc::sighandler_t);
        libc::signal(libc::SIGTERM, on_signal as *const () as libc::sighandler_t);
    }
}

/// The flag the handlers set.
pub fn stop_flag() -> &'static AtomicBool {
    &STOP
}

/// True once a stop was asked for.
pub fn stop_requested() -> bool {
    STOP.load(Ordering::Relaxed)
}

/// Asks for a stop as a signal would (a child whose parent is gone).
pub fn request_stop() {
    STOP.store(true, Ordering::Relaxed);
}
