//! `rt_log`: a real-time thread's records reach the program's logger whole (or cut with a
//! mark), in order, without one allocation on that thread; other threads log straight through;
//! a full queue counts what it drops and says so.

use std::alloc::System;
use std::sync::Mutex;

use log::{Level, LevelFilter, Log, Metadata, Record};
use runtime::alloc_count::{CountingAllocator, thread_allocations};
use runtime::rt_log;

#[global_allocator]
static GLOBAL: CountingAllocator<System> = CountingAllocator(System);

/// The program's logger: keeps (thread name, level, target, text).
struct Keep(Mutex<Vec<(String, Level, String, String)>>);

impl Log for Keep {
    fn enabled(&self, m: &Metadata<'_>) -> bool {
        m.level() <= Level::Info
    }

    fn log(&self, r: &Record<'_>) {
        if !self.enabled(r.metadata()) {
            return;
        }
        let who = std::thread::current().name().unwrap_or("").to_string();
        if let Ok(mut v) = self.0.lock() {
            v.push((who, r.level(), r.target().to_string(), r.args().to_string()));
        }
    }

    fn flush(&self) {}
}

static KEPT: Keep = Keep(Mutex::new(Vec::new()));

struct Forward;

impl Log for Forward {
    fn enabled(&self, m: &Metadata<'_>) -> bool {
        KEPT.enabled(m)
    }
    fn log(&self, r: &Record<'_>) {
        KEPT.log(r);
    }
    fn flush(&self) {}
}

fn kept() -> Vec<(String, Level, String, String)> {
    KEPT.0
        .lock()
        .map(|mut v| std::mem::take(&mut *v))
        .unwrap_or_default()
}

// One test: the logger is process-wide.
#[test]
fn realtime_records_are_queued_without_allocating_and_arrive_in_order() {
    rt_log::install(Box::new(Forward), LevelFilter::Info).expect("install");
    assert!(rt_log::install(Box::new(Forward), LevelFilter::Info).is_err());

    // A plain thread logs through at once, on itself.
    std::thread::Builder::new()
        .name("plain".into())
        .spawn(|| log::info!("from a plain thread"))
        .expect("spawn")
        .join()
        .expect("join");
    let k = kept();
    assert_eq!(k.len(), 1);
    assert_eq!(
        (k[0].0.as_str(), k[0].3.as_str()),
        ("plain", "from a plain thread")
    );

    let long = "x".repeat(400);
    let t = std::thread::Builder::new()
        .name("loop".into())
        .spawn(move || {
            rt_log::mark_realtime_thread();
            let before = thread_allocations();
            for i in 0..10 {
                log::warn!("cycle {i}: pulse refused ({:.1} V)", 11.5);
            }
            log::debug!("filtered out");
            log::info!("{long}");
            thread_allocations() - before
        })
        .expect("spawn");
    let allocs = t.join().expect("join");
    assert_eq!(allocs, 0, "allocations on the real-time thread");
    rt_log::flush();
    let k = kept();
    assert_eq!(k.len(), 11, "{k:?}");
    for (i, r) in k.iter().take(10).enumerate() {
        assert_ne!(r.0, "loop", "written by the writer, not the loop");
        assert_eq!(r.1, Level::Warn);
        assert_eq!(r.2, "rt_log");
        assert_eq!(r.3, format!("cycle {i}: pulse refused (11.5 V)"));
    }
    let cut = &k[10].3;
    assert!(
        cut.ends_with('…') && cut.len() <= rt_log::TEXT_LEN,
        "{}",
        cut.len()
    );
    assert!(cut.starts_with("xxxx"));

    // More than the queue holds between two drains: the rest is counted and reported.
    let t = std::thread::spawn(|| {
        rt_log::mark_realtime_thread();
        for i in 0..(rt_log::QUEUE_LEN * 4) {
            log::info!("burst {i}");
        }
    });
    t.join().expect("join");
    rt_log::flush();
    let k = kept();
    let burst = k.iter().filter(|r| r.3.starts_with("burst")).count();
    assert!(burst >= rt_log::QUEUE_LEN, "{burst} delivered");
    assert!(rt_log::dropped() > 0);
    assert_eq!(
        burst as u64 + rt_log::dropped(),
        (rt_log::QUEUE_LEN * 4) as u64
    );
    assert!(
        k.iter()
            .any(|r| r.1 == Level::Warn && r.3.contains("dropped")),
        "the drop is reported"
    );
}
