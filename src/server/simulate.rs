//! `POST /api/simulate`: a robot simulation ([`crate::robot::simulate_with`]) as a
//! background job; 202 with the job. Every check of the simulation
//! ([`SimulationRequest::check`]: the sections, the move, and what needs the move and the
//! controller together, such as `simulation.duration` past the move or a stable RK4 step)
//! runs before the job is queued, and the move is designed then too, so bad input is a 422
//! at once and the job only simulates. The job reports the fraction of simulated time done
//! as its progress and stops within a fraction of a millisecond of CPU when cancelled.

use axum::extract::State;
use axum::http::StatusCode;
use axum::response::Response;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::error::AppError;
use super::error::SubmitErrors;
use super::extract::{ApiJson, path_error};
use super::jobs::{JobKind, JobView, Shaped, start};
use super::{AppState, Lane};
use crate::budget::Budget;
use crate::limits::Valid;
use crate::modal;
use crate::plant::Simulation;
use crate::robot::{self, RobotError};
use crate::shaping::Modes;

pub fn routes() -> OpenApiRouter<AppState> {
    OpenApiRouter::new().routes(routes!(start_simulation))
}

impl From<RobotError> for AppError {
    fn from(e: RobotError) -> Self {
        let message = e.to_string();
        match e {
            RobotError::Field(f) => {
                AppError::invalid("invalid_parameter", f.field().to_string(), message)
            }
            RobotError::Diverged { .. } => {
                AppError::new(StatusCode::UNPROCESSABLE_ENTITY, "diverged", message)
            }
            RobotError::ModesFailed { .. } => {
                AppError::new(StatusCode::UNPROCESSABLE_ENTITY, "modes_failed", message)
            }
            // Only a job is cancelled; its `cancelled` status stands, this body is dropped.
            RobotError::Cancelled { .. } => {
                AppError::new(StatusCode::CONFLICT, "cancelled", message)
            }
            // The shaping core's field errors arrive already prefixed (`design.rho`) when
            // they come through the request's own checks; others have no field.
            RobotError::Shaping(s) => AppError::from(s),
        }
    }
}

/// `plant.kind` picks the plant ([`Simulation`]): absent or `robot` the thesis robot, `modal`
/// a modal plant.
#[utoipa::path(post, path = "/api/simulate", tag = "simulate", request_body = Simulation,
    responses((status = ACCEPTED, description = "queued: the job (Location: its URL)", body = JobView,
        headers(("Location" = String, description = "the job's URL"))), SubmitErrors))]
async fn start_simulation(
    State(state): State<AppState>,
    ApiJson(body): ApiJson<serde_json::Value>,
) -> Result<Response, AppError> {
    let mut req = match Simulation::from_json(body).map_err(path_error)? {
        Simulation::Modal(req) => {
            // A modal simulation takes about a millisecond: run it now, so bad input (a
            // mode above the command's Nyquist frequency) is a 422 at submit, and the job
            // only hands the result over.
            let lane = match &req.design {
                Some(d) => {
                    super::design::validate_design(d, "design")?;
                    if let Modes::FromRobot(_) = d.modes {
                        return Err(AppError::invalid(
                            "invalid_parameter",
                            "design.modes",
                            "expected listed modes for a modal plant: modes \"robot\" are \
                             the robot's, and a modal plant's modes are its plant.modes (list \
                             them as the design's modes); got \"robot\"",
                        ));
                    }
                    state.config.budget.check_design(d, "design")?;
                    super::design::design_lane(&state.config.budget, d)
                }
                None => Lane::Light,
            };
            let req = Valid::owned(*req)?;
            let result = state
                .compute(lane, move |_| {
                    let whole = modal::simulate_modal(req.as_ref())?;
                    let view = (!req.output.is_whole()).then(|| whole.shaped(&req.output));
                    Ok(Shaped { whole, view })
                })
                .await?;
            // Its job only hands the result over: the cheap lane.
            return start(&state.jobs, JobKind::Simulate, Lane::Light, move |_| {
                Ok(result)
            });
        }
        Simulation::Robot(req) => *req,
    };
    // Every check the simulation makes, without designing (microseconds, or a scan of a
    // posted trajectory): a 422 with its field now, not a failed job.
    if let Some(d) = &req.design {
        super::design::validate_design(d, "design")?;
        state.config.budget.check_simulation_design(d)?;
    }
    req.check()?;
    // Design the move now (milliseconds): a design that fails is a 422 too, before any job
    // exists, and the job only simulates.
    if let Some(lane) = req
        .design
        .as_ref()
        .map(|d| super::design::design_lane(&state.config.budget, d))
    {
        req = state
            .compute(lane, move |_| {
                let trajectory = req.motor_trajectory()?.into_owned();
                req.design = None;
                req.trajectory = Some(trajectory);
                Ok(req)
            })
            .await?;
    }
    let lane = Lane::of_job(&state.config.budget, Budget::simulation_works(&req));
    start(&state.jobs, JobKind::Simulate, lane, move |progress| {
        let whole = robot::simulate_with(&req, progress)?;
        let view = (!req.output.is_whole()).then(|| whole.shaped(&req.output));
        Ok(Shaped { whole, view })
    })
}
