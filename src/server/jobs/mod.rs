//! Background jobs over HTTP: simulations, sweeps, optimisations and studies run off the
//! request path, in the [`registry`] ([`Jobs`]: the queue, the job states, the results
//! store, its limits); this module is the routes over it, and maps each [`JobError`] to its
//! status and code.
//!
//! Routes: `GET /api/jobs/{id}`, `DELETE /api/jobs/{id}`, `GET /api/jobs/{id}/events`
//! (server-sent events), `GET /api/jobs/{id}/result`. The routes that start a job call
//! [`start`]: a 202 with the job's view and `Location`, or the registry's refusal (429
//! `queue_full` with `Retry-After`, 503 `shutting_down`).

use std::convert::Infallible;
use std::time::Duration;

use axum::extract::State;
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::sse::{Event, KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use futures_util::stream;
use serde::Serialize;
use serde_json::value::RawValue;
use tokio::sync::watch;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::download::{FormatQuery, json_bytes, negotiate, raw_response};
use super::error::{AppError, ErrorBody, JobErrors, ResultErrors};
use super::extract::{ApiPath, ApiQuery};
use super::{AppState, Lane};
use crate::modal::ModalSimulationResult;
use crate::progress::Progress;
use crate::robot::SimulationResult;
use crate::robustness::RobustnessResult;
use crate::study::SweepResult;
use crate::table::Tabular;

pub mod registry;

pub use registry::{
    JobError, JobFailure, JobInfo, JobKind, JobLimits, JobState, JobStatus, Jobs, Shaped,
    StoredResult,
};

impl From<JobError> for AppError {
    fn from(e: JobError) -> Self {
        let message = e.to_string();
        match e {
            JobError::NotFound { .. } => AppError::not_found("job_not_found", message),
            JobError::Evicted { .. } => AppError::not_found("job_evicted", message),
            JobError::ShuttingDown => {
                AppError::new(StatusCode::SERVICE_UNAVAILABLE, "shutting_down", message)
            }
            JobError::QueueFull { retry_after_s, .. } => {
                AppError::queue_full(message, retry_after_s)
            }
            JobError::NotFinished { .. } => {
                AppError::new(StatusCode::CONFLICT, "job_not_finished", message)
            }
            JobError::Failed { .. } => AppError::new(StatusCode::CONFLICT, "job_failed", message),
            JobError::Cancelled { .. } => {
                AppError::new(StatusCode::CONFLICT, "job_cancelled", message)
            }
            JobError::MissingOutput { .. } => AppError::internal(message),
            JobError::ResultsBusy { retry_after_s, .. } => {
                let mut e = AppError::new(StatusCode::SERVICE_UNAVAILABLE, "results_busy", message);
                e.retry_after = Some(retry_after_s);
                e
            }
        }
    }
}

impl From<AppError> for JobFailure {
    fn from(e: AppError) -> Self {
        JobFailure {
            body: e.body,
            internal: e.internal,
        }
    }
}

/// A finished job's result: a simulation's (the robot's or a modal plant's) or a sweep's.
#[derive(Serialize, utoipa::ToSchema)]
#[serde(untagged)]
pub enum JobResult {
    Simulation(Box<SimulationResult>),
    ModalSimulation(Box<ModalSimulationResult>),
    Sweep(Box<SweepResult>),
    Optimize(Box<crate::optimize::OptimizeResult>),
    Robustness(Box<RobustnessResult>),
}

/// What `GET /api/jobs/{id}` returns (the result only when done).
#[derive(Debug, Serialize, utoipa::ToSchema)]
#[schema(as = Job)]
pub struct JobView<'a> {
    pub id: String,
    pub kind: JobKind,
    /// Its queue and run slots, by its cost (`budget.light_job_steps`).
    pub lane: Lane,
    pub status: JobStatus,
    /// Fraction done, [0, 1].
    #[schema(minimum = 0, maximum = 1)]
    pub progress: f64,
    /// Seconds since it was submitted, since it started running, and how long it ran.
    pub age_s: f64,
    #[schema(required = true)]
    pub run_time_s: Option<f64>,
    pub url: String,
    pub events_url: String,
    pub result_url: String,
    /// When done.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schema(value_type = Option<JobResult>)]
    pub result: Option<&'a RawValue>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<ErrorBody>,
}

impl<'a> JobView<'a> {
    fn of(info: &'a JobInfo) -> Self {
        let id = &info.id;
        JobView {
            url: format!("/api/jobs/{id}"),
            events_url: format!("/api/jobs/{id}/events"),
            result_url: format!("/api/jobs/{id}/result"),
            id: id.clone(),
            kind: info.kind,
            lane: info.lane,
            status: info.status,
            progress: info.progress,
            age_s: info.age.as_secs_f64(),
            run_time_s: info.run_time.map(|d| d.as_secs_f64()),
            result: info.result.as_deref().map(|o| o.json()),
            error: info.error.clone(),
        }
    }
}

/// The JSON of a job's view.
fn view_json(info: &JobInfo) -> Result<Vec<u8>, AppError> {
    json_bytes(&JobView::of(info))
}

/// A result's JSON text as a response body that shares the stored job's bytes.
struct StoredJson(std::sync::Arc<StoredResult>);

impl AsRef<[u8]> for StoredJson {
    fn as_ref(&self) -> &[u8] {
        self.0.json().get().as_bytes()
    }
}

/// Queue `work` as a job of `kind` in `lane` and answer 202 with the job's view and
/// `Location`.
pub fn start<T, F>(jobs: &Jobs, kind: JobKind, lane: Lane, work: F) -> Result<Response, AppError>
where
    T: Tabular + Serialize + Send + Sync + 'static,
    F: FnOnce(&Progress) -> Result<T, AppError> + Send + 'static,
{
    let id = jobs.submit(kind, lane, work)?;
    let body = view_json(&jobs.info(&id, false)?)?;
    let mut res = raw_response(StatusCode::ACCEPTED, "application/json", body, None);
    if let Ok(v) = HeaderValue::from_str(&format!("/api/jobs/{id}")) {
        res.headers_mut().insert(header::LOCATION, v);
    }
    Ok(res)
}

pub fn routes() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(get_job, delete_job))
        .routes(routes!(job_events))
        .routes(routes!(job_result))
}

/// A job's status, progress, and its result when done.
#[utoipa::path(get, path = "/api/jobs/{id}", tag = "jobs", params(("id" = String, Path)),
    responses((status = OK, description = "the job", body = JobView), JobErrors))]
async fn get_job(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<String>,
) -> Result<Response, AppError> {
    let body = view_json(&state.jobs.info(&id, true)?)?;
    Ok(raw_response(StatusCode::OK, "application/json", body, None))
}

/// Cancel a job (a finished job is left as it was).
#[utoipa::path(delete, path = "/api/jobs/{id}", tag = "jobs", params(("id" = String, Path)),
    responses((status = OK, description = "the job after cancelling", body = JobView), JobErrors))]
async fn delete_job(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<String>,
) -> Result<Response, AppError> {
    let body = view_json(&state.jobs.cancel(&id)?)?;
    Ok(raw_response(StatusCode::OK, "application/json", body, None))
}

/// A finished job's result alone, as a download (cmdshape-sweep.json,
/// cmdshape-simulation.csv, …).
#[utoipa::path(get, path = "/api/jobs/{id}/result", tag = "jobs",
    params(("id" = String, Path), FormatQuery),
    responses((status = OK, description = "the result; text/csv: sweep: one row per (method, ρ): method,rho,gamma,scale,peak_acceleration_rad_s2,scaled_magnitude_db,residual_magnitude_db,fit_error_l2,fit_error_l1,max_abs_profile,solver_time_ms[,a_rv_m_s2,delta_xy_m,link_deviation_rad,settling_time_s,settled],solver_status,error; simulation: the time series t_s,motor1_desired_rad,…,end_effector_acceleration_m_s2", content(
        (JobResult = "application/json"),
        (String = "text/csv"))),
        ResultErrors))]
async fn job_result(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<String>,
    query: Result<ApiQuery<FormatQuery>, AppError>,
    headers: HeaderMap,
) -> Result<Response, AppError> {
    // An unknown job is a 404 whatever the query says.
    let out = state.jobs.output(&id)?;
    let ApiQuery(query) = query?;
    let how = negotiate(&query, &headers);
    match how.format {
        super::download::Format::Json => {
            let name = format!("cmdshape-{}.json", out.name());
            let body = axum::body::Bytes::from_owner(StoredJson(out));
            Ok(raw_response(
                StatusCode::OK,
                "application/json",
                body,
                Some(&name),
            ))
        }
        super::download::Format::Csv => {
            // A CSV reader holds its own table while it reads: at most
            // `max_csv_readers` at once holding at most `max_csv_bytes`, the rest wait
            // (503 past the request timeout).
            let permit = state
                .jobs
                .csv_slot(state.config.http.request_timeout, out.table_bytes())
                .await?;
            let out2 = out.clone();
            let table = tokio::task::spawn_blocking(move || {
                let table = out2.table()?;
                table.check()?;
                Ok::<_, AppError>(table)
            })
            .await
            .map_err(|e| AppError::internal(format!("CSV task: {e}")))??;
            let written = super::download::stream(move |mut w| table.write_csv(&mut w));
            // The slot is the body's until it is read to its end or dropped.
            let body = axum::body::Body::from_stream(futures_util::stream::unfold(
                (written.into_data_stream(), permit),
                |(mut chunks, permit)| async move {
                    use futures_util::StreamExt;
                    chunks.next().await.map(|c| (c, (chunks, permit)))
                },
            ));
            Ok(raw_response(
                StatusCode::OK,
                "text/csv; charset=utf-8",
                body,
                Some(&format!("cmdshape-{}.csv", out.name())),
            ))
        }
    }
}

/// `GET /api/jobs/{id}/events`: one `message` event (data: the job's view without result)
/// whenever its status or progress changes, pushed from the job's watch channel (progress in
/// steps of 1/200, [`registry::PROGRESS_STEPS`]); the stream ends after the event with a
/// finished status. A client's `EventSource` should close on that event, or it will
/// reconnect and get the final event again.
#[utoipa::path(get, path = "/api/jobs/{id}/events", tag = "jobs", params(("id" = String, Path)),
    responses((status = OK, description = "server-sent events: one unnamed event per change of status or progress (in steps of 1/200 of the work), whose data is a Job (without result), pushed as the job changes; the stream ends after a finished status",
        content_type = "text/event-stream", body = String), JobErrors))]
async fn job_events(
    State(state): State<AppState>,
    ApiPath(id): ApiPath<String>,
) -> Result<impl IntoResponse, AppError> {
    // Fail with a plain 404 before the stream starts if the job is unknown.
    let mut changes = state.jobs.watch(&id)?;
    // The first event is the job as it is now.
    changes.mark_changed();
    struct S {
        jobs: Jobs,
        id: String,
        changes: watch::Receiver<JobState>,
        last: Option<(JobStatus, f64)>,
        seq: u64,
        done: bool,
    }
    let init = S {
        jobs: state.jobs.clone(),
        id,
        changes,
        last: None,
        seq: 0,
        done: false,
    };
    let events = stream::unfold(init, |mut s| async move {
        if s.done {
            return None;
        }
        loop {
            // Closed once the job is evicted: the look below then says so.
            let open = s.changes.changed().await.is_ok();
            match snapshot(&s.jobs, &s.id) {
                Err(e) => {
                    s.done = true;
                    let body = serde_json::json!({ "error": e.body });
                    let ev = Event::default().event("error").data(body.to_string());
                    return Some((Ok::<Event, Infallible>(ev), s));
                }
                Ok((snap, view)) => {
                    if s.last != Some(snap) {
                        s.last = Some(snap);
                        s.seq += 1;
                        s.done = snap.0.is_finished();
                        let ev = Event::default()
                            .id(s.seq.to_string())
                            .data(String::from_utf8(view).unwrap_or_default());
                        return Some((Ok(ev), s));
                    }
                }
            }
            if !open {
                return None;
            }
        }
    });
    Ok(Sse::new(events).keep_alive(KeepAlive::new().interval(Duration::from_secs(15))))
}

/// A job's status and progress, and its view's JSON, taken together.
fn snapshot(jobs: &Jobs, id: &str) -> Result<((JobStatus, f64), Vec<u8>), AppError> {
    let info = jobs.info(id, false)?;
    Ok(((info.status, info.progress), view_json(&info)?))
}
