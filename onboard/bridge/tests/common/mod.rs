//! What the bridge's tests share: a unique iceoryx2 namespace and a free TCP port per test, a
//! bridge running in a thread of the test, and a station-side Zenoh session that connects to it.
#![allow(dead_code)]

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use bridge::{Bridge, BridgeConfig, Report};
use zenoh::Wait;

/// How long a test waits for something that should happen (a loaded CI machine is slow).
pub const PATIENCE: Duration = Duration::from_secs(20);

/// An iceoryx2 namespace no other test (of this or a parallel run) uses.
pub fn unique_ns(what: &str) -> String {
    static N: AtomicU32 = AtomicU32::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    format!(
        "bridge{what}{}x{}x{:x}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed),
        nanos
    )
}

/// A TCP port the OS says is free on the loopback now.
pub fn free_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
    l.local_addr().expect("addr").port()
}

/// A bridge file's text parsed as the command does.
pub fn config(text: &str) -> BridgeConfig {
    bridge::config::parse(Path::new("test.toml"), text).expect("a valid bridge file")
}

/// A bridge running in its own thread (its ports are not `Send`, so it is opened there).
pub struct Running {
    stop: Arc<AtomicBool>,
    handle: JoinHandle<Report>,
}

impl Running {
    /// Opens the bridge of `cfg` in namespace `ns` and waits until it polls.
    pub fn start(cfg: BridgeConfig, ns: &str) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let flag = Arc::clone(&stop);
        let ns = ns.to_string();
        let handle = std::thread::spawn(move || {
            let mut b = Bridge::open(&cfg, &ns, None).expect("the bridge opens");
            ready_tx.send(()).expect("the test waits");
            b.run(&flag);
            b.close()
        });
        ready_rx.recv_timeout(PATIENCE).expect("the bridge is up");
        Self { stop, handle }
    }

    /// Stops the bridge and returns its counts.
    pub fn stop(self) -> Report {
        self.stop.store(true, Ordering::Relaxed);
        self.handle.join().expect("the bridge thread ends")
    }
}

/// The station's side: a Zenoh session in peer mode that connects to the bridge on `port`.
pub fn station(port: u16) -> zenoh::Session {
    let c = bridge::session::zenoh_config(&[], &[format!("tcp/127.0.0.1:{port}")]).expect("config");
    zenoh::open(c).wait().expect("the station's session opens")
}

/// A node of the test's own (the controller's side).
pub fn node(what: &str) -> ipc::IpcNode {
    ipc::open_node(&format!("test-{what}"), None).expect("node")
}

/// Repeats `step` every `every` until it returns `Some`, or panics after [`PATIENCE`] saying
/// what did not happen.
pub fn until<T>(what: &str, every: Duration, mut step: impl FnMut() -> Option<T>) -> T {
    let t0 = Instant::now();
    loop {
        if let Some(v) = step() {
            return v;
        }
        assert!(t0.elapsed() < PATIENCE, "{what}: not within {PATIENCE:?}");
        std::thread::sleep(every);
    }
}
