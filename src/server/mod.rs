//! The axum server over the library core: the only module that knows HTTP.
//!
//! [`router`] builds the whole application from an [`AppState`]; tests drive it with
//! `tower::ServiceExt::oneshot`, and [`serve`] runs it on a socket. Each resource module owns
//! its routes and this module merges them:
//!
//! - `design`: `POST /api/design`, `POST /api/spectrum`, `POST /api/sensitivity`
//! - `simulate`: `POST /api/simulate` (a job)
//! - `sweep`: `POST /api/sweep` (a job)
//! - [`jobs`]: `GET|DELETE /api/jobs/{id}`, `/api/jobs/{id}/events`, `/api/jobs/{id}/result`
//! - `reference`: `GET /api/modes`, `GET /api/defaults`
//! - [`openapi`]: `GET /api/openapi.json`
//! - `pages`: `GET /`, `/static/`, `GET /healthz`
//!
//! Every error is the envelope of [`error`]; every JSON body goes through the extractors of
//! [`extract`]; every result can be downloaded as JSON or CSV ([`download`]).

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::http::StatusCode;
use axum::middleware;
use tokio::sync::Semaphore;
use tower_http::catch_panic::CatchPanicLayer;
use tower_http::trace::{DefaultMakeSpan, DefaultOnFailure, DefaultOnResponse, TraceLayer};
use tracing::Level;

mod design;
pub mod download;
pub mod error;
pub mod extract;
pub mod finite;
pub mod jobs;
pub mod openapi;
mod pages;
pub mod reference;
mod simulate;
mod sweep;

pub use error::{AppError, ErrorBody};
pub use jobs::{JobControl, JobKind, JobLimits, JobStatus, Jobs};
pub use pages::{IndexPage, VERSION, static_dir};

/// The largest request body accepted (1 MiB); a larger one is a 413.
pub const BODY_LIMIT_BYTES: usize = 1 << 20;

/// Everything configurable about a server; `Default` is what `cmdshape serve` runs with.
#[derive(Debug, Clone)]
pub struct Config {
    pub jobs: JobLimits,
    /// Synchronous computations (design, spectrum, sensitivity) running at once on the
    /// blocking pool; more requests wait for a slot.
    pub max_concurrent_compute: usize,
    /// The directory served under `/static/`.
    pub static_dir: PathBuf,
}

impl Default for Config {
    fn default() -> Self {
        let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
        Config {
            jobs: JobLimits::default(),
            max_concurrent_compute: 2 * cores,
            static_dir: static_dir(),
        }
    }
}

/// The shared state of every handler. Cheap to clone.
#[derive(Debug, Clone)]
pub struct AppState {
    pub jobs: Jobs,
    pub config: Arc<Config>,
    compute: Arc<Semaphore>,
    shutting_down: Arc<AtomicBool>,
}

impl AppState {
    pub fn new(config: Config) -> Self {
        AppState {
            jobs: Jobs::new(config.jobs),
            compute: Arc::new(Semaphore::new(config.max_concurrent_compute.max(1))),
            config: Arc::new(config),
            shutting_down: Arc::new(AtomicBool::new(false)),
        }
    }

    /// Run CPU-bound work on the blocking pool, at most `max_concurrent_compute` at once.
    /// A panic in it becomes a 500, not a crash.
    pub async fn compute<T, F>(&self, work: F) -> Result<T, AppError>
    where
        T: Send + 'static,
        F: FnOnce() -> Result<T, AppError> + Send + 'static,
    {
        // The permit moves into the blocking task: if the client goes away the handler's
        // future is dropped, but the work runs on, and must keep its slot until it ends.
        let permit = Arc::clone(&self.compute)
            .acquire_owned()
            .await
            .map_err(|_| AppError::internal("compute semaphore closed"))?;
        let task = tokio::task::spawn_blocking(move || {
            let _permit = permit;
            work()
        });
        match task.await {
            Ok(r) => r,
            Err(e) if e.is_panic() => {
                let detail = error::panic_message(&*e.into_panic());
                let mut err = AppError::new(
                    StatusCode::INTERNAL_SERVER_ERROR,
                    "panic",
                    "the computation panicked; the server is still running (logged on the server)",
                );
                err.internal = Some(format!("computation panicked: {detail}"));
                Err(err)
            }
            Err(e) => Err(AppError::internal(format!("blocking task failed: {e}"))),
        }
    }

    /// True once a shutdown signal arrived: event streams end, jobs are cancelled.
    pub fn is_shutting_down(&self) -> bool {
        self.shutting_down.load(Ordering::Relaxed)
    }

    /// Begin shutting down: end the event streams and cancel every job, so the graceful
    /// shutdown does not wait on them.
    pub fn begin_shutdown(&self) {
        self.shutting_down.store(true, Ordering::Relaxed);
        self.jobs.cancel_all();
    }
}

impl Default for AppState {
    fn default() -> Self {
        AppState::new(Config::default())
    }
}

/// The whole application.
pub fn router(state: AppState) -> Router {
    let routes = Router::new()
        .merge(design::routes())
        .merge(jobs::routes())
        .merge(simulate::routes())
        .merge(sweep::routes())
        .merge(openapi::routes())
        .merge(reference::routes())
        .merge(pages::routes(state.config.static_dir.clone()));
    with_layers(routes).with_state(state)
}

/// The layers every route gets (public so tests can wrap a route of their own, such as one
/// that panics, exactly as the real ones are wrapped): the envelope for unknown routes and
/// methods, the body limit, panics caught as 500s, internal errors logged once, and one
/// trace line per request with its status and latency.
pub fn with_layers(routes: Router<AppState>) -> Router<AppState> {
    routes
        .fallback(not_found)
        .method_not_allowed_fallback(method_not_allowed)
        .layer(DefaultBodyLimit::max(BODY_LIMIT_BYTES))
        .layer(CatchPanicLayer::custom(error::panic_response))
        .layer(middleware::from_fn(error::log_internal_errors))
        .layer(
            TraceLayer::new_for_http()
                .make_span_with(DefaultMakeSpan::new().level(Level::INFO))
                .on_request(())
                .on_response(
                    DefaultOnResponse::new()
                        .level(Level::INFO)
                        .latency_unit(tower_http::LatencyUnit::Micros),
                )
                .on_failure(DefaultOnFailure::new().level(Level::ERROR)),
        )
}

async fn not_found(uri: axum::http::Uri) -> AppError {
    AppError::not_found("not_found", format!("no route for {}", uri.path()))
}

async fn method_not_allowed(method: axum::http::Method, uri: axum::http::Uri) -> AppError {
    AppError::new(
        StatusCode::METHOD_NOT_ALLOWED,
        "method_not_allowed",
        format!("{method} is not allowed on {}", uri.path()),
    )
}

/// Bind, print `cmdshape: open http://ADDR:PORT/` on stdout (the real port, so port 0
/// works), and serve until Ctrl-C or SIGTERM; then stop accepting, cancel the jobs, end the
/// event streams, and let requests in flight finish (for at most 10 s).
pub async fn serve(addr: SocketAddr, state: AppState) -> std::io::Result<()> {
    let listener = tokio::net::TcpListener::bind(addr).await?;
    let local = listener.local_addr()?;
    {
        use std::io::Write;
        let mut out = std::io::stdout().lock();
        writeln!(out, "cmdshape: open http://{local}/")?;
        out.flush()?;
    }
    tracing::info!(%local, "listening");
    let app = router(state.clone());
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    let signal_state = state.clone();
    tokio::spawn(async move {
        shutdown_signal().await;
        tracing::info!("shutdown signal: finishing requests in flight, cancelling jobs");
        signal_state.begin_shutdown();
        let _ = tx.send(());
    });
    let server = axum::serve(listener, app).with_graceful_shutdown(async {
        let _ = rx.await;
    });
    let server = std::pin::pin!(server.into_future());
    // The grace period starts with the signal; until then the server runs unbounded.
    tokio::select! {
        r = server => r,
        _ = async {
            while !state.is_shutting_down() {
                tokio::time::sleep(Duration::from_millis(200)).await;
            }
            tokio::time::sleep(Duration::from_secs(10)).await;
        } => {
            tracing::warn!("requests still in flight after 10 s: stopping anyway");
            Ok(())
        }
    }
}

/// Ctrl-C or (on Unix) SIGTERM.
async fn shutdown_signal() {
    let ctrl_c = async {
        if tokio::signal::ctrl_c().await.is_err() {
            std::future::pending::<()>().await;
        }
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {},
        _ = term => {},
    }
}
