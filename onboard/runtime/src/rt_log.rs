//! Logging from the control loop without allocating.
//!
//! A logger such as `env_logger` formats each record into a heap buffer, so a `log::warn!`
//! inside a driver's read (a refused pulse, a failsafe) would allocate in the cycle, exactly
//! when things go wrong. [`install`] puts [`RtLogger`] in front of the program's logger: on a
//! thread marked real-time ([`mark_realtime_thread`]; the control loop marks its thread when it
//! activates) a record that passes the filter is formatted into a fixed-size buffer (truncated
//! at [`TEXT_LEN`] bytes) and queued; a writer thread hands the queue to the real logger every
//! [`DRAIN_PERIOD`]. Other threads log straight through. The queue is taken with `try_lock`
//! only, so the loop never waits for the writer; a record that finds the queue busy or full is
//! counted, and the count is logged. [`flush`] empties the queue at once (before exit).

use core::cell::Cell;
use core::fmt::Write as _;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, OnceLock};
use std::time::Duration;

use log::{Level, Log, Metadata, Record};

/// Bytes of a queued message (longer ones are cut, ending in `…`).
pub const TEXT_LEN: usize = 240;
/// Bytes of a queued target (module path).
pub const TARGET_LEN: usize = 64;
/// Messages the queue holds between two drains (ours: 64 per 20 ms is far above what a
/// cycle logs even in a fault storm; more are counted as dropped).
pub const QUEUE_LEN: usize = 64;
/// How often the writer thread empties the queue.
pub const DRAIN_PERIOD: Duration = Duration::from_millis(20);

struct Entry {
    level: Level,
    target: heapless::String<TARGET_LEN>,
    text: heapless::String<TEXT_LEN>,
}

static QUEUE: Mutex<heapless::Deque<Entry, QUEUE_LEN>> = Mutex::new(heapless::Deque::new());
static DROPPED: AtomicU64 = AtomicU64::new(0);
static INNER: OnceLock<Box<dyn Log>> = OnceLock::new();

thread_local! {
    static REALTIME: Cell<bool> = const { Cell::new(false) };
}

/// Marks the calling thread real-time: its records are queued, never formatted on the heap.
pub fn mark_realtime_thread() {
    REALTIME.with(|r| r.set(true));
}

/// True when the calling thread is marked real-time.
pub fn is_realtime_thread() -> bool {
    REALTIME.with(Cell::get)
}

/// Records dropped because the queue was busy or full, since start.
pub fn dropped() -> u64 {
    DROPPED.load(Ordering::Relaxed)
}

/// A `String` that keeps what fits and marks the cut.
struct Truncating<'a, const N: usize>(&'a mut heapless::String<N>, bool);

impl<const N: usize> core::fmt::Write for Truncating<'_, N> {
    fn write_str(&mut self, s: &str) -> core::fmt::Result {
        if self.1 {
            return Ok(());
        }
        for c in s.chars() {
            if self.0.push(c).is_err() {
                self.1 = true;
                // Room for the mark: drop characters until it fits.
                while self.0.push('…').is_err() {
                    if self.0.pop().is_none() {
                        break;
                    }
                }
                break;
            }
        }
        Ok(())
    }
}

/// The logger in front of the program's.
pub struct RtLogger;

impl Log for RtLogger {
    fn enabled(&self, metadata: &Metadata<'_>) -> bool {
        INNER.get().is_some_and(|l| l.enabled(metadata))
    }

    fn log(&self, record: &Record<'_>) {
        let Some(inner) = INNER.get() else {
            return;
        };
        if !inner.enabled(record.metadata()) {
            return;
        }
        if !is_realtime_thread() {
            inner.log(record);
            return;
        }
        let mut e = Entry {
            level: record.level(),
            target: heapless::String::new(),
            text: heapless::String::new(),
        };
        let _ = Truncating(&mut e.target, false).write_str(record.target());
        let _ = write!(Truncating(&mut e.text, false), "{}", record.args());
        let queued = match QUEUE.try_lock() {
            Ok(mut q) => q.push_back(e).is_ok(),
            Err(_) => false,
        };
        if !queued {
            DROPPED.fetch_add(1, Ordering::Relaxed);
        }
    }

    fn flush(&self) {
        drain();
        if let Some(inner) = INNER.get() {
            inner.flush();
        }
    }
}

static LOGGER: RtLogger = RtLogger;

/// Hands the queued records to the program's logger (on the calling thread).
fn drain() {
    let Some(inner) = INNER.get() else {
        return;
    };
    let mut batch = Vec::new();
    if let Ok(mut q) = QUEUE.lock() {
        while let Some(e) = q.pop_front() {
            batch.push(e);
        }
    }
    for e in &batch {
        inner.log(
            &Record::builder()
                .level(e.level)
                .target(e.target.as_str())
                .args(format_args!("{}", e.text))
                .build(),
        );
    }
    static REPORTED: AtomicU64 = AtomicU64::new(0);
    let d = DROPPED.load(Ordering::Relaxed);
    let before = REPORTED.swap(d, Ordering::Relaxed);
    if d > before {
        inner.log(
            &Record::builder()
                .level(Level::Warn)
                .target("runtime::rt_log")
                .args(format_args!(
                    "{} log records of the real-time thread dropped (queue busy or full)",
                    d - before
                ))
                .build(),
        );
    }
}

/// Installs [`RtLogger`] in front of `inner` with `max_level`, and starts the writer thread.
/// Once per process; a second call (or another logger already installed) is an error.
pub fn install(inner: Box<dyn Log>, max_level: log::LevelFilter) -> Result<(), String> {
    INNER
        .set(inner)
        .map_err(|_| "rt_log: already installed".to_string())?;
    log::set_logger(&LOGGER).map_err(|e| format!("rt_log: {e}"))?;
    log::set_max_level(max_level);
    std::thread::Builder::new()
        .name("rt-log".into())
        .spawn(|| {
            loop {
                std::thread::sleep(DRAIN_PERIOD);
                drain();
            }
        })
        .map_err(|e| format!("rt_log: writer thread: {e}"))?;
    Ok(())
}

/// Empties the queue now (call before the process exits).
pub fn flush() {
    log::logger().flush();
}
