//! The station between a real Zenoh peer playing the robot and a plain WebSocket client playing
//! the page: relaying, the token, the command rate and the signal timeout.

#![allow(clippy::unwrap_used)]

mod common;

use std::sync::Arc;
use std::time::{Duration, Instant};

use common::*;
use futures_util::{SinkExt, StreamExt};
use serde_json::{Value, json};
use tokio_tungstenite::tungstenite::Message;

type Ws =
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

async fn page(station: &station::Station) -> Ws {
    let url = format!("ws://{}/ws?token={}", station.local_addr(), station.token());
    tokio_tungstenite::connect_async(url).await.unwrap().0
}

/// The next message within `timeout`, or None.
async fn next(ws: &mut Ws, timeout: Duration) -> Option<Message> {
    match tokio::time::timeout(timeout, ws.next()).await {
        Ok(Some(Ok(m))) => Some(m),
        _ => None,
    }
}

/// Reads text messages until one satisfies `f` (skipping others), within `timeout`.
async fn until_text(ws: &mut Ws, timeout: Duration, f: impl Fn(&Value) -> bool) -> Option<Value> {
    let end = Instant::now() + timeout;
    while let Some(left) = end.checked_duration_since(Instant::now()) {
        match next(ws, left).await? {
            Message::Text(t) => {
                let v: Value = serde_json::from_str(&t).unwrap();
                if f(&v) {
                    return Some(v);
                }
            }
            _ => continue,
        }
    }
    None
}

async fn command(ws: &mut Ws, mode: &str, forward: f64, turn: f64, pan: f64) {
    let msg =
        json!({"type": "command", "mode": mode, "forward": forward, "turn": turn, "pan": pan});
    ws.send(Message::Text(msg.to_string().into()))
        .await
        .unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_robots_messages_reach_the_page_with_their_stamps() {
    let robot = Robot::start("ugv7").await;
    let station = robot.station(|_| {}).await;
    let mut ws = page(&station).await;
    // The station says the link's state first: nothing heard yet, so lost.
    let first = until_text(&mut ws, Duration::from_secs(2), |_| true)
        .await
        .unwrap();
    assert_eq!(first, json!({"topic": "link", "up": false}));

    // Zenoh connects in the background: publish until the page hears the robot.
    let mut seq = 0;
    let got = loop {
        seq += 1;
        assert!(seq < 100, "the station never relayed a DoaReport");
        let rx = robot
            .publish("doa", &doa(seq, [-70.0, -50.0, -75.0, -55.0]))
            .await;
        if let Some(v) =
            until_text(&mut ws, Duration::from_millis(100), |v| v["topic"] == "doa").await
        {
            break (v, rx);
        }
    };
    let (v, _) = got;
    assert_eq!(v["robot"], "ugv7");
    assert_eq!(
        v["data"]["corner_rss_dbm"],
        json!([-70.0, -50.0, -75.0, -55.0])
    );
    let (bridge_rx, station_rx) = (
        v["bridge_rx_unix_ns"].as_u64().unwrap(),
        v["station_rx_unix_ns"].as_u64().unwrap(),
    );
    assert!(station_rx >= bridge_rx && station_rx - bridge_rx < 1_000_000_000);

    // Every JSON topic, and the camera as its header then the JPEG.
    robot
        .publish("robot_state", &robot_state(3, 1.5, -2.0))
        .await;
    let s = until_text(&mut ws, Duration::from_secs(2), |v| {
        v["topic"] == "robot_state"
    })
    .await
    .unwrap();
    assert_eq!(
        (s["data"]["pose"]["x"].as_f64(), s["data"]["cycle"].as_u64()),
        (Some(1.5), Some(3))
    );
    robot
        .publish("radio_sample", &radio_sample(4, 1.0, 2.0, -61.0))
        .await;
    let r = until_text(&mut ws, Duration::from_secs(2), |v| {
        v["topic"] == "radio_sample"
    })
    .await
    .unwrap();
    assert_eq!(r["data"]["rss_dbm"][0], json!(-61.0));
    assert_eq!(r["data"]["rss_dbm"][1], Value::Null, "NaN crosses as null");
    let picture = jpeg(5);
    let rx = robot
        .publish_camera(&camera_header(5, 0.25), &picture)
        .await;
    let h = until_text(&mut ws, Duration::from_secs(2), |v| {
        v["topic"] == "camera_frame"
    })
    .await
    .unwrap();
    assert_eq!(h["data"]["pan_rad"], json!(0.25));
    assert_eq!(h["data"]["width"], json!(160));
    assert_eq!(h["bridge_rx_unix_ns"].as_u64(), Some(rx));
    assert!(
        h["data"].get("bridge_rx_unix_ns").is_none(),
        "the stamp moves out of the header"
    );
    match next(&mut ws, Duration::from_secs(2)).await.unwrap() {
        Message::Binary(b) => assert_eq!(&b[..], &picture[..]),
        m => panic!("expected the JPEG right after its header, got {m:?}"),
    }
    let stats = station.stats();
    assert_eq!(stats.video_frames, 1);
    assert!(stats.link_up);
    assert_eq!(stats.pages, 1);
    station.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_token_is_required_and_refusals_are_counted() {
    let robot = Robot::start("ugv1").await;
    let station = robot.station(|_| {}).await;
    let addr = station.local_addr();
    let token = station.token().to_string();
    assert_eq!(token.len(), 32);
    assert_eq!(http_get(addr, "/").await.0, 401);
    assert_eq!(
        http_get(addr, "/?token=0123456789abcdef0123456789abcdef")
            .await
            .0,
        401
    );
    assert_eq!(http_get(addr, "/stats").await.0, 401);
    let refused = tokio_tungstenite::connect_async(format!("ws://{addr}/ws?token=nope")).await;
    match refused {
        Err(tokio_tungstenite::tungstenite::Error::Http(r)) => assert_eq!(r.status(), 401),
        other => panic!("the WebSocket opened without the token: {other:?}"),
    }
    let (code, body) = http_get(addr, &format!("/?token={token}")).await;
    assert_eq!(code, 200);
    assert!(body.contains("id=\"colour-bar\"") && body.contains("signal-lost"));
    assert!(
        !body.contains("http://") && !body.contains("https://"),
        "no external URL"
    );
    let (code, body) = http_get(addr, &format!("/stats?token={token}")).await;
    assert_eq!(code, 200);
    let stats: Value = serde_json::from_str(&body).unwrap();
    assert_eq!(stats["refused_token"], 4, "{stats}");
    assert_eq!(station.stop().await.refused_token, 4);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn commands_are_rate_limited_clamped_numbered_and_published() {
    let robot = Arc::new(Robot::start("ugv2").await);
    let station = robot.station(|c| c.command_rate_hz = 20.0).await;
    let beat = heartbeat(robot.clone(), Duration::from_millis(50));
    let mut ws = page(&station).await;
    until_text(&mut ws, Duration::from_secs(5), |v| {
        v == &json!({"topic": "link", "up": true})
    })
    .await
    .expect("the link comes up");

    // Malformed commands are refused and move nothing.
    for bad in [
        json!({"type": "command", "mode": "walk", "forward": 0.0, "turn": 0.0, "pan": 0.0}),
        json!({"type": "command", "mode": "tank", "forward": "fast", "turn": 0.0, "pan": 0.0}),
        json!({"type": "command", "mode": "tank", "turn": 0.0, "pan": 0.0}),
    ] {
        ws.send(Message::Text(bad.to_string().into()))
            .await
            .unwrap();
    }
    // Out of f64's range: not finite.
    ws.send(Message::Text(
        r#"{"type":"command","mode":"tank","forward":1e999,"turn":0,"pan":0}"#.into(),
    ))
    .await
    .unwrap();

    // 200 Hz for 2 s against a 20 Hz limit.
    let t0 = Instant::now();
    let mut sent = 0u64;
    while t0.elapsed() < Duration::from_secs(2) {
        command(&mut ws, "tank", 3.0, -0.5, -2.0).await;
        sent += 1;
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
    let span = t0.elapsed().as_secs_f64();
    let stats_ok = eventually(Duration::from_secs(2), || {
        let s = station.stats();
        s.commands_accepted + s.commands_dropped_rate == sent
    })
    .await;
    let s = station.stats();
    assert!(stats_ok, "{s:?} of {sent}");
    assert_eq!(s.commands_refused, 4, "{s:?}");
    // The burst of 2 plus 20 per second, with a tick of slack either way.
    let most = (2.0 + 20.0 * span).ceil() as u64 + 1;
    assert!(
        (most - 4..=most).contains(&s.commands_accepted),
        "{} accepted in {span:.2} s",
        s.commands_accepted
    );
    assert!(
        eventually(Duration::from_secs(2), || robot.commands().len() as u64
            == s.commands_accepted)
        .await
    );
    let got = robot.commands();
    for (i, (_, c)) in got.iter().enumerate() {
        assert_eq!(c.seq, i as u64 + 1, "numbered from 1 in order");
        assert_eq!(
            (c.mode, c.forward, c.turn, c.pan),
            (0, 1.0, -0.5, -1.0),
            "clamped"
        );
        assert!(c.is_valid());
    }
    let rate =
        (got.len() - 1) as f64 / got.last().unwrap().0.duration_since(got[0].0).as_secs_f64();
    println!(
        "commands: sent {sent} in {span:.2} s, accepted {} ({rate:.1} per s at the robot), dropped (rate) {}",
        s.commands_accepted, s.commands_dropped_rate
    );
    assert!(rate < 22.0, "{rate}");
    beat.abort();
    station.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn commands_are_dropped_while_the_robot_is_silent() {
    let robot = Arc::new(Robot::start("ugv3").await);
    let station = robot
        .station(|c| c.signal_timeout = Duration::from_millis(300))
        .await;
    let mut ws = page(&station).await;
    let beat = heartbeat(robot.clone(), Duration::from_millis(50));
    until_text(&mut ws, Duration::from_secs(5), |v| {
        v == &json!({"topic": "link", "up": true})
    })
    .await
    .expect("the link comes up");
    command(&mut ws, "flc", 0.5, 0.0, 0.25).await;
    assert!(eventually(Duration::from_secs(2), || robot.commands().len() == 1).await);
    assert_eq!(robot.commands()[0].1.mode, 1);

    // The robot falls silent: the page is told within the timeout and a tenth.
    beat.abort();
    let silent = Instant::now();
    until_text(&mut ws, Duration::from_secs(2), |v| {
        v == &json!({"topic": "link", "up": false})
    })
    .await
    .expect("the link is lost");
    let after = silent.elapsed();
    assert!(
        after >= Duration::from_millis(250) && after < Duration::from_millis(600),
        "{after:?}"
    );
    for _ in 0..5 {
        command(&mut ws, "tank", 1.0, 0.0, 0.0).await;
        tokio::time::sleep(Duration::from_millis(60)).await;
    }
    assert!(
        eventually(Duration::from_secs(1), || station
            .stats()
            .commands_dropped_link
            == 5)
        .await
    );
    tokio::time::sleep(Duration::from_millis(200)).await;
    assert_eq!(robot.commands().len(), 1, "nothing published while lost");
    let s = station.stats();
    assert!(!s.link_up);
    assert_eq!((s.commands_accepted, s.link_losses), (1, 1));

    // The robot speaks again: the link is back and commands flow.
    let beat = heartbeat(robot.clone(), Duration::from_millis(50));
    until_text(&mut ws, Duration::from_secs(2), |v| {
        v == &json!({"topic": "link", "up": true})
    })
    .await
    .expect("the link comes back");
    command(&mut ws, "tank", 1.0, 0.0, 0.0).await;
    assert!(eventually(Duration::from_secs(2), || robot.commands().len() == 2).await);
    assert_eq!(robot.commands()[1].1.seq, 2);
    beat.abort();
    station.stop().await;
}
