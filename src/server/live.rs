//! The page's live channel (docs/api.md, "The live channel"): `GET /api/live` upgrades to a
//! WebSocket over which the page sends the requests of a slider step (the design, the
//! robot's simulation of it) and gets each answer as one message. A step over `fetch` pays
//! the browser's per-request work (a URL loader, the response head and body as separate
//! tasks on the page's main thread) on every change; over one open socket a request is one
//! message each way.
//!
//! Each message is answered exactly as the same `POST` would be: it goes through the server's
//! own router, with every check, budget, lane and error of the route, so the channel adds no
//! second way of accepting a request. A message is
//! `{"id": <integer>, "path": "/api/design" | "/api/spectrum" | "/api/sensitivity", "body": {…}}`
//! and its answer `{"id", "status", "server_ms", "body"}`: the route's status and JSON answer
//! (an error envelope for a 4xx or 5xx), and the route's time in the server (its
//! `Server-Timing` `app`). A socket's messages are answered as each is ready, up to
//! [`MAX_IN_FLIGHT`] at once, so a step's design never waits behind the robot's simulation
//! of the step before.

use std::sync::Arc;
use std::time::Duration;

use axum::Extension;
use axum::Router;
use axum::body::Body;
use axum::extract::State;
use axum::extract::ws::rejection::WebSocketUpgradeRejection;
use axum::extract::ws::{CloseFrame, Message, Utf8Bytes, WebSocket, WebSocketUpgrade, close_code};
use axum::http::{HeaderMap, HeaderValue, Method, Request, StatusCode, header};
use axum::response::Response;
use futures_util::stream::SplitSink;
use futures_util::{SinkExt, StreamExt};
use serde::Deserialize;
use serde_json::value::RawValue;
use tokio::sync::OwnedSemaphorePermit;
use tower::ServiceExt;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::download::SERVER_TIMING;
use super::error::{AppError, ErrorBody, LiveErrors};
use super::{AppState, BODY_LIMIT_BYTES};

/// The routes a live message may ask: the page's live requests, and only those.
pub const LIVE_PATHS: [&str; 3] = ["/api/design", "/api/spectrum", "/api/sensitivity"];
/// Live sockets open at once; one more is a 503 `too_many_live_sockets` (the page then
/// falls back to `fetch`).
pub const MAX_LIVE_SOCKETS: usize = 16;
/// Messages of one socket being answered at once; the next is read when one is answered.
pub const MAX_IN_FLIGHT: usize = 4;
/// A socket that sends no message for this long is closed (1000, "idle"); the page opens
/// a new one with its next request.
pub const LIVE_IDLE: Duration = Duration::from_secs(120);
/// The largest message read: the JSON body limit of the routes, and the envelope around it.
pub const MAX_LIVE_MESSAGE_BYTES: usize = BODY_LIMIT_BYTES + 1024;

/// The live channel's limits, as `GET /api/defaults` gives them under `server.live`.
#[derive(Debug, Clone, Copy, serde::Serialize, utoipa::ToSchema)]
pub struct LiveLimits {
    /// The routes a message may ask.
    pub paths: [&'static str; 3],
    /// Sockets open at once; one more is a 503 `too_many_live_sockets`.
    pub max_sockets: usize,
    /// A socket without a message for this long is closed (s).
    pub idle_s: f64,
    /// The largest message read (bytes); a larger one closes the socket.
    pub max_message_bytes: usize,
    /// A socket's messages answered at once.
    pub max_in_flight: usize,
}

impl Default for LiveLimits {
    fn default() -> Self {
        LiveLimits {
            paths: LIVE_PATHS,
            max_sockets: MAX_LIVE_SOCKETS,
            idle_s: LIVE_IDLE.as_secs_f64(),
            max_message_bytes: MAX_LIVE_MESSAGE_BYTES,
            max_in_flight: MAX_IN_FLIGHT,
        }
    }
}

/// The router every message goes through: the API's routes with all their layers.
#[derive(Clone)]
pub struct Routes(Router);

/// `GET /api/live`, documented; its messages are answered by the router [`answering`] gives
/// it.
pub fn routes() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(upgrade))
}

/// The layer that gives `GET /api/live` the router its messages go through.
pub fn answering(routes: Router) -> Extension<Routes> {
    Extension(Routes(routes))
}

/// The page's live channel: a WebSocket (HTTP/1.1 upgrade, 101) carrying the live routes'
/// requests as messages, each answered exactly as its POST (docs/api.md, "The live channel").
#[utoipa::path(get, path = "/api/live", tag = "reference",
    responses(
        (status = SWITCHING_PROTOCOLS, description = "the WebSocket is open: messages {id, path, body} are answered {id, status, server_ms, body}"),
        LiveErrors))]
async fn upgrade(
    State(state): State<AppState>,
    Extension(routes): Extension<Routes>,
    headers: HeaderMap,
    ws: Result<WebSocketUpgrade, WebSocketUpgradeRejection>,
) -> Result<Response, AppError> {
    let ws = ws.map_err(|e| {
        AppError::new(
            StatusCode::BAD_REQUEST,
            "not_a_websocket",
            format!("GET /api/live is a WebSocket (an HTTP/1.1 upgrade): {e}"),
        )
    })?;
    let permit = Arc::clone(&state.live_sockets)
        .try_acquire_owned()
        .map_err(|_| {
            let mut e = AppError::new(
                StatusCode::SERVICE_UNAVAILABLE,
                "too_many_live_sockets",
                format!(
                    "{MAX_LIVE_SOCKETS} live sockets are open, the most the server keeps: send the request as a POST, or close a page"
                ),
            );
            e.retry_after = Some(1);
            e
        })?;
    let host = headers.get(header::HOST).cloned();
    Ok(ws
        .max_message_size(MAX_LIVE_MESSAGE_BYTES)
        .max_frame_size(MAX_LIVE_MESSAGE_BYTES)
        .on_upgrade(move |socket| serve_socket(socket, routes, host, state, permit)))
}

/// Answers the socket's messages, at most [`MAX_IN_FLIGHT`] at once, each as soon as it is
/// ready, until the socket closes, idles [`LIVE_IDLE`], or the server shuts down (1001);
/// answers still being computed then are dropped, which stops their computations.
async fn serve_socket(
    socket: WebSocket,
    routes: Routes,
    host: Option<HeaderValue>,
    state: AppState,
    _permit: OwnedSemaphorePermit,
) {
    let (mut sink, mut stream) = socket.split();
    let mut answering = tokio::task::JoinSet::new();
    loop {
        let reply = tokio::select! {
            () = state.shutdown_begun() => {
                close(&mut sink, close_code::AWAY, "the server is shutting down").await;
                return;
            }
            Some(done) = answering.join_next(), if !answering.is_empty() => match done {
                Ok(reply) => reply,
                // the router turns a panic into a 500; a task only ends otherwise if aborted
                Err(_) => continue,
            },
            next = tokio::time::timeout(LIVE_IDLE, stream.next()), if answering.len() < MAX_IN_FLIGHT => match next {
                Err(_) => {
                    close(&mut sink, close_code::NORMAL, "idle").await;
                    return;
                }
                Ok(None | Some(Err(_)) | Some(Ok(Message::Close(_)))) => return,
                Ok(Some(Ok(Message::Text(text)))) => {
                    let (routes, host) = (routes.clone(), host.clone());
                    answering.spawn(async move { answer(&routes, host.as_ref(), text.as_str()).await });
                    continue;
                }
                Ok(Some(Ok(Message::Binary(_)))) => refusal(
                    None,
                    "binary messages are not read: send each request as a JSON text message",
                    None,
                ),
                Ok(Some(Ok(Message::Ping(_) | Message::Pong(_)))) => continue,
            },
        };
        if sink.send(Message::Text(reply.into())).await.is_err() {
            return;
        }
    }
}

async fn close(sink: &mut SplitSink<WebSocket, Message>, code: u16, reason: &'static str) {
    let frame = CloseFrame {
        code,
        reason: Utf8Bytes::from_static(reason),
    };
    let _ = sink.send(Message::Close(Some(frame))).await;
}

/// A message, as the page sends it; `body` is passed on as its exact text, so the route's
/// own reader sees it (duplicate keys and all).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Ask<'a> {
    id: u64,
    path: &'a str,
    #[serde(borrow)]
    body: &'a RawValue,
}

/// The answer to one message's text.
async fn answer(routes: &Routes, host: Option<&HeaderValue>, text: &str) -> String {
    let ask: Ask = match serde_json::from_str(text) {
        Ok(a) => a,
        Err(e) => {
            return refusal(
                None,
                &format!(
                    "a live message is {{\"id\": integer, \"path\": one of {LIVE_PATHS:?}, \"body\": {{…}}}}: {e}"
                ),
                None,
            );
        }
    };
    if !LIVE_PATHS.contains(&ask.path) {
        return refusal(
            Some(ask.id),
            &format!(
                "path `{}` is not a live route: one of {LIVE_PATHS:?}",
                ask.path
            ),
            Some("path"),
        );
    }
    let mut req = Request::builder()
        .method(Method::POST)
        .uri(ask.path)
        .header(header::CONTENT_TYPE, "application/json");
    if let Some(h) = host {
        req = req.header(header::HOST, h);
    }
    let req = match req.body(Body::from(ask.body.get().to_owned())) {
        Ok(r) => r,
        Err(e) => return refusal(Some(ask.id), &e.to_string(), Some("path")),
    };
    let res = match routes.0.clone().oneshot(req).await {
        Ok(r) => r,
        Err(never) => match never {},
    };
    let status = res.status().as_u16();
    let server_ms = res
        .headers()
        .get_all(SERVER_TIMING)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .find_map(|v| v.strip_prefix("app;dur="))
        .and_then(|d| d.parse::<f64>().ok())
        .filter(|d| d.is_finite());
    let body = match axum::body::to_bytes(res.into_body(), usize::MAX).await {
        Ok(b) => b,
        Err(e) => {
            return refusal(
                Some(ask.id),
                &format!("the answer could not be read: {e}"),
                None,
            );
        }
    };
    let body = std::str::from_utf8(&body).unwrap_or("null");
    let server_ms = server_ms.map_or_else(|| "null".to_owned(), |d| format!("{d:.3}"));
    format!(
        "{{\"id\":{},\"status\":{status},\"server_ms\":{server_ms},\"body\":{}}}",
        ask.id,
        if body.is_empty() { "null" } else { body }
    )
}

/// A 400 answer to a message the channel could not pass on.
fn refusal(id: Option<u64>, message: &str, field: Option<&str>) -> String {
    let body = ErrorBody {
        code: "invalid_live_message",
        message: message.to_owned(),
        field: field.map(str::to_owned),
    };
    serde_json::json!({
        "id": id,
        "status": 400,
        "server_ms": null,
        "body": { "error": body },
    })
    .to_string()
}
