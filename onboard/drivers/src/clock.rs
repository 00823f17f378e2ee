//! The Linux monotonic clock, with absolute-deadline sleeping (`clock_nanosleep(TIMER_ABSTIME)`).

use hal::{Clock, Nanos};

/// `CLOCK_MONOTONIC`: the same time base in every process of the machine, so stamps from a
/// world process and the controller compare directly.
#[derive(Debug, Default, Clone, Copy)]
pub struct MonotonicClock;

/// The current `CLOCK_MONOTONIC` time, ns.
pub fn monotonic_now() -> Nanos {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as Nanos * 1_000_000_000 + ts.tv_nsec as Nanos
}

impl Clock for MonotonicClock {
    fn now(&self) -> Nanos {
        monotonic_now()
    }

    fn sleep_until(&mut self, deadline: Nanos) {
        let ts = libc::timespec {
            tv_sec: (deadline / 1_000_000_000) as libc::time_t,
            tv_nsec: (deadline % 1_000_000_000) as libc::c_long,
        };
        loop {
            // SAFETY: `ts` is a valid timespec; a null remainder is allowed with TIMER_ABSTIME.
            let rc = unsafe {
                libc::clock_nanosleep(
                    libc::CLOCK_MONOTONIC,
                    libc::TIMER_ABSTIME,
                    &ts,
                    std::ptr::null_mut(),
                )
            };
            // EINTR: a signal woke us early; the deadline is absolute, so sleep again.
            if rc != libc::EINTR {
                break;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sleeps_until_an_absolute_deadline() {
        let mut c = MonotonicClock;
        let t0 = c.now();
        let deadline = t0 + 2_000_000;
        c.sleep_until(deadline);
        let t1 = c.now();
        assert!(t1 >= deadline, "woke {} ns early", deadline - t1);
        // A deadline in the past returns at once.
        c.sleep_until(t0);
        assert!(c.now() >= t1);
    }
}
