//! `POST /api/calibrate`: a printer's input shaper from its resonance test
//! ([`crate::calibrate`]), answered in one request on the blocking pool and downloadable
//! as CSV (one row per shaper). The body limit is `/api/identify`'s: a raw record at
//! 3.2 kHz runs to several MiB.

use axum::extract::{DefaultBodyLimit, State};
use axum::http::HeaderMap;
use axum::response::Response;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::download::{FormatQuery, negotiate, respond};
use super::error::AppError;
use super::error::ComputeErrors;
use super::extract::{ApiJson, ApiQuery};
use super::identify::IDENTIFY_BODY_LIMIT_BYTES;
use super::{AppState, Lane};
use crate::calibrate::{CalibrateError, CalibrateRequest, CalibrateResult, Calibration};

pub fn routes() -> OpenApiRouter<AppState> {
    let (schemas, paths, calibrate) = routes!(calibrate_route);
    OpenApiRouter::new().routes((
        schemas,
        paths,
        calibrate.layer(DefaultBodyLimit::max(IDENTIFY_BODY_LIMIT_BYTES)),
    ))
}

impl From<CalibrateError> for AppError {
    fn from(e: CalibrateError) -> Self {
        match e {
            CalibrateError::Input {
                ref field,
                ref source,
            } => {
                let code = match source {
                    crate::identify::IdentifyError::Csv { .. } => "invalid_csv",
                    _ => "invalid_parameter",
                };
                let field = match source.field() {
                    Some(f) if field == "record" => format!("record.{f}"),
                    _ => field.clone(),
                };
                AppError::invalid(code, field, e.to_string())
            }
            CalibrateError::Cancelled => {
                AppError::new(axum::http::StatusCode::CONFLICT, "cancelled", e.to_string())
            }
            e => AppError::invalid(
                "invalid_parameter",
                e.field().unwrap_or_default(),
                e.to_string(),
            ),
        }
    }
}

/// The classic shapers at their best frequencies, the recommended one as printer.cfg
/// lines, and a custom shaper fitted to the spectrum (docs/calibrate.md).
#[utoipa::path(post, path = "/api/calibrate", tag = "identify", params(FormatQuery),
    request_body = CalibrateRequest,
    responses((status = OK, description = "the shapers; text/csv: shaper,frequency_hz,vibrations_percent,smoothing,max_accel,recommended", content(
        (CalibrateResult = "application/json"),
        (String = "text/csv"))),
        ComputeErrors))]
async fn calibrate_route(
    State(state): State<AppState>,
    ApiQuery(query): ApiQuery<FormatQuery>,
    headers: HeaderMap,
    ApiJson(req): ApiJson<CalibrateRequest>,
) -> Result<Response, AppError> {
    let how = negotiate(&query, &headers);
    let budget = state.config.budget;
    state
        .compute(Lane::Heavy, move |progress| {
            let calibration = Calibration::new(&req)?;
            budget.check_calibration(&calibration)?;
            let result = calibration.run(progress)?;
            respond(result, how)
        })
        .await
}
