//! Real-time set-up of the controller thread: `SCHED_FIFO`, `mlockall`, CPU affinity. Each
//! falls back with a warning when the OS refuses (no privilege, no such CPU).

use settings::robot::Realtime;

/// What was applied, and what was refused and why.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct RealtimeReport {
    /// Options in effect.
    pub applied: Vec<String>,
    /// Options refused, with the reason.
    pub refused: Vec<String>,
}

/// Applies `opts` to the calling thread (start-up).
pub fn apply(opts: &Realtime) -> RealtimeReport {
    let mut r = RealtimeReport::default();
    // Always: the default 50 us timer slack would show up as wake-up jitter.
    // SAFETY: plain prctl on the calling thread.
    let rc = unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong) };
    note(&mut r, rc == 0, "timer slack 1 ns".into());
    if opts.mlockall {
        // SAFETY: plain syscall with constant flags.
        let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
        note(&mut r, rc == 0, "mlockall".into());
    }
    if let Some(cpu) = opts.cpu {
        let ok = cpu < libc::CPU_SETSIZE as usize && {
            // SAFETY: `set` is a zeroed cpu_set_t, `cpu` is within CPU_SETSIZE.
            unsafe {
                let mut set: libc::cpu_set_t = std::mem::zeroed();
                libc::CPU_SET(cpu, &mut set);
                libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) == 0
            }
        };
        note(&mut r, ok, format!("cpu affinity {cpu}"));
    }
    if opts.sched_fifo {
        let param = libc::sched_param {
            sched_priority: opts.priority,
        };
        // SAFETY: valid sched_param for the calling thread (pid 0).
        let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
        note(
            &mut r,
            rc == 0,
            format!("SCHED_FIFO priority {}", opts.priority),
        );
    }
    r
}

fn note(r: &mut RealtimeReport, ok: bool, what: String) {
    if ok {
        log::info!("real-time: {what} applied");
        r.applied.push(what);
    } else {
        let why = std::io::Error::last_os_error();
        log::warn!("real-time: {what} refused ({why}); running without it");
        r.refused.push(format!("{what}: {why}"));
    }
}
