//! Real-time set-up of the controller thread: timer slack, `SCHED_FIFO`, `mlockall`, CPU
//! affinity, and a PM QoS request for zero wake-up latency. Each falls back with a warning when
//! the OS refuses (no privilege, no such CPU, no such device).

use std::fs::File;
use std::io::Write;

use settings::robot::Realtime;

/// A held PM QoS request: while this is alive the kernel keeps the CPUs out of idle states whose
/// exit latency exceeds 0 µs (`/dev/cpu_dma_latency`, as `cyclictest` holds it). Dropping it
/// releases the request.
#[derive(Debug)]
pub struct PmQosGuard {
    _file: File,
}

/// What was applied, and what was refused and why.
#[derive(Debug, Default)]
pub struct RealtimeReport {
    /// Options in effect.
    pub applied: Vec<String>,
    /// Options refused, with the reason.
    pub refused: Vec<String>,
    /// The PM QoS request, held while the loop runs.
    pub guard: Option<PmQosGuard>,
}

/// Opens `/dev/cpu_dma_latency` and writes the latency asked for (0 µs, as a binary `i32`).
fn pm_qos_request() -> std::io::Result<PmQosGuard> {
    let mut f = File::options().write(true).open("/dev/cpu_dma_latency")?;
    f.write_all(&0i32.to_ne_bytes())?;
    Ok(PmQosGuard { _file: f })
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
    if opts.pm_qos {
        match pm_qos_request() {
            Ok(g) => {
                log::info!("real-time: PM QoS 0 us wake-up latency applied");
                r.applied.push("PM QoS 0 us".into());
                r.guard = Some(g);
            }
            Err(e) => {
                log::warn!("real-time: PM QoS 0 us refused ({e}); running without it");
                r.refused.push(format!("PM QoS 0 us: {e}"));
            }
        }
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
