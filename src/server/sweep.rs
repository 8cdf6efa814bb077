//! `POST /api/sweep`: a ρ sweep ([`crate::study`]) as a background job; 202 with the job.

use axum::extract::State;
use axum::http::StatusCode;
use axum::response::Response;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::error::AppError;
use super::error::SubmitErrors;
use super::extract::MachineJson;
use super::jobs::{JobKind, JobView, start};
use super::{AppState, Lane};
use crate::budget::Budget;
use crate::limits::Valid;
use crate::study::{self, StudyError, SweepRequest};

pub fn routes() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(start_sweep))
}

/// A study's run error (a sweep's, an optimisation's): a field a 422 naming it, a cancel a
/// 409, a shaping error's fields under `design`.
impl From<StudyError> for AppError {
    fn from(e: StudyError) -> Self {
        match e {
            StudyError::Field(f) => {
                AppError::invalid("invalid_parameter", f.field().to_string(), f.to_string())
            }
            StudyError::Cancelled => AppError::new(StatusCode::CONFLICT, "cancelled", "cancelled"),
            StudyError::Shaping(s) => AppError::from(s).within("design"),
            StudyError::Robot(r) => AppError::from(r),
        }
    }
}

/// Start a ρ-sweep job.
#[utoipa::path(post, path = "/api/sweep", tag = "sweep", request_body = SweepRequest,
    responses((status = ACCEPTED, description = "queued: the job (Location: its URL)", body = JobView,
        headers(("Location" = String, description = "the job's URL"))), SubmitErrors))]
async fn start_sweep(
    State(state): State<AppState>,
    MachineJson(req): MachineJson<SweepRequest>,
) -> Result<Response, AppError> {
    // Bad input is a 422 now, not a failed job later.
    let req = Valid::owned(req)?;
    state.config.budget.check_sweep(&req)?;
    // The study reports into the job's progress and stops on its cancel.
    let lane = Lane::of_job(&state.config.budget, Budget::sweep_works(&req));
    start(&state.jobs, JobKind::Sweep, lane, move |progress| {
        Ok(study::run(req.as_ref(), progress)?)
    })
}
