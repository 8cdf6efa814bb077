//! Every request body, of every content type (JSON, `text/csv`, multipart), under one
//! deadline and one memory cap, as a layer in front of every route.
//!
//! [`limit_bodies`] wraps each request's body so that it
//!
//! - fails once [`HttpLimits::body_read_timeout`] has passed since the request arrived
//!   (408 `body_timeout`): the whole body, not each chunk of it, so a client that trickles
//!   a byte every few seconds is cut off too;
//! - counts every chunk it has delivered against [`HttpLimits::max_body_memory_bytes`],
//!   shared by all connections, until the request is answered; a chunk past the cap fails
//!   (503 `body_memory_full`, with `Retry-After`), so uploads held open cannot pin more
//!   memory than that between them.
//!
//! The deadline is tower-http's [`DeadlineBody`] (one timer for the whole body; its
//! `TimeoutBody` restarts with each frame, so a byte every 29 s would pass a 30 s timeout for
//! ever); the memory count is this wrapper's, as tower-http has none. The extractors map
//! both failures through [`rejection`], whatever type of body they were reading.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use axum::body::{Body, Bytes};
use axum::extract::{Request, State};
use axum::http::{Extensions, StatusCode};
use axum::middleware::Next;
use axum::response::Response;
use futures_util::StreamExt;
use tower_http::timeout::{DeadlineBody, TimeoutError};

use super::AppState;
use super::error::AppError;

/// What went wrong with one request's body, seen by the extractor that read it.
#[derive(Debug, Default)]
pub struct BodyWatch {
    timed_out: AtomicBool,
    over_memory: AtomicBool,
    /// Bytes of this body counted against the cap, given back when the request is answered.
    held: AtomicUsize,
}

/// Body bytes held by all requests now, against [`HttpLimits::max_body_memory_bytes`].
#[derive(Debug, Default)]
pub struct BodyMemory(AtomicUsize);

impl BodyMemory {
    /// Bytes of request bodies received and not yet answered.
    pub fn held(&self) -> usize {
        self.0.load(Ordering::Relaxed)
    }
}

/// Gives a request's counted bytes back when its handler has answered (or was dropped).
struct Release {
    memory: Arc<BodyMemory>,
    watch: Arc<BodyWatch>,
}

impl Drop for Release {
    fn drop(&mut self) {
        let held = self.watch.held.swap(0, Ordering::Relaxed);
        self.memory.0.fetch_sub(held, Ordering::Relaxed);
    }
}

tokio::task_local! {
    /// When the request being handled arrived: the body deadline and the request timeout
    /// of [`AppState::compute`](super::AppState::compute) both count from it.
    static ARRIVED: tokio::time::Instant;
}

/// When the request this task is handling arrived (set by [`limit_bodies`]), if it is one.
pub(crate) fn arrival() -> Option<tokio::time::Instant> {
    ARRIVED.try_with(|at| *at).ok()
}

/// Middleware: the deadline and the memory count of the module docs on every body, and the
/// request's arrival ([`arrival`]) for the handler.
pub async fn limit_bodies(State(state): State<AppState>, req: Request, next: Next) -> Response {
    let arrived = tokio::time::Instant::now();
    let limits = state.config.http;
    let watch = Arc::new(BodyWatch::default());
    let release = Release {
        memory: Arc::clone(&state.body_memory),
        watch: Arc::clone(&watch),
    };
    let (mut parts, body) = req.into_parts();
    let body = Body::new(DeadlineBody::new(limits.body_read_timeout, body));
    parts.extensions.insert(Arc::clone(&watch));
    let memory = Arc::clone(&state.body_memory);
    let cap = limits.max_body_memory_bytes;
    let chunks = futures_util::stream::unfold(
        (body.into_data_stream(), watch, memory, false),
        move |(mut inner, watch, memory, done)| async move {
            if done {
                return None;
            }
            let next = match inner.next().await {
                None => None,
                Some(Err(e)) if is_deadline(&e) => {
                    watch.timed_out.store(true, Ordering::Relaxed);
                    Some(Err(BodyFailure::Timeout))
                }
                Some(Err(e)) => Some(Err(BodyFailure::Read(e))),
                Some(Ok(chunk)) => Some(count(&memory, &watch, cap, chunk)),
            };
            let failed = matches!(next, Some(Err(_)));
            next.map(|item| (item, (inner, watch, memory, failed)))
        },
    );
    let req = Request::from_parts(parts, Body::from_stream(chunks));
    let res = ARRIVED.scope(arrived, next.run(req)).await;
    drop(release);
    res
}

/// Whether a body failed because its [`DeadlineBody`] ran out.
fn is_deadline(e: &axum::Error) -> bool {
    std::error::Error::source(e).is_some_and(|s| s.is::<TimeoutError>())
}

/// Count `chunk` against the cap, or refuse it.
fn count(
    memory: &BodyMemory,
    watch: &BodyWatch,
    cap: usize,
    chunk: Bytes,
) -> Result<Bytes, BodyFailure> {
    let n = chunk.len();
    let before = memory.0.fetch_add(n, Ordering::Relaxed);
    if before + n > cap {
        memory.0.fetch_sub(n, Ordering::Relaxed);
        watch.over_memory.store(true, Ordering::Relaxed);
        return Err(BodyFailure::Memory);
    }
    watch.held.fetch_add(n, Ordering::Relaxed);
    Ok(chunk)
}

/// Why the wrapped body stopped; the extractor reads the reason from [`BodyWatch`].
#[derive(Debug, thiserror::Error)]
enum BodyFailure {
    #[error("the request body did not arrive within the body read timeout")]
    Timeout,
    #[error("request bodies in flight hold the server's whole body memory")]
    Memory,
    #[error("{0}")]
    Read(axum::Error),
}

/// The request's [`BodyWatch`], taken before an extractor consumes the request.
pub fn watch(extensions: &Extensions) -> Option<Arc<BodyWatch>> {
    extensions.get::<Arc<BodyWatch>>().cloned()
}

/// The envelope for a body that could not be read: the deadline or the memory cap when
/// [`limit_bodies`] stopped it, else `fallback` (the extractor's own mapping: 413, 400 …).
pub fn rejection(
    watch: Option<&BodyWatch>,
    state: &AppState,
    fallback: impl FnOnce() -> AppError,
) -> AppError {
    let limits = &state.config.http;
    match watch {
        Some(w) if w.timed_out.load(Ordering::Relaxed) => AppError::new(
            StatusCode::REQUEST_TIMEOUT,
            "body_timeout",
            format!(
                "the request body did not arrive within {} s (--body-read-timeout)",
                limits.body_read_timeout.as_secs_f64()
            ),
        ),
        Some(w) if w.over_memory.load(Ordering::Relaxed) => {
            let mut e = AppError::new(
                StatusCode::SERVICE_UNAVAILABLE,
                "body_memory_full",
                format!(
                    "request bodies being received hold the server's {} bytes for them (--max-body-memory); retry shortly",
                    limits.max_body_memory_bytes
                ),
            );
            e.retry_after = Some(1);
            e
        }
        _ => fallback(),
    }
}
