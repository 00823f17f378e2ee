//! The bridge with real iceoryx2 and real Zenoh on the loopback: what goes out arrives as the
//! contract's JSON or JPEG with its attachment, what comes in arrives on iceoryx2 only when it is
//! valid, the link gate stops both ways, and the rate limit holds in the loop.

mod common;

use std::time::Duration;

use bridge::clock::unix_ns;
use common::{Running, config, free_port, node, station, unique_ns, until};
use ipc::catalogue::{CAMERA_FRAME, DOA, FORMATION_PLAN, OPERATOR_COMMAND, RADIO_SAMPLE};
use ipc::radio_messages::link_code;
use ipc::teleop_messages::{CAMERA_HEIGHT, CAMERA_WIDTH, control_mode};
use ipc::{
    CameraFrameMsg, DoaReport, FormationPlan, FormationState, OperatorCommand, Point2, RadioSample,
    formation_status,
};
use zenoh::Wait;
use zenoh::bytes::Encoding;
use zenoh::handlers::FifoChannel;
use zenoh::sample::Sample;

const TICK: Duration = Duration::from_millis(20);

fn doa(seq: u64) -> DoaReport {
    DoaReport {
        seq,
        stamp_ns: seq * 200_000_000,
        status: 0,
        estimator: 1,
        doa_robot_rad: 0.25,
        doa_camera_rad: -0.5,
        confidence: 0.75,
        gradient_robot: Point2 { x: 1.5, y: -2.0 },
        // BR has no reading: NaN crosses as null.
        corner_rss_dbm: [-50.0, -55.5, f32::NAN, -61.0],
        centre_rss_dbm: -52.0,
        adapters_used: 4,
        bssid: [1, 2, 3, 4, 5, 6, 0, 0],
    }
}

fn command(seq: u64) -> OperatorCommand {
    OperatorCommand {
        seq,
        sent_unix_ns: unix_ns(),
        mode: control_mode::FREE_LOOK,
        reserved: 0,
        forward: 0.5,
        turn: -0.25,
        pan: 1.0,
    }
}

fn radio(seq: u64, up: bool) -> RadioSample {
    RadioSample {
        seq,
        link_state: if up {
            link_code::CONNECTED
        } else {
            link_code::DISCONNECTED
        },
        ..Default::default()
    }
}

fn attachment_json(s: &Sample) -> serde_json::Value {
    let a = s.attachment().expect("an attachment");
    serde_json::from_slice(&a.to_bytes()).expect("JSON attachment")
}

#[test]
fn a_doa_report_arrives_on_zenoh_as_the_same_json_with_the_bridges_receive_time() {
    let (ns, port) = (unique_ns("doa"), free_port());
    let cfg = config(&format!(
        "robot = \"ugv1\"\n[zenoh]\nlisten = [\"tcp/127.0.0.1:{port}\"]\n\
         [[out]]\nservice = \"doa\"\nmax_rate_hz = 1000.0\n"
    ));
    let bridge = Running::start(cfg, &ns);
    let n = node("doa");
    let publisher = DOA.publisher(&n, &ns, "ugv1").expect("publisher");
    let st = station(port);
    let sub = st
        .declare_subscriber("tradr/ugv1/doa")
        .with(FifoChannel::new(256))
        .wait()
        .expect("subscriber");
    // Until Zenoh has routed the station's subscription to the bridge, puts reach no one:
    // publish one report a tick until one arrives.
    let mut sent = Vec::new();
    let sample = until("a DoaReport on tradr/ugv1/doa", TICK, || {
        let seq = sent.len() as u64 + 1;
        sent.push((doa(seq), unix_ns()));
        publisher.send_copy(doa(seq)).expect("sent");
        sub.recv_timeout(TICK).expect("subscriber alive")
    });
    let received_at = unix_ns();
    assert_eq!(sample.key_expr().as_str(), "tradr/ugv1/doa");
    assert_eq!(sample.encoding(), &Encoding::APPLICATION_JSON);
    let v: serde_json::Value =
        serde_json::from_slice(&sample.payload().to_bytes()).expect("JSON payload");
    let seq = v["seq"].as_u64().expect("seq");
    let (report, sent_at) = sent[(seq - 1) as usize];
    assert_eq!(v, serde_json::to_value(report).expect("serialises"));
    assert!(v["corner_rss_dbm"][2].is_null(), "{v}");
    let a = attachment_json(&sample);
    let rx = a["bridge_rx_unix_ns"].as_u64().expect("bridge_rx_unix_ns");
    assert!(
        (sent_at..=received_at).contains(&rx),
        "the bridge's receive time {rx} is not between sending {sent_at} and arrival {received_at}"
    );
    drop(st);
    let r = bridge.stop();
    let c = r.out["doa"];
    assert!(c.forwarded >= 1 && c.bytes_out > 0, "{c:?}");
    assert_eq!(c.forwarded + c.rate_dropped, sent.len() as u64, "{c:?}");
}

#[test]
fn operator_commands_reach_iceoryx2_and_invalid_ones_are_refused_and_counted() {
    let (ns, port) = (unique_ns("cmd"), free_port());
    let cfg = config(&format!(
        "robot = \"ugv1\"\n[zenoh]\nlisten = [\"tcp/127.0.0.1:{port}\"]\n\
         [[in]]\nservice = \"operator_command\"\n"
    ));
    let bridge = Running::start(cfg, &ns);
    let n = node("cmd");
    let sub = OPERATOR_COMMAND
        .subscriber(&n, &ns, "ugv1")
        .expect("subscriber");
    let st = station(port);
    let publisher = st
        .declare_publisher("tradr/ugv1/operator_command")
        .encoding(Encoding::APPLICATION_JSON)
        .wait()
        .expect("publisher");
    let put = |text: String| publisher.put(text).wait().expect("put");
    let mut received = Vec::new();
    let mut seq = 0;
    // Phase 1: valid commands until one arrives (the route is then established).
    let first = until("an OperatorCommand on iceoryx2", TICK, || {
        seq += 1;
        put(serde_json::to_string(&command(seq)).expect("JSON"));
        std::thread::sleep(Duration::from_millis(5));
        sub.receive().expect("receive").map(|s| *s)
    });
    assert!(first.is_valid());
    assert_eq!(
        (first.mode, first.forward, first.turn, first.pan),
        (control_mode::FREE_LOOK, 0.5, -0.25, 1.0)
    );
    // Phase 2: one that does not parse, one out of range, then a valid marker. Zenoh keeps one
    // publisher's order, so when the marker arrives the two refusals have been seen.
    put("{\"seq\": 1, \"forward\": \"fast\"}".into());
    let bad = OperatorCommand {
        forward: 2.0,
        ..command(1_000_000)
    };
    assert!(!bad.is_valid());
    put(serde_json::to_string(&bad).expect("JSON"));
    let marker = 2_000_000;
    put(serde_json::to_string(&command(marker)).expect("JSON"));
    until("the marker command", Duration::from_millis(2), || {
        while let Some(s) = sub.receive().expect("receive") {
            received.push(*s);
        }
        received.iter().any(|c| c.seq == marker).then_some(())
    });
    assert!(
        received.iter().all(OperatorCommand::is_valid),
        "{received:?}"
    );
    assert!(!received.iter().any(|c| c.seq == bad.seq));
    drop(st);
    let r = bridge.stop();
    let c = r.inbound["operator_command"];
    assert_eq!(c.refused, 2, "{c:?}");
    assert!(c.forwarded >= 2 && c.bytes_in > 0, "{c:?}");
    assert_eq!((c.gated, c.queue_full, c.send_failed), (0, 0, 0), "{c:?}");
}

fn formation_plan(plan_seq: u64, n: usize) -> FormationPlan {
    let mut p = FormationPlan {
        request_seq: 1,
        plan_seq,
        dt_s: 0.2,
        start_ns: 5_000_000_000,
        status: formation_status::OK,
        len: n as u32,
        ..FormationPlan::default()
    };
    for (i, s) in p.states[..n].iter_mut().enumerate() {
        *s = FormationState {
            t_s: 0.2 * i as f64,
            x: 3.0 + 0.05 * i as f64,
            y: 8.0,
            theta: 0.0,
        };
    }
    p
}

#[test]
fn a_coordinators_formation_plan_reaches_iceoryx2_whole_and_a_bad_one_is_refused() {
    let (ns, port) = (unique_ns("plan"), free_port());
    let cfg = config(&format!(
        "robot = \"carrier1\"\n[zenoh]\nlisten = [\"tcp/127.0.0.1:{port}\"]\n\
         [[in]]\nservice = \"formation_plan\"\n"
    ));
    let bridge = Running::start(cfg, &ns);
    let n = node("plan");
    let sub = FORMATION_PLAN
        .subscriber(&n, &ns, "carrier1")
        .expect("subscriber");
    let st = station(port);
    let publisher = st
        .declare_publisher("tradr/carrier1/formation_plan")
        .encoding(Encoding::APPLICATION_JSON)
        .wait()
        .expect("publisher");
    let put = |p: &FormationPlan| {
        publisher
            .put(serde_json::to_string(p).expect("JSON"))
            .wait()
            .expect("put")
    };
    // A 600-state plan (120 s of motion): about 60 kB of JSON in one sample.
    let good = formation_plan(1, 600);
    let first = until("a FormationPlan on iceoryx2", TICK, || {
        put(&good);
        std::thread::sleep(Duration::from_millis(5));
        sub.receive().expect("receive").map(|s| *s)
    });
    // Compared field by field: a failing whole-plan assert would print 2048 states.
    let head = |p: &FormationPlan| {
        (
            p.request_seq,
            p.plan_seq,
            p.dt_s,
            p.start_ns,
            p.status,
            p.len,
        )
    };
    assert_eq!(
        head(&first),
        head(&good),
        "the plan's header, its start time included"
    );
    let differ = (0..600).find(|&i| first.states[i] != good.states[i]);
    assert_eq!(
        differ, None,
        "state {differ:?} differs (JSON numbers must read back exactly)"
    );
    // Time stamps that go back, then a valid marker: only the marker arrives.
    let mut bad = formation_plan(2, 50);
    bad.states[10].t_s = 0.0;
    assert!(!bad.is_valid());
    put(&bad);
    let marker = formation_plan(3, 50);
    put(&marker);
    let mut received = Vec::new();
    until("the marker plan", Duration::from_millis(2), || {
        while let Some(s) = sub.receive().expect("receive") {
            received.push(s.plan_seq);
        }
        received.contains(&3).then_some(())
    });
    assert!(!received.contains(&2), "{received:?}");
    drop(st);
    let r = bridge.stop();
    let c = r.inbound["formation_plan"];
    assert_eq!(c.refused, 1, "{c:?}");
    assert!(c.forwarded >= 2, "{c:?}");
}

#[test]
fn nothing_passes_either_way_while_the_simulated_link_is_down() {
    let (ns, port) = (unique_ns("gate"), free_port());
    let cfg = config(&format!(
        "robot = \"ugv1\"\n[zenoh]\nlisten = [\"tcp/127.0.0.1:{port}\"]\n\
         [[out]]\nservice = \"doa\"\nmax_rate_hz = 1000.0\n\
         [[out]]\nservice = \"radio_sample\"\nmax_rate_hz = 1000.0\n\
         [[in]]\nservice = \"operator_command\"\n[link]\ngate = \"radio_sample\"\n"
    ));
    let bridge = Running::start(cfg, &ns);
    let n = node("gate");
    let radio_pub = RADIO_SAMPLE.publisher(&n, &ns, "ugv1").expect("publisher");
    let doa_pub = DOA.publisher(&n, &ns, "ugv1").expect("publisher");
    let cmd_sub = OPERATOR_COMMAND
        .subscriber(&n, &ns, "ugv1")
        .expect("subscriber");
    let st = station(port);
    let doa_sub = st
        .declare_subscriber("tradr/ugv1/doa")
        .with(FifoChannel::new(1024))
        .wait()
        .expect("subscriber");
    let cmd_pub = st
        .declare_publisher("tradr/ugv1/operator_command")
        .wait()
        .expect("publisher");
    let (mut doa_seq, mut cmd_seq, mut radio_seq) = (0u64, 0u64, 0u64);
    let mut send_doa = || {
        doa_seq += 1;
        doa_pub.send_copy(doa(doa_seq)).expect("sent");
    };
    let mut put_cmd = || {
        cmd_seq += 1;
        let text = serde_json::to_string(&command(cmd_seq)).expect("JSON");
        cmd_pub.put(text).wait().expect("put");
    };
    let mut set_link = |up: bool| {
        radio_seq += 1;
        radio_pub.send_copy(radio(radio_seq, up)).expect("sent");
        // Let the bridge take the sample before anything it should gate is sent.
        std::thread::sleep(Duration::from_millis(100));
    };
    let both_pass = |send_doa: &mut dyn FnMut(), put_cmd: &mut dyn FnMut(), what: &str| {
        let (mut doa_seen, mut cmd_seen) = (false, false);
        until(what, TICK, || {
            send_doa();
            put_cmd();
            std::thread::sleep(Duration::from_millis(5));
            doa_seen |= doa_sub.try_recv().expect("alive").is_some();
            cmd_seen |= cmd_sub.receive().expect("receive").is_some();
            (doa_seen && cmd_seen).then_some(())
        });
    };

    // Before any radio sample the gate is closed.
    let before = 5;
    for _ in 0..before {
        send_doa();
        std::thread::sleep(TICK);
    }
    set_link(true);
    both_pass(&mut send_doa, &mut put_cmd, "both ways with the link up");
    set_link(false);
    // What was in flight before the link went down.
    while doa_sub.try_recv().expect("alive").is_some() {}
    while cmd_sub.receive().expect("receive").is_some() {}
    let down = 10;
    for _ in 0..down {
        send_doa();
        put_cmd();
        std::thread::sleep(TICK);
    }
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        doa_sub.try_recv().expect("alive").is_none(),
        "a DoaReport crossed a link that was down"
    );
    assert!(
        cmd_sub.receive().expect("receive").is_none(),
        "a command crossed a link that was down"
    );
    set_link(true);
    both_pass(
        &mut send_doa,
        &mut put_cmd,
        "both ways after the link came back",
    );
    drop(st);
    let r = bridge.stop();
    let (d, c) = (r.out["doa"], r.inbound["operator_command"]);
    assert_eq!(d.gated, before + down, "{d:?}");
    assert_eq!(d.forwarded + d.gated + d.rate_dropped, doa_seq, "{d:?}");
    assert_eq!(c.gated, down, "{c:?}");
    assert!(c.forwarded >= 2, "{c:?}");
    // The gate's own service, forwarded as in the shipped file: the sample that opens the gate
    // goes out, the one that closes it does not.
    let rs = r.out["radio_sample"];
    assert_eq!((rs.forwarded, rs.gated), (2, 1), "{rs:?}");
    let g = r.gate.expect("a gate");
    assert_eq!((g.samples, g.closed, g.connected), (3, 1, true), "{g:?}");
}

#[test]
fn the_rate_limit_holds_in_the_loop() {
    let (ns, port) = (unique_ns("rate"), free_port());
    let cfg = config(&format!(
        "robot = \"ugv1\"\n[zenoh]\nlisten = [\"tcp/127.0.0.1:{port}\"]\n\
         [[out]]\nservice = \"doa\"\nmax_rate_hz = 10.0\n"
    ));
    let bridge = Running::start(cfg, &ns);
    let n = node("rate");
    let publisher = DOA.publisher(&n, &ns, "ugv1").expect("publisher");
    let st = station(port);
    let sub = st
        .declare_subscriber("tradr/ugv1/doa")
        .with(FifoChannel::new(4096))
        .wait()
        .expect("subscriber");
    let mut seq = 0;
    until("a first DoaReport", TICK, || {
        seq += 1;
        publisher.send_copy(doa(seq)).expect("sent");
        sub.recv_timeout(TICK).expect("alive")
    });
    // 200 Hz for 2 s: at most 10 Hz goes out.
    let t0 = std::time::Instant::now();
    let first = seq + 1;
    while t0.elapsed() < Duration::from_secs(2) {
        seq += 1;
        publisher.send_copy(doa(seq)).expect("sent");
        std::thread::sleep(Duration::from_millis(5));
    }
    let elapsed = t0.elapsed().as_secs_f64();
    std::thread::sleep(Duration::from_millis(200));
    let mut got = Vec::new();
    while let Some(s) = sub.try_recv().expect("alive") {
        let v: serde_json::Value = serde_json::from_slice(&s.payload().to_bytes()).expect("JSON");
        got.push(v["seq"].as_u64().expect("seq"));
    }
    let got: Vec<u64> = got.into_iter().filter(|&s| s >= first).collect();
    let most = (elapsed * 10.0).ceil() as usize + 1;
    assert!(
        (10..=most).contains(&got.len()),
        "{} reports in {elapsed:.2} s at 10 Hz (at most {most}): {got:?}",
        got.len()
    );
    drop(st);
    let r = bridge.stop();
    let c = r.out["doa"];
    assert_eq!(c.forwarded + c.rate_dropped, seq, "{c:?}");
    // Every burst report beyond the limit's share was dropped for the rate. The burst is counted,
    // not assumed: a loaded machine sends fewer than 400 in the 2 s.
    let burst = seq + 1 - first;
    assert!(
        burst > 4 * most as u64,
        "the burst of {burst} did not test the limit"
    );
    assert!(c.rate_dropped >= burst - most as u64, "{burst} sent: {c:?}");
}

/// A test image: red along x, green along y, blue constant.
fn frame(seq: u64) -> CameraFrameMsg {
    let mut f = CameraFrameMsg {
        seq,
        stamp_ns: seq * 66_000_000,
        pan_rad: 0.5,
        ..Default::default()
    };
    for y in 0..CAMERA_HEIGHT {
        for x in 0..CAMERA_WIDTH {
            let i = (y * CAMERA_WIDTH + x) * 3;
            f.rgb[i] = (x * 255 / (CAMERA_WIDTH - 1)) as u8;
            f.rgb[i + 1] = (y * 255 / (CAMERA_HEIGHT - 1)) as u8;
            f.rgb[i + 2] = 128;
        }
    }
    f
}

#[test]
fn a_camera_frame_arrives_as_a_decodable_jpeg_with_its_header() {
    let (ns, port) = (unique_ns("cam"), free_port());
    let cfg = config(&format!(
        "robot = \"ugv1\"\n[zenoh]\nlisten = [\"tcp/127.0.0.1:{port}\"]\n\
         [[out]]\nservice = \"camera_frame\"\nmax_rate_hz = 1000.0\njpeg_quality = 90\n"
    ));
    let bridge = Running::start(cfg, &ns);
    let n = node("cam");
    let publisher = CAMERA_FRAME.publisher(&n, &ns, "ugv1").expect("publisher");
    let st = station(port);
    let sub = st
        .declare_subscriber("tradr/ugv1/camera_frame")
        .with(FifoChannel::new(64))
        .wait()
        .expect("subscriber");
    let mut seq = 0;
    let sample = until("a camera frame", TICK, || {
        seq += 1;
        publisher.send_copy(frame(seq)).expect("sent");
        sub.recv_timeout(TICK).expect("alive")
    });
    assert_eq!(sample.encoding(), &Encoding::IMAGE_JPEG);
    let jpeg = sample.payload().to_bytes();
    let img = image::load_from_memory_with_format(&jpeg, image::ImageFormat::Jpeg)
        .expect("a JPEG")
        .to_rgb8();
    assert_eq!(img.dimensions(), (160, 120));
    let a = attachment_json(&sample);
    let got_seq = a["seq"].as_u64().expect("seq");
    assert!((1..=seq).contains(&got_seq), "{a}");
    assert_eq!(
        (a["width"].as_u64(), a["height"].as_u64()),
        (Some(160), Some(120))
    );
    assert_eq!(a["pan_rad"].as_f64(), Some(0.5));
    assert_eq!(a["stamp_ns"].as_u64(), Some(got_seq * 66_000_000));
    assert!(
        a["bridge_rx_unix_ns"].as_u64().is_some_and(|t| t > 0),
        "{a}"
    );
    // The picture is the one sent (JPEG at quality 90 is close, not exact).
    let want = frame(got_seq);
    let err: f64 = img
        .as_raw()
        .iter()
        .zip(want.rgb.iter())
        .map(|(&a, &b)| (a as f64 - b as f64).abs())
        .sum::<f64>()
        / want.rgb.len() as f64;
    assert!(err < 4.0, "mean absolute error {err:.2} per channel");
    drop(st);
    let r = bridge.stop();
    let c = r.out["camera_frame"];
    assert!(c.forwarded >= 1 && c.refused == 0, "{c:?}");
    // Compressed: far below the 57 600 raw bytes.
    assert!(jpeg.len() < 20_000, "{} bytes", jpeg.len());
}
