//! The axum server over the library core: the only module that knows HTTP.
//!
//! [`router`] builds the whole application from an [`AppState`]; tests drive it with
//! `tower::ServiceExt::oneshot`, and [`serve`] runs it on a socket. Each resource module owns
//! its routes and this module merges them:
//!
//! - `design`: `POST /api/design`, `POST /api/spectrum`, `POST /api/sensitivity`
//! - `simulate`: `POST /api/simulate` (a job; the thesis robot or a modal plant)
//! - [`identify`]: `POST /api/identify`, `POST /api/score`
//! - `sweep`: `POST /api/sweep` (a job)
//! - `optimize`: `POST /api/optimize` (a job)
//! - `robustness`: `POST /api/robustness` (a job)
//! - [`jobs`]: `GET|DELETE /api/jobs/{id}`, `/api/jobs/{id}/events`, `/api/jobs/{id}/result`
//! - `reference`: `GET /api/modes`, `GET /api/defaults`
//! - `routes`: every route above in one `OpenApiRouter`, and `GET /api/openapi.json`, the
//!   document of exactly those routes, finished by [`openapi`] (the limits tables applied)
//! - `pages`: `GET /`, `/static/`, `GET /healthz`
//!
//! Every error is the envelope of [`error`]; every JSON body goes through the extractors of
//! [`extract`]; every result can be downloaded as JSON or CSV ([`download`], over the
//! library's [`crate::table`]).

use std::net::SocketAddr;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::Duration;

use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::http::StatusCode;
use axum::middleware;
use tokio::sync::Semaphore;
use tower_http::catch_panic::CatchPanicLayer;
use tower_http::trace::{DefaultMakeSpan, DefaultOnFailure, DefaultOnResponse, TraceLayer};
use tracing::Level;

use crate::budget::Budget;
use crate::progress::Progress;
use crate::robot::SimulationCache;
use crate::shaping::DesignCache;

pub mod body;
mod calibrate;
mod design;
pub mod download;
pub mod error;
pub mod extract;
pub mod guard;
pub mod identify;
pub mod jobs;
mod live;
pub mod openapi;
mod optimize;
mod pages;
pub mod reference;
mod robustness;
mod routes;
mod simulate;
mod sweep;

pub use error::{AppError, ErrorBody};
pub use guard::{Access, HttpLimits};
pub use jobs::{JobKind, JobLimits, JobStatus, Jobs};
pub use live::{LIVE_IDLE, LIVE_PATHS, MAX_LIVE_MESSAGE_BYTES, MAX_LIVE_SOCKETS};
pub use pages::{IndexPage, STATIC, VERSION};

/// The largest request body accepted (1 MiB); a larger one is a 413.
pub const BODY_LIMIT_BYTES: usize = 1 << 20;

/// Everything configurable about a server; `Default` is what `cmdshape serve` runs with.
#[derive(Debug, Clone)]
pub struct Config {
    pub jobs: JobLimits,
    /// Expensive synchronous computations (by their cost, [`Budget::is_light`]: clarabel
    /// fits, large grids, long spectra and sensitivities) running at once on the blocking
    /// pool; more wait for a slot. Cheap ones (closed forms, comparators, modes, the page's
    /// small fits) have a lane of their own of the same size and never wait behind them.
    pub max_concurrent_compute: usize,
    /// Extra Host names and Origins the server answers ([`guard`]).
    pub access: Access,
    /// Timeouts and size limits of the HTTP layer.
    pub http: HttpLimits,
    /// What one request may cost, checked before any work (422 `over_budget` past it).
    pub budget: Budget,
}

impl Default for Config {
    fn default() -> Self {
        let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
        Config {
            jobs: JobLimits::default(),
            max_concurrent_compute: 2 * cores,
            access: Access::default(),
            http: HttpLimits::default(),
            budget: Budget::default(),
        }
    }
}

crate::named::named_enum! {
    /// Which slots a synchronous computation or a job takes: cheap work never queues behind
    /// expensive work.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, utoipa::ToSchema)]
    pub enum Lane {
        /// Work within [`Budget::light_work`] (and a job's RK4 steps within
        /// [`Budget::light_job_steps`]): closed forms, comparators, link modes, small fits,
        /// short simulations; milliseconds to tenths of a second.
        Light = "light",
        /// Work past it (clarabel fits, large grids, long spectra, sweeps, studies): up to
        /// the request timeout, or a job's minutes.
        Heavy = "heavy",
    }
}

impl Lane {
    /// The lane of synchronous work of these counts ([`Budget::is_light`]): cheap work
    /// (closed forms, comparators, the page's own small `l1` fits and their sensitivities)
    /// never waits behind expensive work (clarabel fits, big grids, long spectra).
    pub fn of(budget: &Budget, works: &[f64]) -> Lane {
        Lane::light_if(budget.is_light(works))
    }

    /// The lane of a job of this fit work and these RK4 steps ([`Budget::is_light_job`]).
    pub fn of_job(budget: &Budget, works: [f64; 2]) -> Lane {
        Lane::light_if(budget.is_light_job(works))
    }

    fn light_if(light: bool) -> Lane {
        if light { Lane::Light } else { Lane::Heavy }
    }
}

/// Designs the server's cache holds.
const DESIGN_CACHE_CAPACITY: usize = 64;
/// Simulations of designs the server's cache holds (each at most
/// [`crate::robot::SIMULATION_CACHE_MAX_SAMPLES`] samples, ≈ 2 MB).
const SIMULATION_CACHE_CAPACITY: usize = 8;

/// The shared state of every handler. Cheap to clone.
#[derive(Debug, Clone)]
pub struct AppState {
    pub jobs: Jobs,
    pub config: Arc<Config>,
    light: Arc<Semaphore>,
    heavy: Arc<Semaphore>,
    running: Arc<AtomicUsize>,
    bound: Arc<OnceLock<SocketAddr>>,
    /// Recent designs: the page's design, spectrum and sensitivity of one step share a solve.
    pub designs: Arc<DesignCache>,
    /// Recent simulations of designs: the page's robot figures of a step, then the series of
    /// the same simulation for its charts.
    pub simulations: Arc<SimulationCache>,
    /// Request body bytes received and not yet answered, over all connections ([`body`]).
    body_memory: Arc<body::BodyMemory>,
    /// `true` once a shutdown signal arrived; the accept loop waits on it.
    shutting_down: Arc<tokio::sync::watch::Sender<bool>>,
    /// The live channel's open sockets, at most [`live::MAX_LIVE_SOCKETS`].
    live_sockets: Arc<Semaphore>,
}

/// Cancels the computation's progress when dropped: the handler's future is dropped when its
/// client goes away (or the request times out), and the computation sees it and stops.
struct CancelOnDrop(Progress);

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.cancel();
    }
}

/// Counts a computation as running while it lives.
struct Running(Arc<AtomicUsize>);

impl Running {
    fn new(count: &Arc<AtomicUsize>) -> Self {
        count.fetch_add(1, Ordering::Relaxed);
        Running(Arc::clone(count))
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        self.0.fetch_sub(1, Ordering::Relaxed);
    }
}

impl AppState {
    pub fn new(config: Config) -> Self {
        let slots = config.max_concurrent_compute.max(1);
        AppState {
            jobs: Jobs::new(config.jobs),
            light: Arc::new(Semaphore::new(slots)),
            heavy: Arc::new(Semaphore::new(slots)),
            running: Arc::new(AtomicUsize::new(0)),
            bound: Arc::new(OnceLock::new()),
            designs: Arc::new(DesignCache::new(DESIGN_CACHE_CAPACITY)),
            simulations: Arc::new(SimulationCache::new(SIMULATION_CACHE_CAPACITY)),
            body_memory: Arc::default(),
            config: Arc::new(config),
            shutting_down: Arc::new(tokio::sync::watch::Sender::new(false)),
            live_sockets: Arc::new(Semaphore::new(live::MAX_LIVE_SOCKETS)),
        }
    }

    /// Run CPU-bound work on the blocking pool, at most `max_concurrent_compute` at once in
    /// its lane. The request timeout runs from the request's arrival ([`body::arrival`];
    /// from this call outside a request), its body and the wait for a slot included: a
    /// request that used it up before a slot came free is a 503 `request_timeout` without
    /// running. The work gets
    /// a [`Progress`], cancelled when the client goes away or the timeout passes (then the
    /// answer is the same 503); the solvers poll it and stop, and give the slot back. A
    /// panic in it becomes a 500, not a crash.
    pub async fn compute<T, F>(&self, lane: Lane, work: F) -> Result<T, AppError>
    where
        T: Send + 'static,
        F: FnOnce(&Progress) -> Result<T, AppError> + Send + 'static,
    {
        let limit = self.config.http.request_timeout;
        let deadline = body::arrival().unwrap_or_else(tokio::time::Instant::now) + limit;
        let progress = Progress::new();
        let _cancel_on_drop = CancelOnDrop(progress.clone());
        let slots = match lane {
            Lane::Light => &self.light,
            Lane::Heavy => &self.heavy,
        };
        // The permit moves into the blocking task: work that has not seen the cancel flag
        // yet keeps its slot until it ends.
        let late = || {
            AppError::new(
                StatusCode::SERVICE_UNAVAILABLE,
                "request_timeout",
                format!(
                    "no computing slot came free within the request timeout of {} s (--request-timeout), counted from the request's arrival: the server is busy or the body was slow; retry later",
                    limit.as_secs_f64()
                ),
            )
        };
        let permit = tokio::time::timeout_at(deadline, Arc::clone(slots).acquire_owned())
            .await
            .map_err(|_| late())?
            .map_err(|_| AppError::internal("compute semaphore closed"))?;
        // A free slot is taken at once even past the deadline: a request whose body used
        // the whole timeout does not start.
        if tokio::time::Instant::now() >= deadline {
            return Err(late());
        }
        let running = Running::new(&self.running);
        let task = tokio::task::spawn_blocking(move || {
            let _permit = permit;
            let _running = running;
            work(&progress)
        });
        match tokio::time::timeout_at(deadline, task).await {
            Ok(Ok(r)) => r,
            Ok(Err(e)) if e.is_panic() => {
                let detail = error::panic_message(&*e.into_panic());
                let mut err = AppError::new(
                    StatusCode::INTERNAL_SERVER_ERROR,
                    "panic",
                    "the computation panicked; the server is still running (logged on the server)",
                );
                err.internal = Some(format!("computation panicked: {detail}"));
                Err(err)
            }
            Ok(Err(e)) => Err(AppError::internal(format!("blocking task failed: {e}"))),
            Err(_) => Err(AppError::new(
                StatusCode::SERVICE_UNAVAILABLE,
                "request_timeout",
                format!(
                    "the computation did not finish within the request timeout of {} s (--request-timeout) and was stopped; ask for less (see the budget in GET /api/defaults)",
                    limit.as_secs_f64()
                ),
            )),
        }
    }

    /// Synchronous computations running now (both lanes), for tests and monitoring.
    pub fn computations_running(&self) -> usize {
        self.running.load(Ordering::Relaxed)
    }

    /// No synchronous computation and no job's work running now.
    pub fn is_idle(&self) -> bool {
        self.computations_running() == 0 && self.jobs.working_count() == 0
    }

    /// Request body bytes received and not yet answered, over all connections.
    pub fn body_bytes_held(&self) -> usize {
        self.body_memory.held()
    }

    /// The address [`serve`] is bound to, once it is.
    pub fn bound(&self) -> Option<SocketAddr> {
        self.bound.get().copied()
    }

    /// True once a shutdown signal arrived: event streams end, jobs are cancelled.
    pub fn is_shutting_down(&self) -> bool {
        *self.shutting_down.borrow()
    }

    /// Begin shutting down: stop accepting, and cancel every job through its [`Progress`]
    /// (which ends their event streams), so the graceful shutdown does not wait on them.
    /// [`serve`] calls it on Ctrl-C or SIGTERM.
    pub fn begin_shutdown(&self) {
        self.shutting_down.send_replace(true);
        self.jobs.cancel_all();
    }

    /// Resolves once [`AppState::begin_shutdown`] was called.
    async fn shutdown_begun(&self) {
        let mut seen = self.shutting_down.subscribe();
        // Only an error if the sender were gone, and `self` holds it.
        let _ = seen.wait_for(|&begun| begun).await;
    }
}

impl Default for AppState {
    fn default() -> Self {
        AppState::new(Config::default())
    }
}

/// The whole application.
pub fn router(state: AppState) -> Router {
    // The routes the OpenAPI document lists, and only those.
    let (routes, _) = routes::api().split_for_parts();
    // The live channel answers each message through the same routes and layers.
    let answering = with_layers(routes.clone(), &state).with_state(state.clone());
    with_layers(routes.layer(live::answering(answering)), &state).with_state(state)
}

/// The layers every route gets (public so tests can wrap a route of their own, such as one
/// that panics, exactly as the real ones are wrapped): the envelope for unknown routes and
/// methods, the body limit, panics caught as 500s, internal errors logged once, the Host,
/// Origin and size checks of [`guard`], the deadline and memory cap of every body
/// ([`body`]), the security headers and `Server-Timing` on every
/// response, and one trace line per request with its status and latency.
pub fn with_layers(routes: Router<AppState>, state: &AppState) -> Router<AppState> {
    routes
        .fallback(not_found)
        .method_not_allowed_fallback(method_not_allowed)
        .layer(DefaultBodyLimit::max(BODY_LIMIT_BYTES))
        .layer(CatchPanicLayer::custom(error::panic_response))
        .layer(middleware::from_fn(error::log_internal_errors))
        .layer(middleware::from_fn_with_state(
            state.clone(),
            body::limit_bodies,
        ))
        .layer(middleware::from_fn_with_state(state.clone(), guard::guard))
        .layer(middleware::from_fn(guard::security_headers))
        .layer(middleware::from_fn(download::server_timing))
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
/// works), and serve HTTP/1.1 until Ctrl-C or SIGTERM (or [`AppState::begin_shutdown`]);
/// then stop accepting, cancel the jobs, end the event streams, and let requests in flight
/// and the cancelled jobs' work finish, for at most [`HttpLimits::shutdown_grace`]; the
/// [`Shutdown`] says whether they did.
///
/// At most [`HttpLimits::max_connections`] connections are open at once (more wait in the
/// listen backlog); each must send a request head within
/// [`HttpLimits::header_read_timeout`], also between requests on a kept-alive connection,
/// and read what it is sent: a write that makes no progress for
/// [`HttpLimits::send_timeout`] closes the connection.
pub async fn serve(addr: SocketAddr, state: AppState) -> std::io::Result<Shutdown> {
    use hyper_util::rt::{TokioIo, TokioTimer};
    use hyper_util::service::TowerToHyperService;

    let listener = tokio::net::TcpListener::bind(addr).await?;
    let local = listener.local_addr()?;
    // Listened for before the address is printed: whoever reads it may signal at once.
    let stop = shutdown_signal();
    let _ = state.bound.set(local);
    {
        use std::io::Write;
        let mut out = std::io::stdout().lock();
        writeln!(out, "cmdshape: open http://{local}/")?;
        out.flush()?;
    }
    tracing::info!(%local, "listening");
    let limits = state.config.http;
    let service = TowerToHyperService::new(router(state.clone()));
    let connections = Arc::new(Semaphore::new(limits.max_connections.max(1)));
    // The connections being served: on shutdown each finishes its request in flight and
    // closes (the live channel's sockets, once upgraded, close on the signal themselves).
    let mut open = tokio::task::JoinSet::new();
    let mut http = hyper::server::conn::http1::Builder::new();
    http.timer(TokioTimer::new())
        .header_read_timeout(limits.header_read_timeout)
        .max_buf_size(limits.parser_buffer_bytes())
        .max_headers(limits.max_headers * 2);
    let signal_state = state.clone();
    let signal = tokio::spawn(async move {
        stop.await;
        tracing::info!("shutdown signal: finishing requests in flight, cancelling jobs");
        signal_state.begin_shutdown();
    });
    while !state.is_shutting_down() {
        let permit = tokio::select! {
            p = Arc::clone(&connections).acquire_owned() => match p {
                Ok(p) => p,
                Err(_) => break,
            },
            _ = state.shutdown_begun() => break,
        };
        let (stream, peer) = tokio::select! {
            r = listener.accept() => match r {
                Ok(x) => x,
                Err(e) => {
                    // Out of file descriptors and the like: wait a little, keep serving.
                    tracing::warn!("accept failed: {e}");
                    tokio::time::sleep(Duration::from_millis(50)).await;
                    continue;
                }
            },
            _ = state.shutdown_begun() => break,
        };
        // Every response leaves in as few writes as the body allows, and none waits on the
        // client's delayed ACK: with Nagle's algorithm the last small write of a response
        // (a chunked body's terminator) could wait up to 40 ms for the ACK of the one before.
        if let Err(e) = stream.set_nodelay(true) {
            tracing::debug!(%peer, "TCP_NODELAY not set: {e}");
        }
        // A write that makes no progress for `send_timeout` fails: hyper then closes the
        // connection, dropping the response, so a client that asks for a large result and
        // does not read it frees its connection slot and the result's memory.
        let mut stream = tokio_io_timeout::TimeoutStream::new(stream);
        stream.set_write_timeout(Some(limits.send_timeout));
        let stream = Box::pin(stream);
        let conn = http
            .serve_connection(TokioIo::new(stream), service.clone())
            .with_upgrades();
        let ending = state.clone();
        open.spawn(async move {
            let mut conn = std::pin::pin!(conn);
            let ended = tokio::select! {
                r = conn.as_mut() => r,
                () = ending.shutdown_begun() => {
                    conn.as_mut().graceful_shutdown();
                    conn.await
                }
            };
            if let Err(e) = ended {
                tracing::debug!(%peer, "connection ended: {e}");
            }
            drop(permit);
        });
        while open.try_join_next().is_some() {}
    }
    drop(listener);
    signal.abort();
    // The grace period starts with the signal: the responses in flight finish, and the
    // cancelled jobs' work returns at its next look at its progress.
    let drained = async {
        while open.join_next().await.is_some() {}
        state.jobs.idle().await;
    };
    tokio::select! {
        () = drained => Ok(Shutdown::Drained),
        _ = tokio::time::sleep(limits.shutdown_grace) => {
            let computing = state.computations_running();
            let jobs = state.jobs.working_count();
            tracing::warn!(
                computing,
                jobs,
                "requests or jobs still running after {} s: stopping anyway",
                limits.shutdown_grace.as_secs_f64()
            );
            Ok(Shutdown::GraceExpired { computing, jobs })
        }
    }
}

/// How [`serve`] ended; `cmdshape serve` exits non-zero on [`Shutdown::GraceExpired`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shutdown {
    /// Every request in flight was answered and every job ended within the grace period.
    Drained,
    /// The grace period ran out with work still running: synchronous computations and
    /// jobs running at that moment.
    GraceExpired { computing: usize, jobs: usize },
}

/// How long requests in flight and cancelled jobs have to end after a shutdown signal, by
/// default ([`HttpLimits::shutdown_grace`]).
pub const SHUTDOWN_GRACE: Duration = Duration::from_secs(10);

/// Ctrl-C or (on Unix) SIGTERM, listened for from this call on: a signal that arrives
/// before the returned future is first polled is kept, not fatal (its default action would
/// end the process without the graceful shutdown).
fn shutdown_signal() -> impl Future<Output = ()> {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{Signal, SignalKind, signal};
        let term = signal(SignalKind::terminate()).ok();
        let interrupt = signal(SignalKind::interrupt()).ok();
        let recv = |s: Option<Signal>| async move {
            match s {
                Some(mut s) => {
                    s.recv().await;
                }
                None => std::future::pending::<()>().await,
            }
        };
        async move {
            tokio::select! {
                () = recv(term) => {},
                () = recv(interrupt) => {},
            }
        }
    }
    #[cfg(not(unix))]
    async {
        if tokio::signal::ctrl_c().await.is_err() {
            std::future::pending::<()>().await;
        }
    }
}
