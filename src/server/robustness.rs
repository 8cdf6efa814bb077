//! `POST /api/robustness`: a Monte-Carlo robustness study ([`crate::robustness`]) as a
//! background job; 202 with the job. Every check of the study (its own fields, each design
//! and its simulation on the nominal robot, the budget) runs before the job is queued, so bad
//! input is a 422 at once. The job's progress counts simulations; a cancel stops it within a
//! fraction of a millisecond of CPU.

use axum::extract::State;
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
use crate::robustness::{self, RobustnessError, RobustnessRequest};

pub fn routes() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(start_robustness))
}

impl From<RobustnessError> for AppError {
    fn from(e: RobustnessError) -> Self {
        let field = e.field();
        let message = e.to_string();
        // A design's or a simulation's own error, its message and field saying which design.
        let mut error = match e {
            RobustnessError::Study(e) => AppError::from(e),
            RobustnessError::Design { error, .. } => AppError::from(error),
            RobustnessError::Robot { error, .. } => AppError::from(error),
        };
        error.body.message = message;
        error.body.field = field;
        error
    }
}

/// Start a robustness study's job.
#[utoipa::path(post, path = "/api/robustness", tag = "robustness", request_body = RobustnessRequest,
    responses((status = ACCEPTED, description = "queued: the job (Location: its URL)", body = JobView,
        headers(("Location" = String, description = "the job's URL"))), SubmitErrors))]
async fn start_robustness(
    State(state): State<AppState>,
    MachineJson(req): MachineJson<RobustnessRequest>,
) -> Result<Response, AppError> {
    // Bad input is a 422 now, not a failed job later.
    let req = Valid::owned(req)?;
    state
        .config
        .budget
        .check_robustness(&req, req.samples as u64)?;
    let lane = Lane::of_job(&state.config.budget, Budget::robustness_works(&req));
    start(&state.jobs, JobKind::Robustness, lane, move |progress| {
        Ok(robustness::run(req.as_ref(), progress)?)
    })
}
