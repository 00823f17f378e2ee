//! The web operator station (issue 15, annex C): subscribes to one robot's messages on Zenoh,
//! relays them to browser pages over a WebSocket, and publishes the pages' commands back to the
//! robot as `ipc::OperatorCommand`s. The page draws the camera view inside the DoA colour bar
//! (annex C §3.3), the RSS as a percentage and bars, the path and the radio map, and takes
//! keyboard and gamepad input in free look or tank control (annex C §3.1).
//!
//! The station is outside every control loop: it allocates freely, and the controller stops the
//! base on its own when commands stop coming.

pub mod command;
mod page;
mod relay;
pub mod stats;
pub mod token;
mod web;

use std::net::SocketAddr;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use axum::extract::ws::Utf8Bytes;
use tokio::sync::{broadcast, watch};

use stats::Stats;
pub use stats::StatsSnapshot;
use token::Token;

/// Default `--listen`: loopback, so the page (which moves a robot) is not on the network unless
/// the operator asks for it.
pub const DEFAULT_LISTEN: SocketAddr =
    SocketAddr::new(std::net::IpAddr::V4(std::net::Ipv4Addr::LOCALHOST), 8080);

/// How a station is started.
#[derive(Debug, Clone)]
pub struct StationConfig {
    /// Zenoh endpoint of the bridge, e.g. `tcp/127.0.0.1:7447`.
    pub connect: String,
    /// The robot's name in the key expressions `tradr/{robot}/...`.
    pub robot: String,
    /// HTTP address of the page (port 0: any free port).
    pub listen: SocketAddr,
    /// Most commands per second published to the robot.
    pub command_rate_hz: f64,
    /// Silence from the robot after which the link counts as lost.
    pub signal_timeout: Duration,
}

impl StationConfig {
    /// The defaults of `onboard station` for the bridge at `connect`.
    pub fn new(connect: impl Into<String>) -> Self {
        Self {
            connect: connect.into(),
            robot: "ugv1".into(),
            listen: DEFAULT_LISTEN,
            command_rate_hz: 20.0,
            signal_timeout: Duration::from_millis(1000),
        }
    }
}

/// Why a station could not start or run.
#[derive(Debug, thiserror::Error)]
pub enum StationError {
    /// An option that cannot be honoured.
    #[error("station: {0}")]
    Usage(String),
    /// Zenoh could not be set up.
    #[error("station: Zenoh ({endpoint}): {reason}")]
    Zenoh {
        /// The endpoint to connect to.
        endpoint: String,
        /// Zenoh's error.
        reason: String,
    },
    /// The HTTP address cannot be used.
    #[error("station: cannot listen on {addr}: {source}")]
    Listen {
        /// The address.
        addr: SocketAddr,
        /// The OS's error.
        source: std::io::Error,
    },
    /// Anything else of the OS (the RNG, the runtime, signals).
    #[error("station: {0}")]
    Os(String),
}

/// One message to every page, in order. A camera frame is its header (text) and the JPEG
/// (binary) together, so no page ever sees one without the other.
#[derive(Debug, Clone)]
enum Outgoing {
    Text(Utf8Bytes),
    Frame(Utf8Bytes, axum::body::Bytes),
}

/// What the Zenoh side and the web side share.
struct Shared {
    robot: String,
    token: Token,
    page: String,
    signal_timeout: Duration,
    to_pages: broadcast::Sender<Outgoing>,
    stats: Mutex<Stats>,
    commands: Mutex<command::CommandGate>,
    link: Mutex<Link>,
    to_robot: mpsc_commands::Sender,
}

/// The station's view of the link: up while the robot's samples keep coming.
#[derive(Debug, Default)]
struct Link {
    up: bool,
    last_sample: Option<Instant>,
}

mod mpsc_commands {
    //! Accepted commands on their way to the Zenoh publisher.
    /// The sending side.
    pub type Sender = tokio::sync::mpsc::UnboundedSender<ipc::teleop_messages::OperatorCommand>;
    /// The receiving side.
    pub type Receiver = tokio::sync::mpsc::UnboundedReceiver<ipc::teleop_messages::OperatorCommand>;
}

impl Shared {
    fn stats(&self) -> MutexGuard<'_, Stats> {
        // A panic while holding the lock leaves counters that are still counters.
        self.stats.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn link(&self) -> MutexGuard<'_, Link> {
        self.link.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn link_up(&self) -> bool {
        self.link().up
    }

    fn snapshot(&self) -> StatsSnapshot {
        let up = self.link_up();
        self.stats().snapshot(Instant::now(), up)
    }

    /// Tells every page, when the link's state changes.
    fn set_link(&self, up: bool) {
        let changed = {
            let mut link = self.link();
            let changed = link.up != up;
            link.up = up;
            changed
        };
        if changed {
            self.stats().link_changed(up, Instant::now());
            log::info!("station: link {}", if up { "up" } else { "lost" });
            // No page connected is not an error.
            let _ = self.to_pages.send(Outgoing::Text(link_message(up)));
        }
    }
}

fn link_message(up: bool) -> Utf8Bytes {
    serde_json::json!({"topic": "link", "up": up})
        .to_string()
        .into()
}

/// Wall clock, ns since the UNIX epoch (0 if the clock is before it).
fn unix_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

/// A running station.
pub struct Station {
    addr: SocketAddr,
    shared: Arc<Shared>,
    stop: watch::Sender<bool>,
    tasks: Vec<tokio::task::JoinHandle<()>>,
    session: zenoh::Session,
}

impl Station {
    /// Opens the Zenoh session, binds the HTTP address and starts relaying. Needs a tokio
    /// runtime (multi-threaded: Zenoh's async API requires it).
    pub async fn start(config: StationConfig) -> Result<Self, StationError> {
        if !(config.command_rate_hz.is_finite() && config.command_rate_hz > 0.0) {
            return Err(StationError::Usage(format!(
                "--command-rate-hz must be positive, not {}",
                config.command_rate_hz
            )));
        }
        if config.signal_timeout.is_zero() {
            return Err(StationError::Usage(
                "--signal-timeout-ms must be positive".into(),
            ));
        }
        if config.robot.is_empty() || config.robot.contains(['/', '*', '$', '?', '#']) {
            return Err(StationError::Usage(format!(
                "robot name {:?} cannot be part of a key expression",
                config.robot
            )));
        }
        let token = Token::random().map_err(|e| StationError::Os(format!("OS RNG: {e}")))?;
        let session = relay::open_session(&config.connect).await?;
        let listener = tokio::net::TcpListener::bind(config.listen)
            .await
            .map_err(|source| StationError::Listen {
                addr: config.listen,
                source,
            })?;
        let addr = listener
            .local_addr()
            .map_err(|source| StationError::Listen {
                addr: config.listen,
                source,
            })?;
        // Capacity: a page that stalls for a few seconds of all topics at full rate loses the
        // oldest messages (it is told nothing: the next ones supersede them).
        let (to_pages, _) = broadcast::channel(256);
        let (to_robot, commands_rx) = tokio::sync::mpsc::unbounded_channel();
        let shared = Arc::new(Shared {
            robot: config.robot.clone(),
            token,
            page: page::html(config.command_rate_hz),
            signal_timeout: config.signal_timeout,
            to_pages,
            stats: Mutex::new(Stats::default()),
            commands: Mutex::new(command::CommandGate::new(config.command_rate_hz)),
            link: Mutex::new(Link::default()),
            to_robot,
        });
        let (stop, stop_rx) = watch::channel(false);
        let mut tasks = relay::spawn(&session, &shared, commands_rx, stop_rx.clone()).await?;
        tasks.push(web::spawn(listener, shared.clone(), stop_rx));
        Ok(Self {
            addr,
            shared,
            stop,
            tasks,
            session,
        })
    }

    /// The address the page is served on (the real port when 0 was asked for).
    pub fn local_addr(&self) -> SocketAddr {
        self.addr
    }

    /// The page's token.
    pub fn token(&self) -> &str {
        self.shared.token.as_str()
    }

    /// The page's URL with its token.
    pub fn url(&self) -> String {
        format!("http://{}/?token={}", self.addr, self.token())
    }

    /// The figures now.
    pub fn stats(&self) -> StatsSnapshot {
        self.shared.snapshot()
    }

    /// Stops serving and relaying; returns the last figures.
    pub async fn stop(self) -> StatsSnapshot {
        let _ = self.stop.send(true);
        for t in self.tasks {
            // A task that panicked has nothing more to stop.
            let _ = t.await;
        }
        if let Err(e) = self.session.close().await {
            log::warn!("station: closing the Zenoh session: {e}");
        }
        self.shared.snapshot()
    }
}

/// `onboard station`: runs until SIGINT or SIGTERM, then prints the figures as one JSON line
/// when `json`. Prints the page's URL first.
pub fn run(config: StationConfig, json: bool) -> Result<StatsSnapshot, StationError> {
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|e| StationError::Os(format!("tokio runtime: {e}")))?;
    runtime.block_on(async move {
        let station = Station::start(config).await?;
        println!("station: {}", station.url());
        wait_for_signal().await?;
        let stats = station.stop().await;
        if json {
            let line = serde_json::to_string(&stats)
                .map_err(|e| StationError::Os(format!("stats JSON: {e}")))?;
            println!("{line}");
        }
        Ok(stats)
    })
}

async fn wait_for_signal() -> Result<(), StationError> {
    use tokio::signal::unix::{SignalKind, signal};
    let mut term = signal(SignalKind::terminate())
        .map_err(|e| StationError::Os(format!("SIGTERM handler: {e}")))?;
    tokio::select! {
        r = tokio::signal::ctrl_c() => r.map_err(|e| StationError::Os(format!("SIGINT handler: {e}"))),
        _ = term.recv() => Ok(()),
    }
}
