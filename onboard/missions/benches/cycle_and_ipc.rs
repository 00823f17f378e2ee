//! Benchmarks: one controller cycle, and one plan round trip over iceoryx2 against a Unix-domain
//! socket carrying the same bytes, in the same run.
//!
//! `cargo bench -p missions --bench cycle_and_ipc`. Plain timing loops (warm-up, then median and
//! p99 over many iterations); the numbers go into the notes, nothing is asserted.

use std::io::{Read, Write};

use std::os::unix::net::UnixStream;
use std::time::{Duration, Instant};

use ipc::catalogue::{PLAN, PLAN_REQUEST};
use ipc::{MAX_WAYPOINTS, Plan, PlanRequest, Point2};
use missions::kinds::ugv::{MissionFiles, lockstep_loop, ugv_world};
use missions::recording::Recording;

fn percentiles(mut v: Vec<f64>) -> (f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v[((v.len() as f64 * q) as usize).min(v.len() - 1)];
    (at(0.5), at(0.99), v.iter().sum::<f64>() / v.len() as f64)
}

fn report(name: &str, samples_ns: Vec<f64>) {
    let n = samples_ns.len();
    let (p50, p99, mean) = percentiles(samples_ns);
    println!(
        "{name:<44} n={n:>6}  median {:>9.2} us  p99 {:>9.2} us  mean {:>9.2} us",
        p50 / 1e3,
        p99 / 1e3,
        mean / 1e3
    );
}

/// One cycle of the demo mission's UGV graph (robot file `ugv.toml`: six tasks, the base, five
/// simulated WiFi adapters, the iceoryx2 endpoints), with and without recording.
fn bench_cycle(record: bool) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let files = MissionFiles::load(&root.join("config/missions/demo.toml")).expect("demo mission");
    let setup = files.ipc(format!("benchcycle{}{record}", std::process::id()));
    let mut devices = ugv_world(&files, &files.mission, &files.robot).expect("world");
    let mut lp = lockstep_loop(
        &files,
        &files.mission,
        &files.robot,
        &files.mission.goals,
        &mut devices,
        &setup,
    )
    .expect("loop");
    let path = std::env::temp_dir().join(format!("bench-cycle-{}.rec", std::process::id()));
    let mut rec = record.then(|| Recording::create(&path, &files.mission).expect("record"));
    if let Some(r) = rec.as_mut() {
        r.attach(&mut lp, "bench", &files.robot.name)
            .expect("attach");
    }
    let mut samples = Vec::with_capacity(20_000);
    for i in 0..22_000 {
        lp.wait_for_record_room();
        let t0 = Instant::now();
        lp.cycle();
        let dt = t0.elapsed().as_nanos() as f64;
        if i >= 2_000 {
            samples.push(dt);
        }
        lp.log_events();
        lp.between_cycles();
        lp.sleep();
    }
    let sink = lp.shut_down();
    if let Some(mut r) = rec {
        r.detach(sink);
        r.finish().expect("record written");
        let _ = std::fs::remove_file(&path);
    }
    report(
        if record {
            "controller cycle (UGV graph, recording on)"
        } else {
            "controller cycle (UGV graph, recording off)"
        },
        samples,
    );
}

fn plan_reply(req: &PlanRequest) -> Plan {
    let mut p = Plan {
        request_seq: req.seq,
        plan_seq: req.seq,
        len: MAX_WAYPOINTS as u32,
        ..Plan::default()
    };
    for (i, w) in p.waypoints.iter_mut().enumerate() {
        *w = Point2 {
            x: i as f64 * 0.1,
            y: req.goal.y,
        };
    }
    p
}

fn bench_iceoryx2(n: usize) -> Vec<f64> {
    let ns = format!("bench{}", std::process::id());
    let node = ipc::open_node("bench-client", None).expect("node");
    let requests = PLAN_REQUEST.publisher(&node, &ns, "r").expect("pub");
    let plans = PLAN.subscriber(&node, &ns, "r").expect("sub");
    let ns2 = ns.clone();
    let server = std::thread::spawn(move || {
        let node = ipc::open_node("bench-server", None).expect("node");
        let reqs = PLAN_REQUEST.subscriber(&node, &ns2, "r").expect("sub");
        let out = PLAN.publisher(&node, &ns2, "r").expect("pub");
        let mut served = 0;
        while served < n + 100 {
            if let Ok(Some(r)) = reqs.receive() {
                // Zero-copy: the reply is written in place in shared memory.
                let sample = out.loan_uninit().expect("loan");
                let sample = sample.write_payload(plan_reply(&r));
                sample.send().expect("send");
                served += 1;
            } else {
                std::hint::spin_loop();
            }
        }
    });
    std::thread::sleep(Duration::from_millis(100));
    let mut samples = Vec::with_capacity(n);
    for i in 0..n + 100 {
        let req = PlanRequest {
            seq: i as u64 + 1,
            ..PlanRequest::default()
        };
        let t0 = Instant::now();
        requests.send_copy(req).expect("send");
        loop {
            if let Ok(Some(p)) = plans.receive() {
                assert_eq!(p.request_seq, req.seq);
                break;
            }
            std::hint::spin_loop();
        }
        if i >= 100 {
            samples.push(t0.elapsed().as_nanos() as f64);
        }
    }
    server.join().expect("server");
    samples
}

fn as_bytes<T: Copy>(v: &T) -> &[u8] {
    // SAFETY: T is a plain #[repr(C)] message of f64/u64/u32 fields without padding bytes of
    // significance; reading its bytes is what a socket transport would do.
    unsafe { std::slice::from_raw_parts((v as *const T).cast::<u8>(), std::mem::size_of::<T>()) }
}

/// Reads exactly `buf.len()` bytes; on a non-blocking socket it spins on `WouldBlock`, as the
/// iceoryx2 side spins on an empty subscriber, so both transports are polled alike.
fn read_all(s: &mut UnixStream, buf: &mut [u8]) {
    let mut at = 0;
    while at < buf.len() {
        match s.read(&mut buf[at..]) {
            Ok(0) => panic!("peer closed"),
            Ok(k) => at += k,
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => std::hint::spin_loop(),
            Err(e) => panic!("read: {e}"),
        }
    }
}

fn write_all(s: &mut UnixStream, buf: &[u8]) {
    let mut at = 0;
    while at < buf.len() {
        match s.write(&buf[at..]) {
            Ok(k) => at += k,
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => std::hint::spin_loop(),
            Err(e) => panic!("write: {e}"),
        }
    }
}

fn bench_uds(n: usize, polled: bool) -> Vec<f64> {
    let (mut client, mut server) = UnixStream::pair().expect("socket pair");
    client.set_nonblocking(polled).expect("mode");
    server.set_nonblocking(polled).expect("mode");
    let handle = std::thread::spawn(move || {
        let mut buf = vec![0u8; std::mem::size_of::<PlanRequest>()];
        for _ in 0..n + 100 {
            read_all(&mut server, &mut buf);
            // SAFETY: buf holds exactly the bytes of a PlanRequest written by the client.
            let req: PlanRequest = unsafe { std::ptr::read_unaligned(buf.as_ptr().cast()) };
            let plan = plan_reply(&req);
            write_all(&mut server, as_bytes(&plan));
        }
    });
    let mut reply = vec![0u8; std::mem::size_of::<Plan>()];
    let mut samples = Vec::with_capacity(n);
    for i in 0..n + 100 {
        let req = PlanRequest {
            seq: i as u64 + 1,
            ..PlanRequest::default()
        };
        let t0 = Instant::now();
        write_all(&mut client, as_bytes(&req));
        read_all(&mut client, &mut reply);
        if i >= 100 {
            samples.push(t0.elapsed().as_nanos() as f64);
        }
    }
    handle.join().expect("server");
    samples
}

fn main() {
    println!(
        "plan message: {} bytes, request: {} bytes",
        std::mem::size_of::<Plan>(),
        std::mem::size_of::<PlanRequest>()
    );
    bench_cycle(false);
    bench_cycle(true);
    let n = 20_000;
    report(
        "plan round trip, iceoryx2 (zero-copy, polled)",
        bench_iceoryx2(n),
    );
    report(
        "plan round trip, Unix-domain socket (polled)",
        bench_uds(n, true),
    );
    report(
        "plan round trip, Unix-domain socket (blocking)",
        bench_uds(n, false),
    );
}
