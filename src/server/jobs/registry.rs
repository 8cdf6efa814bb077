//! The job registry: the bounded queue, each job's state, and the store of finished results,
//! apart from HTTP (the routes over it are in the parent module).
//!
//! [`Jobs`] has two lanes ([`Lane`], chosen by the job's cost where it is submitted), each
//! its own queue and run slots, so a short simulation never waits behind sweeps and studies.
//! The expensive lane holds at most [`JobLimits::max_pending`] jobs queued or running (one
//! more is [`JobError::QueueFull`]) and runs at most [`JobLimits::max_running`] at once; the
//! cheap lane [`JobLimits::max_pending_light`] and [`JobLimits::max_running_light`]. Each job
//! runs on tokio's blocking pool (the work may use rayon inside), and gets its [`Progress`]:
//! the work reports there and checks the cancel flag between steps, so a cancel (or the
//! server's shutdown) stops it promptly. A panic in the work ends the job as `failed`, never
//! the server. Finished jobs (done, failed, cancelled) are kept for
//! [`JobLimits::finished_ttl`], at most [`JobLimits::max_finished`] of them and at most
//! [`JobLimits::max_finished_bytes`] of results, the oldest evicted first; asking for an
//! evicted job is [`JobError::Evicted`]. Time is tokio's clock, so tests run it paused.
//!
//! Each job holds a `tokio::sync::watch` of its [`JobState`] (status and progress), sent on
//! every change of status and, while it runs, on every [`PROGRESS_STEPS`]th of its work
//! ([`Jobs::watch`]): the event stream of a job is pushed from it, not polled.
//!
//! Main types: [`Jobs`], [`JobLimits`], [`JobError`] (one variant per refusal, each mapped
//! to its status and code by the HTTP layer), [`JobState`] (what the watch channel carries),
//! [`JobInfo`] (what a view shows),
//! [`StoredResult`] (a finished job's JSON and table).

use std::collections::{HashMap, VecDeque};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, Weak};
use std::time::Duration;

use serde::Serialize;
use serde_json::value::RawValue;
use tokio::sync::{OwnedSemaphorePermit, Semaphore, watch};
use tokio::time::Instant;

use crate::progress::Progress;
use crate::server::Lane;
use crate::server::error::ErrorBody;
use crate::table::{Table, TableError, Tabular, check_json};

/// The limits of the job system. Every one is documented in `docs/api.md` and returned by
/// `GET /api/defaults`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, utoipa::ToSchema)]
pub struct JobLimits {
    /// Jobs of the expensive lane queued or running at once; one more is refused with 429.
    pub max_pending: usize,
    /// Jobs of the expensive lane running at once (the rest wait in its queue).
    pub max_running: usize,
    /// Jobs of the cheap lane (`budget.light_job_steps`) queued or running at once; one more
    /// is refused with 429.
    pub max_pending_light: usize,
    /// Jobs of the cheap lane running at once.
    pub max_running_light: usize,
    /// Finished jobs kept; past this the oldest is evicted.
    pub max_finished: usize,
    /// Bytes finished results hold (each its JSON text and the typed value its CSV is made
    /// from, 8 bytes a number: [`StoredResult::held_bytes`]); past this the oldest is
    /// evicted. A single result larger than this is still kept until the next one finishes.
    pub max_finished_bytes: usize,
    /// How long a finished job is kept (s).
    #[serde(rename = "finished_ttl_s", serialize_with = "secs")]
    #[schema(value_type = f64)]
    pub finished_ttl: Duration,
    /// The `Retry-After` of a 429 (s).
    pub retry_after_s: u64,
    /// CSV downloads of results written at once (each holds its own table of the result
    /// while its client reads); more wait, and past the request timeout are a 503
    /// `results_busy`. JSON downloads share the stored result and are not counted.
    pub max_csv_readers: usize,
    /// Bytes the CSV downloads being written hold at once, over all connections: each
    /// counts its result's typed value ([`StoredResult::table_bytes`], 8 bytes a number;
    /// one larger than the cap counts as the whole cap, so it is written alone). A reader
    /// past the cap waits like one past `max_csv_readers` (503 `results_busy` with
    /// `Retry-After` past the request timeout). At most 4 GiB.
    pub max_csv_bytes: usize,
}

fn secs<S: serde::Serializer>(d: &Duration, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_f64(d.as_secs_f64())
}

impl Default for JobLimits {
    fn default() -> Self {
        JobLimits {
            max_pending: 16,
            max_running: 2,
            max_pending_light: 16,
            max_running_light: 2,
            max_finished: 64,
            max_finished_bytes: 256 << 20,
            finished_ttl: Duration::from_secs(15 * 60),
            retry_after_s: 2,
            max_csv_readers: 4,
            max_csv_bytes: 128 << 20,
        }
    }
}

/// What a job is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum JobKind {
    Simulate,
    Sweep,
    Optimize,
    Robustness,
}

/// Where a job is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum JobStatus {
    Queued,
    Running,
    Done,
    Failed,
    Cancelled,
}

impl JobStatus {
    pub fn is_finished(self) -> bool {
        matches!(
            self,
            JobStatus::Done | JobStatus::Failed | JobStatus::Cancelled
        )
    }

    /// Its serde name.
    pub fn name(self) -> &'static str {
        match self {
            JobStatus::Queued => "queued",
            JobStatus::Running => "running",
            JobStatus::Done => "done",
            JobStatus::Failed => "failed",
            JobStatus::Cancelled => "cancelled",
        }
    }
}

impl std::fmt::Display for JobStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Why the registry refused a request. The messages are the API's (the HTTP layer sends
/// them as they are, with the status and code of each variant).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum JobError {
    /// No job of this process has that id (404 `job_not_found`).
    #[error("no job with id `{id}`")]
    NotFound { id: String },
    /// The job finished and was evicted (404 `job_evicted`).
    #[error(
        "job `{id}` has finished and was evicted: results are kept for {ttl_s} s, at most {max_finished} of them and {max_mib} MiB"
    )]
    Evicted {
        id: String,
        ttl_s: f64,
        max_finished: usize,
        max_mib: usize,
    },
    /// The registry was closed by [`Jobs::cancel_all`] (503 `shutting_down`).
    #[error("the server is shutting down and takes no new job")]
    ShuttingDown,
    /// The lane's [`JobLimits::max_pending`] (or [`JobLimits::max_pending_light`]) jobs are
    /// queued or running (429 `queue_full`, with `Retry-After: retry_after_s`).
    #[error("the job queue is full ({max_pending} {lane} jobs queued or running); retry later")]
    QueueFull {
        lane: Lane,
        max_pending: usize,
        retry_after_s: u64,
    },
    /// The job is queued or running: no result yet (409 `job_not_finished`).
    #[error("job `{id}` is {status}: its result is not ready")]
    NotFinished { id: String, status: JobStatus },
    /// The job failed: no result (409 `job_failed`).
    #[error("job `{id}` failed: {message}")]
    Failed { id: String, message: String },
    /// The job was cancelled: no result (409 `job_cancelled`).
    #[error("job `{id}` was cancelled: it has no result")]
    Cancelled { id: String },
    /// A done job without its result: a defect of the registry (500 `internal`).
    #[error("done job `{id}` without output")]
    MissingOutput { id: String },
    /// Every CSV slot, or the CSV bytes in flight, stayed taken for `waited_s` (503
    /// `results_busy`, `Retry-After: retry_after_s`).
    #[error(
        "CSV downloads are being written (at most {readers} at once, holding at most {max_bytes} bytes); this one ({bytes} bytes) found no room within {waited_s} s: retry later"
    )]
    ResultsBusy {
        readers: usize,
        max_bytes: usize,
        bytes: usize,
        waited_s: f64,
        retry_after_s: u64,
    },
}

/// Why a job's work failed: the error its view shows, and what only the log may read.
#[derive(Debug, Clone, PartialEq)]
pub struct JobFailure {
    pub body: ErrorBody,
    /// Logged once when the job fails, never shown.
    pub internal: Option<String>,
}

/// A job's result as its request's `output` asks for it: its JSON views (the job's `result`,
/// `/result` as JSON) are `view`'s when there is one, its CSV download always the whole
/// result's table.
pub struct Shaped<T> {
    pub whole: T,
    pub view: Option<T>,
}

impl<T: Serialize> Serialize for Shaped<T> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.view.as_ref().unwrap_or(&self.whole).serialize(s)
    }
}

impl<T: Tabular> Tabular for Shaped<T> {
    fn name(&self) -> &'static str {
        self.whole.name()
    }

    fn table(&self) -> Result<Table, TableError> {
        self.whole.table()
    }
}

/// A finished job's result: its JSON (checked finite, serialised once, sent to every reader
/// from this one copy) and its table, made on demand from the typed value for a CSV reader.
pub struct StoredResult {
    json: Box<RawValue>,
    table: TableOf,
    name: &'static str,
    held: usize,
    table_bytes: usize,
}

type TableOf = Box<dyn Fn() -> Result<Table, TableError> + Send + Sync>;

impl StoredResult {
    fn of<T: Tabular + Serialize + Send + Sync + 'static>(value: T) -> Result<Self, TableError> {
        check_json(&value)?;
        let json = serde_json::value::to_raw_value(&value)
            .map_err(|e| TableError::Io(std::io::Error::other(e)))?;
        let name = value.name();
        let value = Arc::new(value);
        let table_bytes = 8 * numbers_in(json.get());
        let held = json.get().len() + table_bytes;
        Ok(StoredResult {
            json,
            table: Box::new(move || value.table()),
            name,
            held,
            table_bytes,
        })
    }

    /// What the result holds in memory, as the results cap counts it: its JSON text, and
    /// the typed value kept for CSV readers at 8 bytes for each number of the JSON (a
    /// result is columns of doubles; issue 20.8: counting the JSON alone let a 256 MiB cap
    /// hold 800 MB).
    pub fn held_bytes(&self) -> usize {
        self.held
    }

    /// What a CSV reader of it holds while it reads, as the CSV bytes cap counts it: the
    /// typed value's numbers, 8 bytes each ([`JobLimits::max_csv_bytes`]).
    pub fn table_bytes(&self) -> usize {
        self.table_bytes
    }

    /// The result's JSON text.
    pub fn json(&self) -> &RawValue {
        &self.json
    }

    /// Its name in download filenames (`cmdshape-{name}.json`).
    pub fn name(&self) -> &'static str {
        self.name
    }

    /// Its table, made now from the typed result.
    pub fn table(&self) -> Result<Table, TableError> {
        (self.table)()
    }
}

/// Numbers in a JSON text: tokens that start with a digit or `-` outside strings.
pub fn numbers_in(json: &str) -> usize {
    let (mut count, mut in_string, mut escaped, mut in_number) = (0, false, false, false);
    for b in json.bytes() {
        if in_string {
            match (escaped, b) {
                (true, _) => escaped = false,
                (false, b'\\') => escaped = true,
                (false, b'"') => in_string = false,
                _ => {}
            }
            continue;
        }
        let number_byte = b.is_ascii_digit() || matches!(b, b'-' | b'+' | b'.' | b'e' | b'E');
        if number_byte && !in_number && (b.is_ascii_digit() || b == b'-') {
            count += 1;
        }
        in_number = number_byte;
        in_string = b == b'"';
    }
    count
}

/// Progress is sent to a job's watch in steps of 1/`PROGRESS_STEPS` of the whole (and at its
/// end): at most this many progress events per job, however many units its work counts.
pub const PROGRESS_STEPS: f64 = 200.0;

/// Where a job is and how far it came: the value of its watch channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JobState {
    pub status: JobStatus,
    /// Fraction done in [0, 1], as [`JobInfo::progress`] when it was sent.
    pub progress: f64,
}

/// The new state when the running work reached `fraction`, if it crossed a step.
fn advanced(state: &mut JobState, fraction: f64) -> bool {
    let step = |f: f64| (f * PROGRESS_STEPS).floor();
    if state.status == JobStatus::Running && step(fraction) > step(state.progress) {
        state.progress = fraction;
        true
    } else {
        false
    }
}

/// What a job's view shows, taken at one instant.
#[derive(Clone)]
pub struct JobInfo {
    pub id: String,
    pub kind: JobKind,
    pub lane: Lane,
    pub status: JobStatus,
    /// Fraction done in [0, 1]: 1 once done, else as far as the work came (it stays there
    /// once cancelled or failed).
    pub progress: f64,
    /// Since it was submitted.
    pub age: Duration,
    /// How long it has run (or ran), once started.
    pub run_time: Option<Duration>,
    /// When done, and asked for.
    pub result: Option<Arc<StoredResult>>,
    /// When failed.
    pub error: Option<ErrorBody>,
}

struct Entry {
    kind: JobKind,
    lane: Lane,
    status: JobStatus,
    created: Instant,
    started: Option<Instant>,
    finished: Option<Instant>,
    progress: Progress,
    output: Option<Arc<StoredResult>>,
    error: Option<ErrorBody>,
    /// Its state, sent on each change; dropped with the entry when it is evicted.
    state: Arc<watch::Sender<JobState>>,
}

impl Entry {
    /// Set the status, and send it with the progress now.
    fn set(&mut self, status: JobStatus) {
        self.status = status;
        let progress = self.progress();
        self.state.send_replace(JobState { status, progress });
    }

    fn progress(&self) -> f64 {
        if self.status == JobStatus::Done {
            1.0
        } else {
            self.progress.fraction()
        }
    }
}

struct Inner {
    entries: HashMap<u64, Entry>,
    /// Finished job numbers, oldest first.
    finished: VecDeque<u64>,
    /// JSON bytes of the finished results kept.
    finished_bytes: usize,
    next: u64,
    /// Set by [`Jobs::cancel_all`] at shutdown: no job is taken after it.
    closed: bool,
}

/// How a job's work ended.
enum Outcome {
    Done(StoredResult),
    Failed(JobFailure),
}

/// The job store and its runner. Cheap to clone (an `Arc`).
#[derive(Clone)]
pub struct Jobs {
    limits: JobLimits,
    /// A per-process tag in every id, so an id from an earlier run is "not found", not
    /// "evicted".
    tag: String,
    inner: Arc<Mutex<Inner>>,
    /// Run slots of the expensive lane and of the cheap one.
    running: Arc<Semaphore>,
    running_light: Arc<Semaphore>,
    /// Jobs whose work is on the blocking pool now.
    working: Arc<AtomicUsize>,
    /// Slots of CSV downloads being written ([`JobLimits::max_csv_readers`]).
    csv_readers: Arc<Semaphore>,
    /// Bytes of CSV downloads being written, one permit a byte ([`JobLimits::max_csv_bytes`]).
    csv_bytes: Arc<Semaphore>,
}

impl Jobs {
    pub fn new(limits: JobLimits) -> Self {
        use std::hash::{BuildHasher, Hasher};
        let mut h = std::collections::hash_map::RandomState::new().build_hasher();
        h.write_u128(
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_nanos())
                .unwrap_or(0),
        );
        let tag = format!("{:08x}", h.finish() as u32);
        Jobs {
            limits,
            tag,
            inner: Arc::new(Mutex::new(Inner {
                entries: HashMap::new(),
                finished: VecDeque::new(),
                finished_bytes: 0,
                next: 1,
                closed: false,
            })),
            running: Arc::new(Semaphore::new(limits.max_running.max(1))),
            running_light: Arc::new(Semaphore::new(limits.max_running_light.max(1))),
            csv_readers: Arc::new(Semaphore::new(limits.max_csv_readers.max(1))),
            csv_bytes: Arc::new(Semaphore::new(
                csv_byte_permits(limits.max_csv_bytes) as usize
            )),
            working: Arc::new(AtomicUsize::new(0)),
        }
    }

    pub fn limits(&self) -> JobLimits {
        self.limits
    }

    fn id_of(&self, n: u64) -> String {
        format!("{}-{n}", self.tag)
    }

    /// The job number of an id of this process, or why there is none.
    fn parse_id(&self, id: &str, inner: &Inner) -> Result<u64, JobError> {
        let not_found = || JobError::NotFound { id: id.to_string() };
        let (tag, n) = id.split_once('-').ok_or_else(not_found)?;
        let n: u64 = n.parse().map_err(|_| not_found())?;
        if tag != self.tag || n == 0 || n >= inner.next {
            return Err(not_found());
        }
        if inner.entries.contains_key(&n) {
            Ok(n)
        } else {
            Err(JobError::Evicted {
                id: id.to_string(),
                ttl_s: self.limits.finished_ttl.as_secs_f64(),
                max_finished: self.limits.max_finished,
                max_mib: self.limits.max_finished_bytes >> 20,
            })
        }
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Inner> {
        // A panic while holding the lock cannot leave the map inconsistent (every update is
        // a single insert or field write), so a poisoned lock is still usable.
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// The registry locked, its expired jobs evicted: every access goes through here.
    fn current(&self) -> std::sync::MutexGuard<'_, Inner> {
        let mut inner = self.lock();
        self.evict(&mut inner, Instant::now());
        inner
    }

    /// Evict finished jobs past their time or past the count.
    fn evict(&self, inner: &mut Inner, now: Instant) {
        while let Some(&n) = inner.finished.front() {
            let expired = inner
                .entries
                .get(&n)
                .and_then(|e| e.finished)
                .is_none_or(|t| now.duration_since(t) >= self.limits.finished_ttl);
            let over_bytes =
                inner.finished.len() > 1 && inner.finished_bytes > self.limits.max_finished_bytes;
            if expired || inner.finished.len() > self.limits.max_finished || over_bytes {
                inner.finished.pop_front();
                if let Some(e) = inner.entries.remove(&n) {
                    inner.finished_bytes -= e.output.map_or(0, |o| o.held_bytes());
                }
            } else {
                break;
            }
        }
    }

    /// Jobs whose work is running on the blocking pool now (a cancelled job's work runs on
    /// until its next look at the cancel flag).
    pub fn working_count(&self) -> usize {
        self.working.load(Ordering::SeqCst)
    }

    /// Wait until no job's work runs, holding every run slot of both lanes so no queued job
    /// starts: after [`Jobs::cancel_all`], at shutdown.
    pub async fn idle(&self) {
        let slots = |n: usize| u32::try_from(n.max(1)).unwrap_or(u32::MAX);
        let _heavy = self
            .running
            .acquire_many(slots(self.limits.max_running))
            .await;
        let _light = self
            .running_light
            .acquire_many(slots(self.limits.max_running_light))
            .await;
    }

    /// Jobs queued or running now, in both lanes.
    pub fn pending_count(&self) -> usize {
        let inner = self.lock();
        Self::pending(&inner, Lane::Light) + Self::pending(&inner, Lane::Heavy)
    }

    fn pending(inner: &Inner, lane: Lane) -> usize {
        inner
            .entries
            .values()
            .filter(|e| e.lane == lane && !e.status.is_finished())
            .count()
    }

    /// The lane's most jobs queued or running, and its run slots.
    fn lane(&self, lane: Lane) -> (usize, &Arc<Semaphore>) {
        match lane {
            Lane::Light => (self.limits.max_pending_light, &self.running_light),
            Lane::Heavy => (self.limits.max_pending, &self.running),
        }
    }

    /// Queue a job in `lane`. `work` runs on the blocking pool when a run slot of its lane is
    /// free; it returns the result or why it failed (the job's `error`; a result with a
    /// non-finite number fails it with `E`'s error for that). Returns the job's id.
    pub fn submit<T, E, F>(&self, kind: JobKind, lane: Lane, work: F) -> Result<String, JobError>
    where
        T: Tabular + Serialize + Send + Sync + 'static,
        E: From<TableError> + Into<JobFailure> + 'static,
        F: FnOnce(&Progress) -> Result<T, E> + Send + 'static,
    {
        let state = Arc::new(watch::Sender::new(JobState {
            status: JobStatus::Queued,
            progress: 0.0,
        }));
        let progress = {
            let state: Weak<watch::Sender<JobState>> = Arc::downgrade(&state);
            Progress::observed(move |fraction| {
                if let Some(state) = state.upgrade() {
                    state.send_if_modified(|s| advanced(s, fraction));
                }
            })
        };
        let n = {
            let mut inner = self.current();
            if inner.closed {
                return Err(JobError::ShuttingDown);
            }
            let (max_pending, _) = self.lane(lane);
            if Self::pending(&inner, lane) >= max_pending {
                return Err(JobError::QueueFull {
                    lane,
                    max_pending,
                    retry_after_s: self.limits.retry_after_s,
                });
            }
            let n = inner.next;
            inner.next += 1;
            inner.entries.insert(
                n,
                Entry {
                    kind,
                    lane,
                    status: JobStatus::Queued,
                    created: Instant::now(),
                    started: None,
                    finished: None,
                    progress: progress.clone(),
                    output: None,
                    error: None,
                    state,
                },
            );
            n
        };
        let jobs = self.clone();
        let slots = Arc::clone(self.lane(lane).1);
        tokio::spawn(async move {
            let Ok(permit) = slots.acquire_owned().await else {
                return;
            };
            if !jobs.start(n) {
                return; // cancelled (or evicted) while queued
            }
            jobs.working.fetch_add(1, Ordering::SeqCst);
            let joined = tokio::task::spawn_blocking(move || {
                let value = work(&progress).map_err(Into::into)?;
                if progress.is_cancelled() {
                    // Dropped by `finish`: a cancelled job keeps its `cancelled` status.
                    return Ok(None);
                }
                match StoredResult::of(value) {
                    Ok(stored) => Ok(Some(stored)),
                    Err(e) => Err(E::from(e).into()),
                }
            })
            .await;
            jobs.working.fetch_sub(1, Ordering::SeqCst);
            drop(permit);
            let outcome = match joined {
                Ok(Ok(Some(stored))) => Outcome::Done(stored),
                Ok(Ok(None)) => return,
                Ok(Err(failure)) => Outcome::Failed(failure),
                Err(e) => {
                    let detail = if e.is_panic() {
                        crate::server::error::panic_message(&*e.into_panic())
                    } else {
                        e.to_string()
                    };
                    tracing::error!(job = n, "job panicked: {detail}");
                    Outcome::Failed(JobFailure {
                        body: ErrorBody {
                            code: "job_panicked",
                            message: "the job's computation panicked (logged on the server); the server is still running".into(),
                            field: None,
                        },
                        internal: None,
                    })
                }
            };
            jobs.finish(n, outcome);
        });
        Ok(self.id_of(n))
    }

    /// Mark a queued job running; false if it was cancelled meanwhile.
    fn start(&self, n: u64) -> bool {
        let mut inner = self.lock();
        match inner.entries.get_mut(&n) {
            Some(e) if e.status == JobStatus::Queued => {
                e.started = Some(Instant::now());
                e.set(JobStatus::Running);
                true
            }
            _ => false,
        }
    }

    fn finish(&self, n: u64, outcome: Outcome) {
        let mut inner = self.lock();
        let now = Instant::now();
        let Some(e) = inner.entries.get_mut(&n) else {
            return;
        };
        if e.status == JobStatus::Cancelled {
            return; // already counted as finished when it was cancelled
        }
        e.finished = Some(now);
        match outcome {
            Outcome::Done(out) => {
                let bytes = out.held_bytes();
                e.output = Some(Arc::new(out));
                e.set(JobStatus::Done);
                inner.finished_bytes += bytes;
            }
            Outcome::Failed(failure) => {
                if let Some(detail) = &failure.internal {
                    tracing::error!(job = n, "job failed: {detail}");
                }
                e.error = Some(failure.body);
                e.set(JobStatus::Failed);
            }
        }
        inner.finished.push_back(n);
        self.evict(&mut inner, now);
    }

    /// Cancel a queued or running job (a finished one is left as it is). Returns what its
    /// view shows after.
    pub fn cancel(&self, id: &str) -> Result<JobInfo, JobError> {
        let mut inner = self.current();
        let n = self.parse_id(id, &inner)?;
        let mut newly = false;
        if let Some(e) = inner.entries.get_mut(&n) {
            if !e.status.is_finished() {
                e.progress.cancel();
                e.set(JobStatus::Cancelled);
                e.finished = Some(Instant::now());
                newly = true;
            }
        }
        if newly {
            inner.finished.push_back(n);
        }
        Ok(self.info_of(&inner, n, false))
    }

    /// Cancel every queued or running job and take no new one (on shutdown).
    pub fn cancel_all(&self) {
        let mut inner = self.lock();
        inner.closed = true;
        let now = Instant::now();
        let mut newly = Vec::new();
        for (&n, e) in inner.entries.iter_mut() {
            if !e.status.is_finished() {
                e.progress.cancel();
                e.set(JobStatus::Cancelled);
                e.finished = Some(now);
                newly.push(n);
            }
        }
        newly.sort_unstable();
        inner.finished.extend(newly);
    }

    fn info_of(&self, inner: &Inner, n: u64, with_result: bool) -> JobInfo {
        let e = &inner.entries[&n];
        let now = Instant::now();
        JobInfo {
            id: self.id_of(n),
            kind: e.kind,
            lane: e.lane,
            status: e.status,
            progress: e.progress(),
            age: now.duration_since(e.created),
            run_time: e
                .started
                .map(|s| e.finished.unwrap_or(now).saturating_duration_since(s)),
            result: if with_result { e.output.clone() } else { None },
            error: e.error.clone(),
        }
    }

    /// What the job's view shows now, with its result when done and `with_result`.
    pub fn info(&self, id: &str, with_result: bool) -> Result<JobInfo, JobError> {
        let inner = self.current();
        let n = self.parse_id(id, &inner)?;
        Ok(self.info_of(&inner, n, with_result))
    }

    /// A receiver of the job's [`JobState`], marked as seen: it wakes on each change of
    /// status and on each [`PROGRESS_STEPS`]th of the work while it runs; a reader slower
    /// than the changes sees the latest. Once the job is evicted its sender is gone (the
    /// receiver's `changed` fails).
    pub fn watch(&self, id: &str) -> Result<watch::Receiver<JobState>, JobError> {
        let inner = self.current();
        let n = self.parse_id(id, &inner)?;
        Ok(inner.entries[&n].state.subscribe())
    }

    /// A finished job's result, or why it has none.
    pub fn output(&self, id: &str) -> Result<Arc<StoredResult>, JobError> {
        let inner = self.current();
        let n = self.parse_id(id, &inner)?;
        let e = &inner.entries[&n];
        let id = id.to_string();
        match e.status {
            JobStatus::Done => e.output.clone().ok_or(JobError::MissingOutput { id }),
            status @ (JobStatus::Queued | JobStatus::Running) => {
                Err(JobError::NotFinished { id, status })
            }
            JobStatus::Failed => Err(JobError::Failed {
                id,
                message: e
                    .error
                    .as_ref()
                    .map(|b| b.message.clone())
                    .unwrap_or_default(),
            }),
            JobStatus::Cancelled => Err(JobError::Cancelled { id }),
        }
    }

    /// A slot to write a CSV of `bytes` in ([`JobLimits::max_csv_readers`]) and its bytes
    /// ([`JobLimits::max_csv_bytes`]), held until it is dropped; waits at most `wait` for
    /// both.
    pub async fn csv_slot(&self, wait: Duration, bytes: usize) -> Result<CsvSlot, JobError> {
        let busy = || JobError::ResultsBusy {
            readers: self.limits.max_csv_readers,
            max_bytes: self.limits.max_csv_bytes,
            bytes,
            waited_s: wait.as_secs_f64(),
            retry_after_s: self.limits.retry_after_s,
        };
        let cap = csv_byte_permits(self.limits.max_csv_bytes);
        let wanted = u32::try_from(bytes).unwrap_or(u32::MAX).clamp(1, cap);
        let both = async {
            let reader = self.csv_readers.clone().acquire_owned().await?;
            let bytes = self.csv_bytes.clone().acquire_many_owned(wanted).await?;
            Ok::<_, tokio::sync::AcquireError>(CsvSlot {
                _reader: reader,
                _bytes: bytes,
            })
        };
        tokio::time::timeout(wait, both)
            .await
            .map_err(|_| busy())?
            // The semaphores are never closed.
            .map_err(|_| busy())
    }

    /// The CSV bytes held by the downloads being written now.
    pub fn csv_bytes_in_flight(&self) -> usize {
        csv_byte_permits(self.limits.max_csv_bytes) as usize - self.csv_bytes.available_permits()
    }
}

/// A CSV download's place: its reader slot and its bytes, given back when dropped.
pub struct CsvSlot {
    _reader: OwnedSemaphorePermit,
    _bytes: OwnedSemaphorePermit,
}

/// The CSV bytes cap as permits: one a byte, at least 1, at most `u32::MAX` (4 GiB).
fn csv_byte_permits(max: usize) -> u32 {
    u32::try_from(max).unwrap_or(u32::MAX).max(1)
}

impl std::fmt::Debug for Jobs {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Jobs")
            .field("limits", &self.limits)
            .finish()
    }
}
