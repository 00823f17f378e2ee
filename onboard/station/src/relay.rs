//! The Zenoh side: the robot's samples to the pages, the pages' commands to the robot, and the
//! link watchdog that turns the robot's silence into "SIGNAL LOST".

use std::sync::Arc;
use std::time::{Duration, Instant};

use serde_json::Value;
use tokio::sync::watch;
use tokio::task::JoinHandle;
use zenoh::bytes::Encoding;

use crate::{Outgoing, Shared, StationError, mpsc_commands, unix_ns};

/// Key of the commands, below `tradr/{robot}/`.
const OPERATOR_COMMAND: &str = "operator_command";
/// Key of the camera frames, below `tradr/{robot}/`.
const CAMERA_FRAME: &str = "camera_frame";
/// Key of the DoA reports, below `tradr/{robot}/`.
const DOA: &str = "doa";

/// A peer session that connects to `endpoint` (the bridge listens), with multicast scouting off
/// and no listener of its own (the contract's session set-up).
pub async fn open_session(endpoint: &str) -> Result<zenoh::Session, StationError> {
    let err = |reason: String| StationError::Zenoh {
        endpoint: endpoint.to_string(),
        reason,
    };
    let endpoints = serde_json::to_string(&[endpoint]).map_err(|e| err(e.to_string()))?;
    let mut config = zenoh::Config::default();
    for (key, value) in [
        ("mode", "\"peer\""),
        ("connect/endpoints", endpoints.as_str()),
        ("listen/endpoints", "[]"),
        ("scouting/multicast/enabled", "false"),
        ("scouting/gossip/enabled", "false"),
        // The station may start before the bridge: keep trying in the background.
        ("connect/exit_on_failure", "false"),
    ] {
        config
            .insert_json5(key, value)
            .map_err(|e| err(format!("config {key}: {e}")))?;
    }
    zenoh::open(config).await.map_err(|e| err(e.to_string()))
}

/// Starts the subscriber, the command publisher and the link watchdog.
pub async fn spawn(
    session: &zenoh::Session,
    shared: &Arc<Shared>,
    mut commands: mpsc_commands::Receiver,
    stop: watch::Receiver<bool>,
) -> Result<Vec<JoinHandle<()>>, StationError> {
    let prefix = format!("tradr/{}/", shared.robot);
    let err = |reason: String| StationError::Zenoh {
        endpoint: prefix.clone(),
        reason,
    };
    let subscriber = session
        .declare_subscriber(format!("{prefix}**"))
        .await
        .map_err(|e| err(format!("subscribing: {e}")))?;
    let publisher = session
        .declare_publisher(format!("{prefix}{OPERATOR_COMMAND}"))
        .encoding(Encoding::APPLICATION_JSON)
        .await
        .map_err(|e| err(format!("declaring the command publisher: {e}")))?;

    let relay = {
        let shared = shared.clone();
        let mut stop = stop.clone();
        tokio::spawn(async move {
            loop {
                tokio::select! {
                    sample = subscriber.recv_async() => match sample {
                        Ok(sample) => relay_sample(&shared, &prefix, &sample),
                        Err(_) => break,
                    },
                    _ = stop.changed() => break,
                }
            }
        })
    };
    let publish = {
        let shared = shared.clone();
        let mut stop = stop.clone();
        tokio::spawn(async move {
            loop {
                tokio::select! {
                    cmd = commands.recv() => match cmd {
                        Some(cmd) => {
                            let json = match serde_json::to_vec(&cmd) {
                                Ok(j) => j,
                                Err(e) => { log::warn!("station: command JSON: {e}"); continue; }
                            };
                            if let Err(e) = publisher.put(json).await {
                                log::warn!("station: publishing command {}: {e}", cmd.seq);
                            }
                        }
                        None => break,
                    },
                    _ = stop.changed() => break,
                }
            }
            drop(shared);
        })
    };
    let watchdog = {
        let shared = shared.clone();
        let mut stop = stop;
        // A tenth of the timeout: "lost" is reported within 10 % of it.
        let period = (shared.signal_timeout / 10).max(Duration::from_millis(5));
        tokio::spawn(async move {
            let mut tick = tokio::time::interval(period);
            loop {
                tokio::select! {
                    _ = tick.tick() => {
                        let silent = shared
                            .link()
                            .last_sample
                            .is_none_or(|t| t.elapsed() > shared.signal_timeout);
                        if silent {
                            shared.set_link(false);
                        }
                    }
                    _ = stop.changed() => break,
                }
            }
        })
    };
    Ok(vec![relay, publish, watchdog])
}

/// `bridge_rx_unix_ns` of an attachment, taken out of it.
fn take_bridge_rx(attachment: &mut Value) -> Value {
    attachment
        .as_object_mut()
        .and_then(|o| o.remove("bridge_rx_unix_ns"))
        .unwrap_or(Value::Null)
}

fn relay_sample(shared: &Shared, prefix: &str, sample: &zenoh::sample::Sample) {
    let Some(topic) = sample.key_expr().as_str().strip_prefix(prefix) else {
        return;
    };
    // Our own commands come back to our own subscriber; they are not the robot speaking.
    if topic == OPERATOR_COMMAND {
        return;
    }
    let station_rx = unix_ns();
    {
        let mut link = shared.link();
        link.last_sample = Some(Instant::now());
    }
    shared.set_link(true);
    let mut attachment: Value = sample
        .attachment()
        .and_then(|a| serde_json::from_slice(&a.to_bytes()).ok())
        .unwrap_or(Value::Null);
    let bridge_rx = take_bridge_rx(&mut attachment);
    let text = |data: Value| -> axum::extract::ws::Utf8Bytes {
        serde_json::json!({
            "robot": shared.robot,
            "topic": topic,
            "data": data,
            "bridge_rx_unix_ns": bridge_rx,
            "station_rx_unix_ns": station_rx,
        })
        .to_string()
        .into()
    };
    let out = if topic == CAMERA_FRAME {
        // The header travels as the attachment; the payload is the JPEG.
        let jpeg = axum::body::Bytes::from(sample.payload().to_bytes().into_owned());
        shared.stats().video_frame(Instant::now());
        Outgoing::Frame(text(attachment), jpeg)
    } else {
        let data: Value = match serde_json::from_slice(&sample.payload().to_bytes()) {
            Ok(d) => d,
            Err(e) => {
                log::warn!("station: {topic}: not JSON: {e}");
                return;
            }
        };
        if topic == DOA
            && let (Some(seq), Some(rx)) = (data["seq"].as_u64(), bridge_rx.as_u64())
        {
            shared.stats().doa_relayed(seq, rx);
        }
        Outgoing::Text(text(data))
    };
    // No page connected is not an error.
    let _ = shared.to_pages.send(out);
}
