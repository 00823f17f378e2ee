//! Helper threads beside the control loop (the publishers, the record writer, a trajectory
//! thread): one spawn-and-handshake helper for all of them. It lives here because most of them
//! own an iceoryx2 node of their own, which must be made on the thread that uses it.
//!
//! The thread builds its own state (an iceoryx2 node is not `Send`, so it is made there) and
//! reports success or failure before `spawn` returns, so a helper that cannot start is a
//! start-up error, not a silent gap. Then it steps until asked to stop, parking while idle; the
//! loop hands it data through fixed-size lock-free queues and wakes it with [`Helper::wake`]
//! (a futex wake: no allocation, no lock).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::thread::{JoinHandle, Thread};
use std::time::Duration;

/// What a helper's step did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    /// It did work; step again at once.
    Busy,
    /// Nothing to do: park until woken, or for at most this long.
    Idle(Duration),
    /// Finished: the thread ends.
    Done,
}

/// Whether the helper was asked to stop; a step that runs long checks it.
#[derive(Debug, Clone)]
pub struct StopRequest(Arc<AtomicBool>);

impl StopRequest {
    /// True once a stop was asked for: finish the queued work and return [`Step::Done`].
    pub fn requested(&self) -> bool {
        self.0.load(Ordering::Acquire)
    }
}

/// A running helper thread.
pub struct Helper {
    name: String,
    thread: Thread,
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<()>>,
}

impl Helper {
    /// Starts thread `name`: `setup` builds its state on the thread, then `step` runs until
    /// it returns [`Step::Done`]. Once a stop is asked for ([`StopRequest::requested`]) a step
    /// should finish its queued work and return `Done`. Returns `setup`'s error if it failed.
    pub fn spawn<S, F, P>(name: &str, setup: F, mut step: P) -> Result<Self, String>
    where
        F: FnOnce() -> Result<S, String> + Send + 'static,
        P: FnMut(&mut S, &StopRequest) -> Step + Send + 'static,
    {
        let stop = Arc::new(AtomicBool::new(false));
        let request = StopRequest(stop.clone());
        let (ready_tx, ready_rx) = mpsc::channel::<Result<(), String>>();
        let handle = std::thread::Builder::new()
            .name(name.to_string())
            .spawn(move || {
                let mut state = match setup() {
                    Ok(s) => {
                        let _ = ready_tx.send(Ok(()));
                        s
                    }
                    Err(e) => {
                        let _ = ready_tx.send(Err(e));
                        return;
                    }
                };
                loop {
                    match step(&mut state, &request) {
                        Step::Busy => {}
                        Step::Idle(d) => std::thread::park_timeout(d),
                        Step::Done => break,
                    }
                }
            })
            .map_err(|e| format!("thread {name}: {e}"))?;
        match ready_rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => {
                let _ = handle.join();
                return Err(format!("thread {name}: {e}"));
            }
            Err(_) => return Err(format!("thread {name}: exited during set-up")),
        }
        Ok(Self {
            name: name.to_string(),
            thread: handle.thread().clone(),
            stop,
            handle: Some(handle),
        })
    }

    /// Wakes the thread if it is parked (allocation-free, lock-free).
    pub fn wake(&self) {
        self.thread.unpark();
    }

    /// True while the thread runs.
    pub fn is_running(&self) -> bool {
        self.handle.as_ref().is_some_and(|h| !h.is_finished())
    }

    /// Asks the thread to finish its work and waits for it; false if it panicked.
    pub fn stop(&mut self) -> bool {
        self.stop.store(true, Ordering::Release);
        self.thread.unpark();
        match self.handle.take().map(JoinHandle::join) {
            Some(Err(_)) => {
                log::error!("helper thread {} panicked", self.name);
                false
            }
            _ => true,
        }
    }
}

impl Drop for Helper {
    fn drop(&mut self) {
        self.stop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicU32;

    #[test]
    fn a_helper_starts_steps_and_drains_before_it_stops() {
        let seen = Arc::new(AtomicU32::new(0));
        let s2 = seen.clone();
        let mut h = Helper::spawn(
            "test-helper",
            || Ok(0u32),
            move |n: &mut u32, stop: &StopRequest| {
                let stopping = stop.requested();
                *n += 1;
                s2.store(*n, Ordering::Release);
                if stopping && *n >= 3 {
                    Step::Done
                } else if stopping {
                    Step::Busy
                } else {
                    Step::Idle(Duration::from_millis(1))
                }
            },
        )
        .expect("starts");
        h.wake();
        assert!(h.stop());
        assert!(seen.load(Ordering::Acquire) >= 3);
        assert!(!h.is_running());
    }

    #[test]
    fn a_failed_set_up_is_an_error_naming_the_thread() {
        let e = Helper::spawn(
            "broken",
            || Err::<(), _>("no such device".to_string()),
            |_, _| Step::Done,
        )
        .err()
        .expect("fails");
        assert_eq!(e, "thread broken: no such device");
    }
}
