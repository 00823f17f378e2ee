//! The web side: the page, its WebSocket and `/stats`, each behind the token.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Instant;

use axum::Router;
use axum::extract::rejection::QueryRejection;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{ConnectInfo, Query, State};
use axum::http::{StatusCode, Uri, header};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use serde::Deserialize;
use serde_json::Value;
use tokio::sync::{broadcast, watch};
use tokio::task::JoinHandle;

use crate::command::{Outcome, PageCommand};
use crate::{Outgoing, Shared, link_message, unix_ns};

#[derive(Deserialize)]
struct TokenQuery {
    token: Option<String>,
}

/// Serves until `stop` turns true.
pub fn spawn(
    listener: tokio::net::TcpListener,
    shared: Arc<Shared>,
    mut stop: watch::Receiver<bool>,
) -> JoinHandle<()> {
    let app = Router::new()
        .route("/", get(index))
        .route("/ws", get(ws))
        .route("/stats", get(stats))
        .with_state(shared);
    tokio::spawn(async move {
        let served = axum::serve(
            listener,
            app.into_make_service_with_connect_info::<SocketAddr>(),
        )
        .with_graceful_shutdown(async move {
            // A dropped sender also means stop.
            let _ = stop.wait_for(|s| *s).await;
        })
        .await;
        if let Err(e) = served {
            log::error!("station: HTTP server: {e}");
        }
    })
}

/// Whether the request carries the token; counts and logs a refusal with the peer.
fn authorised(
    shared: &Shared,
    peer: SocketAddr,
    uri: &Uri,
    query: &Result<Query<TokenQuery>, QueryRejection>,
) -> bool {
    let given = query.as_ref().ok().and_then(|q| q.token.as_deref());
    if shared.token.matches(given) {
        return true;
    }
    shared.stats().refused_token += 1;
    log::warn!(
        "station: refused {} from {peer}: {} token",
        uri.path(),
        if given.is_some() { "wrong" } else { "no" }
    );
    false
}

fn unauthorised() -> Response {
    (
        StatusCode::UNAUTHORIZED,
        "401: the page's token is missing or wrong\n",
    )
        .into_response()
}

async fn index(
    State(shared): State<Arc<Shared>>,
    ConnectInfo(peer): ConnectInfo<SocketAddr>,
    uri: Uri,
    query: Result<Query<TokenQuery>, QueryRejection>,
) -> Response {
    if !authorised(&shared, peer, &uri, &query) {
        return unauthorised();
    }
    (
        [
            (header::CONTENT_TYPE, "text/html; charset=utf-8"),
            // The token is in the URL: keep it out of other sites' Referer headers and caches.
            (header::REFERRER_POLICY, "no-referrer"),
            (header::CACHE_CONTROL, "no-store"),
        ],
        shared.page.clone(),
    )
        .into_response()
}

async fn stats(
    State(shared): State<Arc<Shared>>,
    ConnectInfo(peer): ConnectInfo<SocketAddr>,
    uri: Uri,
    query: Result<Query<TokenQuery>, QueryRejection>,
) -> Response {
    if !authorised(&shared, peer, &uri, &query) {
        return unauthorised();
    }
    axum::Json(shared.snapshot()).into_response()
}

async fn ws(
    State(shared): State<Arc<Shared>>,
    ConnectInfo(peer): ConnectInfo<SocketAddr>,
    uri: Uri,
    query: Result<Query<TokenQuery>, QueryRejection>,
    upgrade: Result<WebSocketUpgrade, axum::extract::ws::rejection::WebSocketUpgradeRejection>,
) -> Response {
    // The token first: a refused peer learns nothing else.
    if !authorised(&shared, peer, &uri, &query) {
        return unauthorised();
    }
    match upgrade {
        Ok(upgrade) => upgrade.on_upgrade(move |socket| page_session(shared, socket, peer)),
        Err(e) => e.into_response(),
    }
}

/// One page: the robot's messages out, its commands and redraw reports in.
async fn page_session(shared: Arc<Shared>, mut socket: WebSocket, peer: SocketAddr) {
    let mut from_robot = shared.to_pages.subscribe();
    shared.stats().pages += 1;
    log::info!("station: page connected from {peer}");
    let up = shared.link_up();
    let mut open = socket.send(Message::Text(link_message(up))).await.is_ok();
    while open {
        tokio::select! {
            out = from_robot.recv() => match out {
                Ok(Outgoing::Text(t)) => open = socket.send(Message::Text(t)).await.is_ok(),
                Ok(Outgoing::Frame(header, jpeg)) => {
                    open = socket.send(Message::Text(header)).await.is_ok()
                        && socket.send(Message::Binary(jpeg)).await.is_ok();
                }
                // A slow page skips what it missed; the next samples supersede them.
                Err(broadcast::error::RecvError::Lagged(n)) => {
                    log::debug!("station: page {peer} skipped {n} messages");
                }
                Err(broadcast::error::RecvError::Closed) => open = false,
            },
            msg = socket.recv() => match msg {
                Some(Ok(Message::Text(text))) => from_page(&shared, text.as_str()),
                Some(Ok(Message::Close(_))) | None | Some(Err(_)) => open = false,
                Some(Ok(_)) => {}
            },
        }
    }
    shared.stats().pages -= 1;
    log::info!("station: page from {peer} left");
}

/// A text message of the page: a command or a redraw report.
fn from_page(shared: &Shared, text: &str) {
    let value: Value = match serde_json::from_str(text) {
        Ok(v) => v,
        Err(_) => {
            // Unreadable input counts as a refused command: only commands move anything.
            shared.stats().commands_refused += 1;
            return;
        }
    };
    match value["type"].as_str() {
        Some("command") => {
            let outcome = match serde_json::from_value::<PageCommand>(value) {
                Ok(cmd) => {
                    let up = shared.link_up();
                    let mut gate = shared.commands.lock().unwrap_or_else(|p| p.into_inner());
                    gate.admit(&cmd, up, Instant::now(), unix_ns())
                }
                Err(_) => Outcome::Refused,
            };
            let mut stats = shared.stats();
            match outcome {
                Outcome::Accepted(cmd) => {
                    stats.commands_accepted += 1;
                    // The publisher task outlives every page session.
                    let _ = shared.to_robot.send(cmd);
                }
                Outcome::DroppedRate => stats.commands_dropped_rate += 1,
                Outcome::DroppedLink => stats.commands_dropped_link += 1,
                Outcome::Refused => stats.commands_refused += 1,
            }
        }
        Some("rendered") => {
            // Page clocks give ms as doubles: accept a float of ns too.
            let ns = value["rendered_unix_ns"]
                .as_u64()
                .or_else(|| value["rendered_unix_ns"].as_f64().map(|f| f as u64));
            if value["topic"] == "doa"
                && let (Some(seq), Some(ns)) = (value["seq"].as_u64(), ns)
            {
                shared.stats().doa_rendered(seq, ns);
            }
        }
        _ => shared.stats().commands_refused += 1,
    }
}
