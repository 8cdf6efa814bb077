//! `POST /api/simulate`: a robot simulation ([`crate::robot::simulate`]) as a background job;
//! 202 with the job. The move (a design's motor trajectories, or the one posted) and the
//! three parameter sections are checked before the job is queued, so bad input is a 422 at
//! once; the checks that need the trajectory and the controller rate together (the
//! simulated time must outlast the move, the RK4 step must be stable, …) run in the job,
//! and fail it with the same error body.

use axum::Router;
use axum::extract::State;
use axum::http::StatusCode;
use axum::response::Response;
use axum::routing::post;

use super::AppState;
use super::download::{Csv, Downloadable};
use super::error::AppError;
use super::extract::ApiJson;
use super::jobs::{JobKind, accepted};
use crate::robot::{self, RobotError, SimulationRequest, SimulationResult};

pub fn routes() -> Router<AppState> {
    Router::new().route("/api/simulate", post(start_simulation))
}

impl From<RobotError> for AppError {
    fn from(e: RobotError) -> Self {
        let message = e.to_string();
        match e {
            RobotError::InvalidParameter { field, .. } => {
                AppError::invalid("invalid_parameter", field, message)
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

async fn start_simulation(
    State(state): State<AppState>,
    ApiJson(mut req): ApiJson<SimulationRequest>,
) -> Result<Response, AppError> {
    req.robot.validate()?;
    req.controller.validate()?;
    req.simulation.validate()?;
    // Design the move now (milliseconds): every design error is a 422 before any job exists,
    // and the job only simulates.
    let req = state
        .compute(move || {
            let trajectory = req.motor_trajectory()?.into_owned();
            // The robot module's trajectory checks (lengths, finiteness, increasing times),
            // reached through `move_modes` with no times: a posted trajectory that fails
            // them is a 422 now, not a failed job.
            robot::move_modes(&req.robot, &req.controller, &trajectory, &[])?;
            req.design = None;
            req.trajectory = Some(trajectory);
            Ok(req)
        })
        .await?;
    let id = state.jobs.submit(JobKind::Simulate, move |ctl| {
        // The core's simulation has no progress or cancel hook: it runs to its end (at most
        // about 1 s of CPU, the core's STEPS_MAX), then the job reports 1.
        let trajectory = req.trajectory.as_ref().expect("set above");
        let result =
            robot::simulate_trajectory(trajectory, &req.robot, &req.controller, &req.simulation)?;
        ctl.set_progress(1.0);
        Ok(result)
    })?;
    accepted(&state.jobs, &id)
}

impl Downloadable for SimulationResult {
    fn name(&self) -> &'static str {
        "simulation"
    }

    /// The time series, one row per kept control sample (the metrics are in the JSON).
    fn csv(&self) -> Result<Csv, AppError> {
        let s = &self.series;
        let mut csv = Csv::new().num("t_s", s.t.clone());
        for (prefix, cols, unit) in [
            ("motor{}_desired", &s.motor_desired, "rad"),
            ("motor{}_actual", &s.motor_actual, "rad"),
            ("motor{}_torque", &s.motor_torque, "nm"),
            ("link{}_angle", &s.link_angle, "rad"),
            ("link{}_acceleration", &s.link_acceleration, "rad_s2"),
        ] {
            for (i, c) in cols.iter().enumerate() {
                csv = csv.num(
                    format!("{}_{unit}", prefix.replace("{}", &(i + 1).to_string())),
                    c.clone(),
                );
            }
        }
        Ok(csv.num(
            "end_effector_acceleration_m_s2",
            s.end_effector_acceleration.clone(),
        ))
    }
}
