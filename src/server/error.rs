//! The one error type of the server and its JSON envelope
//! `{"error": {"code", "message", "field"}}`.
//!
//! Every failure a client can see goes through [`AppError`]: request validation (422 with the
//! field at fault), malformed bodies (400), unknown or evicted jobs (404), a full job queue
//! (429 with `Retry-After`), and internal failures (500). Internal details never reach the
//! client: they ride along in a response extension and are logged once, by
//! [`log_internal_errors`].
//!
//! The error responses each kind of operation documents in its `#[utoipa::path]`
//! ([`ComputeErrors`], [`SubmitErrors`], [`JobErrors`], …) are here too, beside the envelope
//! they carry ([`Error`]).

use axum::Json;
use axum::extract::Request;
use axum::http::{HeaderValue, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use std::collections::BTreeMap;

use serde::Serialize;
use utoipa::IntoResponses;
use utoipa::openapi::RefOr;
use utoipa::openapi::response::{Response as ApiResponse, ResponseBuilder};

use crate::limits::OutOfRange;
use crate::shaping::ShapingError;

/// The body of an error: a stable machine-readable `code`, a human-readable `message`, and
/// the request field at fault (a path such as `design.modes[1]`), or `null`.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct ErrorBody {
    /// Stable and machine-readable: host_not_allowed, origin_not_allowed, body_timeout,
    /// uri_too_long, headers_too_large, over_budget, request_timeout, malformed_json,
    /// body_read_failed, payload_too_large, unsupported_media_type, unknown_field,
    /// missing_field, invalid_type, unknown_variant, invalid_value, invalid_parameter,
    /// unknown_parameter, missing_parameter, invalid_path, invalid_csv, infeasible,
    /// solver_failed, unusable_design, diverged, modes_failed, cancelled, not_found,
    /// job_not_found, job_evicted, method_not_allowed, job_not_finished, job_failed,
    /// job_cancelled, job_panicked, queue_full, panic, internal, non_finite_result,
    /// not_a_websocket, too_many_live_sockets, invalid_live_message.
    #[schema(value_type = String)]
    pub code: &'static str,
    /// What was wrong and what is accepted.
    pub message: String,
    /// The request field at fault, as a path (`design.modes[1]`), or null.
    #[schema(required = true)]
    pub field: Option<String>,
}

/// An error response. Build it with the constructors; it renders as the envelope.
#[derive(Debug, Clone)]
pub struct AppError {
    pub status: StatusCode,
    pub body: ErrorBody,
    /// Seconds for `Retry-After` (429 only).
    pub retry_after: Option<u64>,
    /// What went wrong inside (500 only): logged, never sent.
    pub internal: Option<String>,
}

/// The detail of an internal error, carried from the handler to the logging middleware.
#[derive(Debug, Clone)]
pub struct InternalDetail(pub String);

impl AppError {
    pub fn new(status: StatusCode, code: &'static str, message: impl Into<String>) -> Self {
        AppError {
            status,
            body: ErrorBody {
                code,
                message: message.into(),
                field: None,
            },
            retry_after: None,
            internal: None,
        }
    }

    /// Attach the request field at fault.
    pub fn with_field(mut self, field: impl Into<String>) -> Self {
        self.body.field = Some(field.into());
        self
    }

    /// Prefix the field at fault with the enclosing field (`rho` → `design.rho`).
    pub fn within(mut self, parent: &str) -> Self {
        if let Some(f) = self.body.field.take() {
            self.body.field = Some(join_field(parent, &f));
        }
        self
    }

    /// 400: the body is not JSON, or not the JSON shape expected.
    pub fn malformed(message: impl Into<String>) -> Self {
        AppError::new(StatusCode::BAD_REQUEST, "malformed_json", message)
    }

    /// 422: a field is out of range, of the wrong type, unknown or missing.
    pub fn invalid(
        code: &'static str,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        AppError::new(StatusCode::UNPROCESSABLE_ENTITY, code, message).with_field(field)
    }

    pub fn not_found(code: &'static str, message: impl Into<String>) -> Self {
        AppError::new(StatusCode::NOT_FOUND, code, message)
    }

    /// 429 with `Retry-After`.
    pub fn queue_full(message: impl Into<String>, retry_after_s: u64) -> Self {
        let mut e = AppError::new(StatusCode::TOO_MANY_REQUESTS, "queue_full", message);
        e.retry_after = Some(retry_after_s);
        e
    }

    /// 500: a generic message for the client, the detail for the log.
    pub fn internal(detail: impl Into<String>) -> Self {
        let mut e = AppError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "internal",
            "internal server error (logged on the server)",
        );
        e.internal = Some(detail.into());
        e
    }
}

/// `parent.child`, or `parent[0]` when the child is an index.
pub fn join_field(parent: &str, child: &str) -> String {
    if parent.is_empty() || parent == "." {
        child.to_string()
    } else if child.is_empty() || child == "." {
        parent.to_string()
    } else if child.starts_with('[') {
        format!("{parent}{child}")
    } else {
        format!("{parent}.{child}")
    }
}

impl std::fmt::Display for AppError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} {}: {}",
            self.status.as_u16(),
            self.body.code,
            self.body.message
        )
    }
}

#[derive(Serialize)]
struct Envelope<'a> {
    error: &'a ErrorBody,
}

impl IntoResponse for AppError {
    fn into_response(self) -> Response {
        let mut res = (self.status, Json(Envelope { error: &self.body })).into_response();
        if let Some(s) = self.retry_after {
            res.headers_mut()
                .insert(header::RETRY_AFTER, HeaderValue::from(s));
        }
        if let Some(detail) = self.internal {
            res.extensions_mut().insert(InternalDetail(detail));
        }
        res
    }
}

impl From<ShapingError> for AppError {
    fn from(e: ShapingError) -> Self {
        let message = e.to_string();
        match e {
            ShapingError::Field(f) => {
                AppError::invalid("invalid_parameter", f.field().to_string(), message)
            }
            ShapingError::Infeasible { .. } => {
                AppError::new(StatusCode::UNPROCESSABLE_ENTITY, "infeasible", message)
            }
            ShapingError::SolverFailed { .. } => {
                AppError::new(StatusCode::UNPROCESSABLE_ENTITY, "solver_failed", message)
            }
            ShapingError::Cancelled => AppError::new(StatusCode::CONFLICT, "cancelled", message),
            ShapingError::Unusable { .. } => {
                AppError::new(StatusCode::UNPROCESSABLE_ENTITY, "unusable_design", message)
            }
        }
    }
}

impl From<OutOfRange> for AppError {
    fn from(e: OutOfRange) -> Self {
        AppError::invalid("invalid_parameter", e.field.clone(), e.to_string())
    }
}

impl From<crate::budget::OverBudget> for AppError {
    fn from(e: crate::budget::OverBudget) -> Self {
        AppError::invalid("over_budget", e.field.clone(), e.to_string())
    }
}

/// Middleware: log the detail of every internal error once, then drop it.
pub async fn log_internal_errors(req: Request, next: Next) -> Response {
    let method = req.method().clone();
    let uri = req.uri().clone();
    let mut res = next.run(req).await;
    if let Some(InternalDetail(detail)) = res.extensions_mut().remove::<InternalDetail>() {
        tracing::error!(%method, %uri, status = res.status().as_u16(), "internal error: {detail}");
    }
    res
}

/// The message a panic carried (for the log; never sent to a client).
pub(crate) fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else {
        "a panic with a non-string payload".to_string()
    }
}

/// The response of tower-http's `CatchPanic`: a 500 envelope; the panic message is logged.
pub fn panic_response(err: Box<dyn std::any::Any + Send + 'static>) -> Response {
    let detail = panic_message(&*err);
    let mut e = AppError::new(
        StatusCode::INTERNAL_SERVER_ERROR,
        "panic",
        "the request handler panicked; the server is still running (logged on the server)",
    );
    e.internal = Some(format!("handler panicked: {detail}"));
    e.into_response()
}

/// The error envelope every 4xx and 5xx response carries.
#[derive(Serialize, utoipa::ToSchema)]
pub struct Error {
    pub error: ErrorBody,
}

/// The error responses of an operation, as the `*Errors` types below give them to
/// `#[utoipa::path(responses(...))]`: each status with what it means, all with the
/// [`Error`] envelope.
fn errors(codes: &[u16]) -> BTreeMap<String, RefOr<ApiResponse>> {
    codes
        .iter()
        .map(|&c| {
            let description = match c {
                400 => "malformed JSON, or not the expected shape (on GET /api/live: not a WebSocket upgrade, not_a_websocket)",
                403 => {
                    "a Host or Origin the server does not answer (host_not_allowed, origin_not_allowed)"
                }
                404 => "no such job (job_not_found), or evicted (job_evicted); not_found elsewhere",
                408 => "the body did not arrive within the body read timeout (body_timeout)",
                409 => "the job has no result (job_not_finished, job_failed, job_cancelled)",
                413 => "body over the limit (1 MiB; 16 MiB for /api/identify)",
                415 => "not application/json (a missing Content-Type included)",
                422 => {
                    "a field out of range, unknown, missing or of the wrong type (field names it), or the request over the budget (over_budget)"
                }
                429 => "the job queue is full; see Retry-After",
                500 => "internal error or panic (logged on the server)",
                503 => "the computation passed the request timeout and was stopped (request_timeout), the server is shutting down and takes no job (shutting_down), the live sockets are all taken (too_many_live_sockets, Retry-After), or result downloads are at their cap (results_busy, Retry-After)",
                _ => "error",
            };
            let response = ResponseBuilder::new()
                .description(description)
                .content(
                    "application/json",
                    utoipa::openapi::ContentBuilder::new()
                        .schema(Some(utoipa::openapi::Ref::from_schema_name("Error")))
                        .build(),
                )
                .build();
            (c.to_string(), RefOr::T(response))
        })
        .collect()
}

/// The errors of a synchronous computation (`POST /api/design` and its kind).
pub struct ComputeErrors;
impl IntoResponses for ComputeErrors {
    fn responses() -> BTreeMap<String, RefOr<ApiResponse>> {
        errors(&[400, 403, 408, 413, 415, 422, 500, 503])
    }
}

/// The errors of a job's submission.
pub struct SubmitErrors;
impl IntoResponses for SubmitErrors {
    fn responses() -> BTreeMap<String, RefOr<ApiResponse>> {
        errors(&[400, 403, 408, 413, 415, 422, 429, 500, 503])
    }
}

/// The errors of a job's URLs: no such job.
pub struct JobErrors;
impl IntoResponses for JobErrors {
    fn responses() -> BTreeMap<String, RefOr<ApiResponse>> {
        errors(&[403, 404])
    }
}

/// The errors of a job's result: no such job, or no result.
pub struct ResultErrors;
impl IntoResponses for ResultErrors {
    fn responses() -> BTreeMap<String, RefOr<ApiResponse>> {
        errors(&[403, 404, 409, 422])
    }
}

/// The errors of a GET with query parameters.
pub struct QueryErrors;
impl IntoResponses for QueryErrors {
    fn responses() -> BTreeMap<String, RefOr<ApiResponse>> {
        errors(&[403, 422, 500, 503])
    }
}

/// The errors of the live channel's upgrade (`GET /api/live`).
pub struct LiveErrors;
impl IntoResponses for LiveErrors {
    fn responses() -> BTreeMap<String, RefOr<ApiResponse>> {
        errors(&[400, 403, 503])
    }
}

/// The errors of a GET of a file: no such file.
pub struct FileErrors;
impl IntoResponses for FileErrors {
    fn responses() -> BTreeMap<String, RefOr<ApiResponse>> {
        errors(&[400, 403, 404])
    }
}
