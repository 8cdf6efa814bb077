//! `POST /api/design`, `POST /api/spectrum`, `POST /api/sensitivity`: the synchronous
//! computations of the shaping core, each answered in one request (they take milliseconds),
//! run on the blocking pool, and downloadable as CSV.

use std::sync::Arc;

use axum::extract::State;
use axum::http::HeaderMap;
use axum::response::Response;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::download::{Format, FormatQuery, negotiate, respond};
use super::error::AppError;
use super::error::ComputeErrors;
use super::extract::{ApiJson, ApiQuery, WithOutput};
use super::{AppState, Lane};
use crate::budget::Budget;
use crate::progress::Progress;
use crate::robot::{self, ControllerParams, DesignAnswer, ResolvedModes, RobotParams};
use crate::shaping::{
    DesignCache, DesignRequest, Designer, Output, Sensitivity, SensitivityRequest, Spectrum,
    SpectrumRequest,
};

pub fn routes() -> OpenApiRouter<AppState> {
    OpenApiRouter::new()
        .routes(routes!(design))
        .routes(routes!(spectrum))
        .routes(routes!(sensitivity))
}

/// Validate a design request nested under `parent`, so the error names `parent.field`.
pub fn validate_design(d: &DesignRequest, parent: &str) -> Result<(), AppError> {
    d.validate().map_err(|e| AppError::from(e).within(parent))
}

/// Fill a design's modes `"robot"` from the robot at each segment's configuration
/// (docs/method.md §4.4), errors named under `parent`, its designs through the server's
/// cache `designs` (a repeated request solves none of them again). With the design the route
/// then solves, that is up to [`robot::SEGMENT_MODES_MAX_DESIGNS`] designs: call it on the
/// blocking pool, with a robot and controller already checked.
pub fn resolve_modes(
    d: &mut DesignRequest,
    parent: &str,
    robot: &RobotParams,
    controller: &ControllerParams,
    designs: &DesignCache,
    progress: &Progress,
) -> Result<Option<ResolvedModes>, AppError> {
    robot::resolve_segment_modes(d, robot, controller, designs, progress)
        .map_err(|e| AppError::from(e).within(parent))
}

/// Design a command (any method, comparators included); with `output.simulation`, the
/// answer carries the simulation of the same solve on the robot (docs/api.md, *A design with
/// its simulation*).
#[utoipa::path(post, path = "/api/design", tag = "design", params(FormatQuery),
    request_body = DesignRequest,
    responses((status = OK, description = "the design (with `simulation` when output.simulation asks for it); text/csv: one row per sample at sample_rate: time_s,f,motor1_acceleration_rad_s2,motor1_velocity_rad_s,motor1_position_rad,motor2_…", content(
        (DesignAnswer = "application/json"),
        (String = "text/csv"))),
        ComputeErrors))]
async fn design(
    State(state): State<AppState>,
    ApiQuery(query): ApiQuery<FormatQuery>,
    headers: HeaderMap,
    WithOutput(mut req, output, simulation): WithOutput,
) -> Result<Response, AppError> {
    let how = negotiate(&query, &headers);
    validate_design(&req, "")?;
    state.config.budget.check_design(&req, "")?;
    let Some(sim) = simulation else {
        check_output(&state, &req, &output, how.format)?;
        let lane = output_lane(&state.config.budget, &req, &output);
        let designs = Arc::clone(&state.designs);
        return state
            .compute(lane, move |progress| {
                let segment_modes = resolve_modes(
                    &mut req,
                    "",
                    &RobotParams::default(),
                    &ControllerParams::default(),
                    &designs,
                    progress,
                )?;
                let design = designs.design(&req, &output, progress)?;
                respond(
                    DesignAnswer {
                        design,
                        segment_modes,
                        simulation: None,
                    },
                    how,
                )
            })
            .await;
    };
    check_output(&state, &req, &output, how.format)?;
    csv_is_whole(how.format, false)?;
    sim.check(&req)?;
    state.config.budget.check_design_simulation(
        &sim.controller,
        &sim.simulation,
        crate::shaping::trajectory_end(&req),
    )?;
    let designs = Arc::clone(&state.designs);
    let simulations = Arc::clone(&state.simulations);
    // A simulation takes tens of milliseconds: the heavy lane, so closed forms and
    // comparators never wait behind it. A kept one costs only its design: the page's
    // request for the series of the run its figures' request made does not queue behind
    // the next step's simulation.
    let lane = if simulations.holds(&req, &sim) {
        output_lane(&state.config.budget, &req, &output)
    } else {
        Lane::Heavy
    };
    state
        .compute(lane, move |progress| {
            let segment_modes = resolve_modes(
                &mut req,
                "",
                &sim.robot,
                &sim.controller,
                &designs,
                progress,
            )?;
            let (design, simulation) =
                robot::design_simulated(&*designs, &simulations, &req, &output, &sim, progress)?;
            respond(
                DesignAnswer {
                    design,
                    segment_modes,
                    simulation: Some(simulation),
                },
                how,
            )
        })
        .await
}

/// A design's `output` before any work: in range, within the budget, and only for JSON (a
/// CSV is the whole table at the controller rate: the download).
fn check_output(
    state: &AppState,
    req: &DesignRequest,
    output: &Output,
    format: Format,
) -> Result<(), AppError> {
    csv_is_whole(format, output.is_whole())?;
    if output.is_whole() {
        return Ok(());
    }
    output.validate()?;
    let budget = &state.config.budget;
    if let Some(o) = &output.spectrum {
        budget
            .check_spectrum(&o.request(req))
            .map_err(|e| AppError::from(e).within("output.spectrum"))?;
    }
    if let Some(o) = &output.sensitivity {
        budget
            .check_sensitivity(&o.request(req))
            .map_err(|e| AppError::from(e).within("output.sensitivity"))?;
    }
    Ok(())
}

/// A CSV is the whole table (the download): an `output` that leaves something out (`whole`
/// false) shapes the JSON answer only, and with CSV is a 422 on `output`.
pub(super) fn csv_is_whole(format: Format, whole: bool) -> Result<(), AppError> {
    if whole || format == Format::Json {
        return Ok(());
    }
    Err(AppError::invalid(
        "invalid_parameter",
        "output",
        "output shapes the JSON answer only: a CSV is the whole table (drop output, or ask \
         for JSON)",
    ))
}

/// |A(ω)| of a design or of a sampled profile, with its windows and troughs.
#[utoipa::path(post, path = "/api/spectrum", tag = "design", params(FormatQuery),
    request_body = SpectrumRequest,
    responses((status = OK, description = "the spectrum; text/csv: omega_rad_s,magnitude,magnitude_db,bang_bang_magnitude,bang_bang_db", content(
        (Spectrum = "application/json"),
        (String = "text/csv"))),
        ComputeErrors))]
async fn spectrum(
    State(state): State<AppState>,
    ApiQuery(query): ApiQuery<FormatQuery>,
    headers: HeaderMap,
    ApiJson(mut req): ApiJson<SpectrumRequest>,
) -> Result<Response, AppError> {
    let how = negotiate(&query, &headers);
    csv_is_whole(how.format, req.output.is_whole())?;
    if let Some(d) = &req.design {
        validate_design(d, "design")?;
    }
    state.config.budget.check_spectrum(&req)?;
    let lane = Lane::of(&state.config.budget, &Budget::spectrum_works(&req));
    let designs = Arc::clone(&state.designs);
    state
        .compute(lane, move |progress| {
            if let Some(d) = &mut req.design {
                resolve_modes(
                    d,
                    "design",
                    &RobotParams::default(),
                    &ControllerParams::default(),
                    &designs,
                    progress,
                )?;
            }
            let result = designs.spectrum(&req, progress)?;
            respond(result, how)
        })
        .await
}

/// Residual vibration against ω/ω_design, with the tolerance band.
#[utoipa::path(post, path = "/api/sensitivity", tag = "design", params(FormatQuery),
    request_body = SensitivityRequest,
    responses((status = OK, description = "the curves; text/csv: one row per (curve, ratio): mode_rad_s,damping_ratio,frequency_ratio,amplitude_rad_per_rad", content(
        (Sensitivity = "application/json"),
        (String = "text/csv"))),
        ComputeErrors))]
async fn sensitivity(
    State(state): State<AppState>,
    ApiQuery(query): ApiQuery<FormatQuery>,
    headers: HeaderMap,
    ApiJson(mut req): ApiJson<SensitivityRequest>,
) -> Result<Response, AppError> {
    let how = negotiate(&query, &headers);
    csv_is_whole(how.format, req.output.is_whole())?;
    validate_design(&req.design, "design")?;
    state.config.budget.check_sensitivity(&req)?;
    let lane = Lane::of(&state.config.budget, &Budget::sensitivity_works(&req));
    let designs = Arc::clone(&state.designs);
    state
        .compute(lane, move |progress| {
            resolve_modes(
                &mut req.design,
                "design",
                &RobotParams::default(),
                &ControllerParams::default(),
                &designs,
                progress,
            )?;
            let result = designs.sensitivity(&req, progress)?;
            respond(result, how)
        })
        .await
}

/// The lane of a design by its own cost.
pub fn design_lane(budget: &Budget, d: &DesignRequest) -> Lane {
    Lane::of(budget, &Budget::design_works(d))
}

/// The lane of a design with what its `output` asks for (its spectrum, its sensitivity).
fn output_lane(budget: &Budget, d: &DesignRequest, output: &Output) -> Lane {
    let mut works = Budget::design_works(d).to_vec();
    if let Some(o) = &output.spectrum {
        works.extend(Budget::spectrum_works(&o.request(d)));
    }
    if let Some(o) = &output.sensitivity {
        works.extend(Budget::sensitivity_works(&o.request(d)));
    }
    Lane::of(budget, &works)
}
