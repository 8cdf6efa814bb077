//! `POST /api/design`, `POST /api/spectrum`, `POST /api/sensitivity`: the synchronous
//! computations of the shaping core, each answered in one request (they take milliseconds),
//! run on the blocking pool, and downloadable as CSV.

use std::sync::Arc;

use axum::Router;
use axum::extract::State;
use axum::http::HeaderMap;
use axum::response::Response;
use axum::routing::post;

use super::download::{Csv, Downloadable, FormatQuery, negotiate, respond};
use super::error::AppError;
use super::extract::{ApiJson, ApiQuery};
use super::{AppState, Lane};
use crate::shaping::{
    DesignRequest, DesignResult, Method, Sensitivity, SensitivityRequest, Spectrum, SpectrumRequest,
};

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
        .compute(lane, move |cancel| {
            let result = designs.spectrum_with(&req, cancel)?;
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

/// The design's CSV: one row per sample at the controller rate — t, f*, and each motor's
/// desired acceleration, velocity and position.
pub fn design_csv(r: &DesignResult) -> Result<Csv, AppError> {
    let tr = &r.trajectory;
    if r.profile.t.len() != tr.t.len() {
        return Err(AppError::internal(format!(
            "profile has {} samples, trajectory {}",
            r.profile.t.len(),
            tr.t.len()
        )));
    }
    let mut csv = Csv::new()
        .num("t_s", tr.t.clone())
        .num("f", r.profile.f.clone());
    for m in 0..tr.acceleration.len() {
        let k = m + 1;
        csv = csv
            .num(
                format!("motor{k}_acceleration_rad_s2"),
                tr.acceleration[m].clone(),
            )
            .num(format!("motor{k}_velocity_rad_s"), tr.velocity[m].clone())
            .num(format!("motor{k}_position_rad"), tr.position[m].clone());
    }
    Ok(csv)
}

impl Downloadable for DesignResult {
    fn name(&self) -> &'static str {
        "design"
    }
    fn csv(&self) -> Result<Csv, AppError> {
        design_csv(self)
    }
}

impl Downloadable for Spectrum {
    fn name(&self) -> &'static str {
        "spectrum"
    }
    /// One row per frequency: ω, |A| and its dB, and the bang-bang's.
    fn csv(&self) -> Result<Csv, AppError> {
        Ok(Csv::new()
            .num("omega_rad_s", self.omega.clone())
            .num("magnitude", self.magnitude.clone())
            .num("magnitude_db", self.magnitude_db.clone())
            .num("bang_bang_magnitude", self.bang_bang_magnitude.clone())
            .num("bang_bang_db", self.bang_bang_db.clone()))
    }
}

impl Downloadable for Sensitivity {
    fn name(&self) -> &'static str {
        "sensitivity"
    }
    /// Long format: one row per (curve, ratio), so any number of curves fits one table.
    fn csv(&self) -> Result<Csv, AppError> {
        let (mut mode, mut damping, mut ratio, mut amp) = (vec![], vec![], vec![], vec![]);
        for c in &self.curves {
            for (&r, &a) in c.ratio.iter().zip(&c.amplitude) {
                mode.push(c.mode);
                damping.push(c.damping);
                ratio.push(r);
                amp.push(a);
            }
        }
        Ok(Csv::new()
            .num("mode_rad_s", mode)
            .num("damping_ratio", damping)
            .num("frequency_ratio", ratio)
            .num("amplitude_rad_per_rad", amp))
    }
}
