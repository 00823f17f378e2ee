//! The test side of the station's tests: a real Zenoh peer on loopback that plays the robot (and
//! its bridge: it listens, stamps `bridge_rx_unix_ns` at sending), plus small HTTP helpers.

#![allow(dead_code, clippy::unwrap_used)]

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use ipc::messages::{Point2, Pose2, RobotState};
use ipc::radio_messages::{DoaReport, RadioSample, link_code};
use ipc::teleop_messages::{CameraFrameMsg, OperatorCommand};
use serde::Serialize;
use station::{Station, StationConfig};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use zenoh::bytes::Encoding;

/// Wall clock, ns since the UNIX epoch.
pub fn unix_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64
}

/// A free TCP port on loopback (bound, read, released: another process may take it first, which
/// these tests accept).
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// The robot side: listens like the bridge, publishes the robot's messages, records the
/// station's commands.
pub struct Robot {
    /// The endpoint the station connects to.
    pub endpoint: String,
    /// The robot's name.
    pub name: String,
    session: zenoh::Session,
    commands: Arc<Mutex<Vec<(Instant, OperatorCommand)>>>,
    _sub: zenoh::pubsub::Subscriber<()>,
}

impl Robot {
    /// A peer listening on a free loopback port.
    pub async fn start(name: &str) -> Robot {
        let endpoint = format!("tcp/127.0.0.1:{}", free_port());
        let mut config = zenoh::Config::default();
        config.insert_json5("mode", "\"peer\"").unwrap();
        config
            .insert_json5("listen/endpoints", &format!("[\"{endpoint}\"]"))
            .unwrap();
        config
            .insert_json5("scouting/multicast/enabled", "false")
            .unwrap();
        let session = zenoh::open(config).await.unwrap();
        let commands = Arc::new(Mutex::new(Vec::new()));
        let sink = commands.clone();
        let sub = session
            .declare_subscriber(format!("tradr/{name}/operator_command"))
            .callback(move |sample| {
                let cmd: OperatorCommand =
                    serde_json::from_slice(&sample.payload().to_bytes()).unwrap();
                sink.lock().unwrap().push((Instant::now(), cmd));
            })
            .await
            .unwrap();
        Robot {
            endpoint,
            name: name.to_string(),
            session,
            commands,
            _sub: sub,
        }
    }

    /// A station for this robot on a free port, with `tweak` applied to its configuration.
    pub async fn station(&self, tweak: impl FnOnce(&mut StationConfig)) -> Station {
        let mut config = StationConfig::new(&self.endpoint);
        config.robot = self.name.clone();
        config.listen = "127.0.0.1:0".parse().unwrap();
        tweak(&mut config);
        Station::start(config).await.unwrap()
    }

    /// Publishes `msg` as `tradr/{robot}/{topic}` the way the bridge does; returns the
    /// `bridge_rx_unix_ns` it stamped.
    pub async fn publish<T: Serialize>(&self, topic: &str, msg: &T) -> u64 {
        let rx = unix_ns();
        let attachment = serde_json::json!({ "bridge_rx_unix_ns": rx }).to_string();
        self.session
            .put(
                format!("tradr/{}/{topic}", self.name),
                serde_json::to_vec(msg).unwrap(),
            )
            .encoding(Encoding::APPLICATION_JSON)
            .attachment(attachment)
            .await
            .unwrap();
        rx
    }

    /// Publishes a camera frame: the JPEG as payload, the header plus `bridge_rx_unix_ns` as
    /// the attachment.
    pub async fn publish_camera(&self, header: &CameraFrameMsg, jpeg: &[u8]) -> u64 {
        let rx = unix_ns();
        let mut h = serde_json::to_value(header).unwrap();
        h["bridge_rx_unix_ns"] = rx.into();
        self.session
            .put(format!("tradr/{}/camera_frame", self.name), jpeg.to_vec())
            .encoding(Encoding::IMAGE_JPEG)
            .attachment(h.to_string())
            .await
            .unwrap();
        rx
    }

    /// The commands received so far, with their arrival times.
    pub fn commands(&self) -> Vec<(Instant, OperatorCommand)> {
        self.commands.lock().unwrap().clone()
    }

    /// Forgets the commands received so far.
    pub fn clear_commands(&self) {
        self.commands.lock().unwrap().clear();
    }
}

/// A DoaReport with the given corner RSS (FR, FL, BR, BL), dBm.
pub fn doa(seq: u64, corners: [f32; 4]) -> DoaReport {
    DoaReport {
        seq,
        stamp_ns: seq * 100_000_000,
        status: 0,
        corner_rss_dbm: corners,
        centre_rss_dbm: -60.0,
        adapters_used: 5,
        ..Default::default()
    }
}

/// A RobotState at (x, y).
pub fn robot_state(cycle: u64, x: f64, y: f64) -> RobotState {
    RobotState {
        stamp_ns: cycle * 10_000_000,
        cycle,
        pose: Pose2 { x, y, yaw: 0.3 },
        linear_mps: 0.2,
        angular_radps: 0.0,
        goal: Point2 { x: 5.0, y: 5.0 },
        goal_index: 0,
        safe_state: 0,
        mission_complete: 0,
        reserved: 0,
    }
}

/// A connected RadioSample at (x, y) whose link adapter (0) reads `rss` dBm.
pub fn radio_sample(seq: u64, x: f64, y: f64, rss: f32) -> RadioSample {
    let mut s = RadioSample {
        seq,
        stamp_ns: seq * 200_000_000,
        pose: Pose2 { x, y, yaw: 0.0 },
        count: 5,
        link_adapter: 0,
        link_state: link_code::CONNECTED,
        ..Default::default()
    };
    s.rss_dbm[0] = rss;
    s.status = [0; 8];
    s
}

/// A real 160 × 120 JPEG: a gradient with a bright square that moves with `seq`.
pub fn jpeg(seq: u64) -> Vec<u8> {
    let (w, h) = (160u32, 120u32);
    let img = image::RgbImage::from_fn(w, h, |x, y| {
        let sq = (seq as u32 * 4) % w;
        if x >= sq && x < sq + 20 && (50..70).contains(&y) {
            image::Rgb([255, 255, 255])
        } else {
            image::Rgb([(x * 255 / w) as u8, (y * 255 / h) as u8, 96])
        }
    });
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, 80)
        .encode_image(&img)
        .unwrap();
    out
}

/// A camera header with `pan_rad`.
pub fn camera_header(seq: u64, pan_rad: f64) -> CameraFrameMsg {
    CameraFrameMsg {
        seq,
        stamp_ns: seq * 66_000_000,
        pan_rad,
        ..Default::default()
    }
}

/// The status code and body of `GET path` on `addr`.
pub async fn http_get(addr: std::net::SocketAddr, path: &str) -> (u16, String) {
    let mut s = tokio::net::TcpStream::connect(addr).await.unwrap();
    let req = format!("GET {path} HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n");
    s.write_all(req.as_bytes()).await.unwrap();
    let mut resp = Vec::new();
    s.read_to_end(&mut resp).await.unwrap();
    let text = String::from_utf8_lossy(&resp).to_string();
    let code = text
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    let body = text
        .split_once("\r\n\r\n")
        .map(|(_, b)| b.to_string())
        .unwrap_or_default();
    (code, body)
}

/// Waits until `f` holds, polling every 20 ms; false after `timeout`.
pub async fn eventually(timeout: Duration, mut f: impl FnMut() -> bool) -> bool {
    let end = Instant::now() + timeout;
    while Instant::now() < end {
        if f() {
            return true;
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    f()
}

/// Publishes a connected RadioSample every `period` until the returned handle is aborted: keeps
/// the station's link up.
pub fn heartbeat(robot: Arc<Robot>, period: Duration) -> tokio::task::JoinHandle<()> {
    tokio::spawn(async move {
        let mut seq = 0;
        loop {
            seq += 1;
            robot
                .publish(
                    "radio_sample",
                    &radio_sample(seq, seq as f64 * 0.1, 0.0, -55.0),
                )
                .await;
            tokio::time::sleep(period).await;
        }
    })
}
