//! The iceoryx2 hop against the Zenoh hop for the same message (issue 15's figure): DoaReports
//! one at a time, each waited for before the next, through an iceoryx2 publisher and subscriber
//! in this process (polled, as the bridge polls), and as the bridge's JSON through a Zenoh put
//! and a subscriber of another session over loopback TCP. Prints p50, p99 and max in µs for each
//! and the ratio. `cargo bench -p bridge --bench hop [-- N]`.
//!
//! One run on the 2-core development machine, shared with other builds (so noisy), 2000
//! reports: iceoryx2 p50 0.3 µs, p99 0.3 µs, max 16.5 µs; Zenoh with JSON p50 57.0 µs, p99
//! 92.1 µs, max 5079 µs; the Zenoh hop about 200× (p50) to 300× (p99) the iceoryx2 hop. The
//! iceoryx2 hop here is publish-then-poll in one thread (no wake-up of another thread); the
//! Zenoh hop crosses Zenoh's threads and the TCP stack, and includes JSON both ways.

use std::time::{Duration, Instant};

use ipc::DoaReport;
use ipc::catalogue::DOA;
use zenoh::Wait;
use zenoh::handlers::FifoChannel;

/// Messages per hop unless the command line says otherwise.
const DEFAULT_N: usize = 2000;
/// Messages sent first and not measured (connections, caches, Zenoh's routes).
const WARM_UP: usize = 100;

fn report(seq: u64) -> DoaReport {
    DoaReport {
        seq,
        status: 0,
        doa_robot_rad: 0.3,
        confidence: 0.8,
        corner_rss_dbm: [-50.0, -52.0, -58.0, -61.0],
        centre_rss_dbm: -51.0,
        adapters_used: 5,
        ..Default::default()
    }
}

/// p50, p99 and max, µs.
fn figures(mut v: Vec<Duration>) -> [f64; 3] {
    v.sort();
    let at = |q: f64| v[((v.len() as f64 - 1.0) * q).round() as usize].as_secs_f64() * 1e6;
    [at(0.5), at(0.99), at(1.0)]
}

fn iceoryx2_hop(n: usize) -> Vec<Duration> {
    let ns = format!("hopbench{}", std::process::id());
    let node = ipc::open_node("hop-bench", None).expect("node");
    let publisher = DOA.publisher(&node, &ns, "ugv1").expect("publisher");
    let sub = DOA.subscriber(&node, &ns, "ugv1").expect("subscriber");
    let mut out = Vec::with_capacity(n);
    for i in 0..(n + WARM_UP) as u64 {
        let t0 = Instant::now();
        publisher.send_copy(report(i)).expect("sent");
        let got = loop {
            if let Some(s) = sub.receive().expect("receive") {
                break *s;
            }
            std::hint::spin_loop();
        };
        let dt = t0.elapsed();
        assert_eq!(got.seq, i);
        if i as usize >= WARM_UP {
            out.push(dt);
        }
    }
    out
}

fn zenoh_hop(n: usize) -> Vec<Duration> {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("a free port")
        .port();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let robot = zenoh::open(
        bridge::session::zenoh_config(std::slice::from_ref(&endpoint), &[]).expect("config"),
    )
    .wait()
    .expect("robot session");
    let station = zenoh::open(bridge::session::zenoh_config(&[], &[endpoint]).expect("config"))
        .wait()
        .expect("station session");
    let key = "tradr/ugv1/doa";
    let sub = station
        .declare_subscriber(key)
        .with(FifoChannel::new(16))
        .wait()
        .expect("subscriber");
    // As the bridge declares it.
    let publisher = robot
        .declare_publisher(key)
        .encoding(zenoh::bytes::Encoding::APPLICATION_JSON)
        .express(true)
        .wait()
        .expect("publisher");
    // The route is there once a put arrives.
    loop {
        publisher
            .put(serde_json::to_vec(&report(0)).expect("JSON"))
            .wait()
            .expect("put");
        if sub
            .recv_timeout(Duration::from_millis(50))
            .expect("alive")
            .is_some()
        {
            break;
        }
    }
    while sub.try_recv().expect("alive").is_some() {}
    let mut out = Vec::with_capacity(n);
    for i in 0..(n + WARM_UP) as u64 {
        let t0 = Instant::now();
        let payload = serde_json::to_vec(&report(i)).expect("JSON");
        let attachment = bridge::out::rx_attachment(bridge::clock::unix_ns());
        publisher
            .put(payload)
            .attachment(attachment)
            .wait()
            .expect("put");
        let s = sub.recv().expect("a sample");
        let got: DoaReport = serde_json::from_slice(&s.payload().to_bytes()).expect("parses");
        let dt = t0.elapsed();
        assert_eq!(got.seq, i);
        if i as usize >= WARM_UP {
            out.push(dt);
        }
    }
    drop((sub, publisher));
    station.close().wait().ok();
    robot.close().wait().ok();
    out
}

fn main() {
    ipc::quiet_iceoryx2_log();
    // `cargo bench` passes `--bench`; a number is the message count.
    let n = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(DEFAULT_N);
    let iox = figures(iceoryx2_hop(n));
    let zen = figures(zenoh_hop(n));
    println!("{n} DoaReports one at a time ({WARM_UP} more first, not counted)");
    println!("hop                          p50 µs    p99 µs    max µs");
    for (name, f) in [
        ("iceoryx2 (same process)", iox),
        ("zenoh JSON (loopback TCP)", zen),
    ] {
        println!("{name:<27} {:>8.1}  {:>8.1}  {:>8.1}", f[0], f[1], f[2]);
    }
    println!(
        "ratio zenoh/iceoryx2         {:>7.1}x  {:>7.1}x  {:>7.1}x",
        zen[0] / iox[0],
        zen[1] / iox[1],
        zen[2] / iox[2]
    );
    println!(
        "{{\"n\":{n},\"iceoryx2_us\":{{\"p50\":{:.2},\"p99\":{:.2},\"max\":{:.2}}},\"zenoh_us\":{{\"p50\":{:.2},\"p99\":{:.2},\"max\":{:.2}}},\"ratio_p50\":{:.2},\"ratio_p99\":{:.2}}}",
        iox[0],
        iox[1],
        iox[2],
        zen[0],
        zen[1],
        zen[2],
        zen[0] / iox[0],
        zen[1] / iox[1]
    );
}
