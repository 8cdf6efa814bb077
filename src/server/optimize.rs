//! `POST /api/optimize`: a command optimised against the simulated robot
//! ([`crate::optimize`]) as a background job; 202 with the job.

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
use crate::optimize::{self, OptimizeRequest};

pub fn routes() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(start_optimize))
}

/// Start an optimisation job: the start design's coefficients optimised against the
/// simulated robot (docs/optimize.md); progress one unit per iteration.
#[utoipa::path(post, path = "/api/optimize", tag = "optimize", request_body = OptimizeRequest,
    responses((status = ACCEPTED, description = "queued: the job (Location: its URL)", body = JobView,
        headers(("Location" = String, description = "the job's URL"))), SubmitErrors))]
async fn start_optimize(
    State(state): State<AppState>,
    MachineJson(req): MachineJson<OptimizeRequest>,
) -> Result<Response, AppError> {
    // Bad input is a 422 now, not a failed job later.
    let req = Valid::owned(req)?;
    state.config.budget.check_design(&req.design, "design")?;
    state.config.budget.check_optimize(&req)?;
    let lane = Lane::of_job(&state.config.budget, Budget::optimize_works(&req));
    start(&state.jobs, JobKind::Optimize, lane, move |progress| {
        Ok(optimize::optimize(req.as_ref(), progress)?)
    })
}
