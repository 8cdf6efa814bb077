//! `POST /api/design`, `POST /api/spectrum`, `POST /api/sensitivity`: the synchronous
//! computations of the shaping core, each answered in one request (they take milliseconds),
//! run on the blocking pool, and downloadable as CSV.

use std::sync::Arc;

use axum::Router;
use axum::extract::State;
use axum::http::HeaderMap;
use axum::response::Response;
use axum::routing::post;

use super::download::{FormatQuery, negotiate, respond};
use super::error::AppError;
use super::extract::{ApiJson, ApiQuery};
use super::{AppState, Lane};
use crate::shaping::{DesignRequest, Method, SensitivityRequest, SpectrumRequest};

pub fn routes() -> Router<AppState> {
    Router::new()
        .route("/api/design", post(design))
        .route("/api/spectrum", post(spectrum))
        .route("/api/sensitivity", post(sensitivity))
}

/// Validate a design request nested under `parent`, so the error names `parent.field`.
pub fn validate_design(d: &DesignRequest, parent: &str) -> Result<(), AppError> {
    d.validate().map_err(|e| AppError::from(e).within(parent))
}

async fn design(
    State(state): State<AppState>,
    ApiQuery(query): ApiQuery<FormatQuery>,
    headers: HeaderMap,
    ApiJson(req): ApiJson<DesignRequest>,
) -> Result<Response, AppError> {
    let how = negotiate(&query, &headers);
    validate_design(&req, "")?;
    state.config.budget.check_design(&req, "")?;
    let designs = Arc::clone(&state.designs);
    state
        .compute(design_lane(&req), move |_| {
            let result = designs.design(&req)?;
            respond(result, how)
        })
        .await
}

async fn spectrum(
    State(state): State<AppState>,
    ApiQuery(query): ApiQuery<FormatQuery>,
    headers: HeaderMap,
    ApiJson(req): ApiJson<SpectrumRequest>,
) -> Result<Response, AppError> {
    let how = negotiate(&query, &headers);
    if let Some(d) = &req.design {
        validate_design(d, "design")?;
    }
    state.config.budget.check_spectrum(&req)?;
    let lane = match &req.design {
        Some(d) => design_lane(d),
        None => Lane::Heavy,
    };
    let designs = Arc::clone(&state.designs);
    state
        .compute(lane, move |progress| {
            let result = designs.spectrum_with(&req, progress)?;
            respond(result, how)
        })
        .await
}

async fn sensitivity(
    State(state): State<AppState>,
    ApiQuery(query): ApiQuery<FormatQuery>,
    headers: HeaderMap,
    ApiJson(req): ApiJson<SensitivityRequest>,
) -> Result<Response, AppError> {
    let how = negotiate(&query, &headers);
    validate_design(&req.design, "design")?;
    state.config.budget.check_sensitivity(&req)?;
    let designs = Arc::clone(&state.designs);
    state
        .compute(design_lane(&req.design), move |_| {
            let result = designs.sensitivity(&req)?;
            respond(result, how)
        })
        .await
}

/// The constrained fits solve QPs (up to seconds); closed forms and comparators take
/// milliseconds and never wait behind them.
pub fn design_lane(d: &DesignRequest) -> Lane {
    if matches!(d.method, Method::ConstrainedL2 | Method::L1) {
        Lane::Heavy
    } else {
        Lane::Light
    }
}
